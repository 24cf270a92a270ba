"""The spec AST: one frozen dataclass per construct of the language, each with a :class:`Span`.

Expressions and rPATL formulas are IR nodes (:mod:`scmgc.ir.expr`, :mod:`scmgc.ir.props`) with
their spans set, plus :class:`Quantifier` (``any r: e`` / ``all r: e``), which only the front end
knows and expands before lowering. Robot attributes ``r1.x`` are ``Call("attr", (Ref("r1"),
Ref("x")))`` and warehouse predicates are ``Call`` nodes, as :mod:`scmgc.warehouse.model` expects.

>>> from scmgc.ir.expr import Ref
>>> print(dump(Spec("demo", (LabelDecl("safe", Ref("ok")),))))
scmg demo
  LabelDecl name='safe' expr=ok quoted=False
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, fields, replace
from typing import Callable, Union

from scmgc.diagnostics import Span
from scmgc.ir.expr import Call, Expr, LabelRef, Ref
from scmgc.ir import printer as _printer

_SPAN = dict(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Quantifier(Expr):
    """``any r: body`` (``kind="any"``, a disjunction over robots) or ``all r: body``; with
    ``relation`` and ``other`` (``any s != r: body``) over the robots other than ``other``, or
    declared before (``<``) or after (``>``) it."""

    kind: str
    var: str
    body: Expr
    span: Span | None = field(**_SPAN)
    relation: str | None = None  # "!=", "<" or ">"
    other: str | None = None  # a robot, or the variable of an enclosing quantifier

    @property
    def head(self) -> str:
        """``any s != r`` (the text before the colon)."""
        return f"{self.kind} {self.var}" + (f" {self.relation} {self.other}" if self.relation else "")

    def children(self) -> tuple[Expr, ...]:
        return (self.body,)


@_printer.register
def _(e: Quantifier) -> tuple[str, int]:
    # Only `dump` prints quantifiers: they are expanded before any backend sees an expression.
    return f"({e.head}: {_printer.print_expr(e.body)})", _printer.ATOM


def is_attribute(e: Expr) -> bool:
    """``r1.x``: ``Call("attr", (Ref(robot), Ref(attribute)))``."""
    return isinstance(e, Call) and e.func == "attr"


def map_names(e: Expr, fn: Callable[[Ref | LabelRef], Expr | None]) -> Expr:
    """``e`` with each name reference replaced by ``fn(ref)`` (None keeps it); the attribute
    part of ``r1.x`` is not a name reference, its robot part is.

    >>> from scmgc.ir.expr import Binary
    >>> from scmgc.ir.printer import print_expr
    >>> e = Binary("&", Ref("x"), Call("attr", (Ref("r"), Ref("x"))))
    >>> print_expr(map_names(e, lambda n: Ref(n.name + "1")))
    'x1 & attr(r1, x)'
    """

    def rewrite(n: Expr) -> Expr:
        if isinstance(n, (Ref, LabelRef)):
            out = fn(n)
            return n if out is None else out
        if is_attribute(n):
            robot, attr = n.args  # type: ignore[attr-defined]
            return replace(n, args=(rewrite(robot), attr))
        kids = n.children()
        if not kids:
            return n
        new = tuple(rewrite(k) for k in kids)
        if isinstance(n, Call):
            return replace(n, args=new)
        names = [f.name for f in fields(n) if isinstance(getattr(n, f.name), Expr)]
        return replace(n, **dict(zip(names, new)))

    return rewrite(e)



def name_refs(e: Expr) -> list[Ref | LabelRef]:
    """Every name reference in ``e`` (not the attribute part of ``r1.x``), in the order
    :func:`map_names` visits them; read without rebuilding the tree (sema calls this per
    declaration, and the language server on every edit).

    >>> from scmgc.ir.expr import Binary
    >>> [r.name for r in name_refs(Binary("&", Ref("x"), Call("attr", (Ref("r"), Ref("x")))))]
    ['x', 'r']
    """
    out: list[Ref | LabelRef] = []

    def visit(n: Expr) -> None:
        if isinstance(n, (Ref, LabelRef)):
            out.append(n)
        elif is_attribute(n):
            visit(n.args[0])  # type: ignore[attr-defined]
        else:
            for kid in n.children():
                visit(kid)

    visit(e)
    return out


# --- items of the constants/targets/include kind --------------------------------------------------


@dataclass(frozen=True)
class ConstDecl:
    name: str
    type: str | None = None  # "int" | "double" | "bool" | None (inferred from the value)
    value: Expr | None = None
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class TargetsDecl:
    names: tuple[str, ...]
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class IncludeDecl:
    path: str
    span: Span | None = field(**_SPAN)


# --- warehouse layer ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Cell:
    x: Expr
    y: Expr
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class CellRange:
    """``(x0,y0)`` or the rectangle ``(x0,y0)..(x1,y1)`` (corners inclusive)."""

    start: Cell
    end: Cell | None = None
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class LayoutGrid:
    """``layout NAME = <triple-quoted grid>``: ``text`` is the grid between the quotes; ``text_span`` is where
    that text starts in the file (so grid errors point into the grid)."""

    name: str | None
    text: str
    text_span: Span | None = field(**_SPAN)
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class LayoutParametric:
    """``layout NAME = parametric(shelf_columns=3, column_height=8, shelf_rows=1)`` (rware)."""

    name: str | None
    args: tuple[tuple[str, Expr], ...]
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class ZoneDecl:
    name: str
    parts: tuple[CellRange, ...]
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class RobotDecl:
    name: str
    start: Cell | str | None = None  # a cell, a zone name, "random"; None: not given
    facing: str | None = None
    capacity: Expr | None = None
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class KinematicsDecl:
    name: str
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class PlayerDecl:
    """``player NAME = r1, r2``: a coalition of robots."""

    name: str
    robots: tuple[str, ...]
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class ShelvesDecl:
    count: Expr
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class RequestsDecl:
    size: Expr
    replacement: str | None = None
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class CostDecl:
    """``cost NAME(r) = expr limit c``; ``expr`` None: the built-in event of that name."""

    name: str
    param: str | None
    expr: Expr | None
    limit: Expr
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class RewardDecl:
    name: str
    param: str | None
    condition: Expr
    value: Expr
    scope: str | None = None
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class DiscountDecl:
    value: Expr
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class AbstractionDecl:
    keep: tuple[str, ...] = ()
    drop: tuple[str, ...] = ()
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class ForbidDecl:
    """``forbid r1.up when cond  // comment``; ``robot`` may also name a generic module. With
    ``for_all`` (``forbid all r: r.up when cond``) ``robot`` is a variable over the robots: one
    rule per robot, the variable bound to it in ``when``."""

    robot: str
    action: str
    when: Expr
    comment: str | None = None
    span: Span | None = field(**_SPAN)
    for_all: bool = False

    @property
    def head(self) -> str:
        """``forbid all r: r.up`` / ``forbid r1.up`` (the text before ``when``)."""
        return "forbid " + (f"all {self.robot}: " if self.for_all else "") + f"{self.robot}.{self.action}"


TrainValue = Union[int, float, bool, str, tuple["TrainValue", ...], tuple["TrainEntry", ...]]


@dataclass(frozen=True)
class TrainEntry:
    key: str
    value: object  # int | float | bool | str | tuple of values | TrainBlock
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class TrainBlock:
    """A ``{ key = value ... }`` block: the ``train`` section's body or a nested table."""

    entries: tuple[TrainEntry, ...]

    def to_dict(self) -> dict:
        return {e.key: _plain(e.value) for e in self.entries}


def _plain(value: object) -> object:
    if isinstance(value, TrainBlock):
        return value.to_dict()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


#: The YAML form's key of the default ``train { ... }`` block (the DSL writes it without a name).
DEFAULT_TRAIN_KEY = "default"


@dataclass(frozen=True)
class TrainDecl:
    """``train ALGO { ... }``, or (``algorithm`` None) ``train { ... }``: the default block that
    every algorithm's settings start from."""

    algorithm: str | None
    body: TrainBlock
    span: Span | None = field(**_SPAN)


# --- both layers --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LabelDecl:
    name: str
    expr: Expr
    quoted: bool = False
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class FormulaDecl:
    name: str
    expr: Expr
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class PropertyDecl:
    """``property|safety|functional NAME: formula expect v``."""

    tag: str  # "property" | "safety" | "functional"
    name: str | None
    formula: Expr
    expect: float | bool | None = None
    span: Span | None = field(**_SPAN)


# --- generic layer ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class IntRange:
    lo: Expr
    hi: Expr


@dataclass(frozen=True)
class VarDecl:
    name: str
    type: IntRange | str  # IntRange or "bool"
    init: Expr | None = None
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class AssignDecl:
    variable: str
    value: Expr
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class UpdateDecl:
    probability: Expr | None  # None: the single update of a non-probabilistic command
    assignments: tuple[AssignDecl, ...]
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class CommandDecl:
    actions: tuple[str, ...]
    guard: Expr
    updates: tuple[UpdateDecl, ...]
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class ModuleDecl:
    name: str
    variables: tuple[VarDecl, ...]
    commands: tuple[CommandDecl, ...]
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class RenamedModuleDecl:
    """``module m2 = m1 [x1=x2, a1=a2] endmodule``."""

    name: str
    source: str
    renames: tuple[tuple[str, str], ...]
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class GlobalDecl:
    variable: VarDecl
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class InitDecl:
    expr: Expr
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class PlayerBlock:
    """``player NAME m1, [a], [b] endplayer``: members are ``("module", m)`` or ``("action", a)``."""

    name: str
    members: tuple[tuple[str, str], ...]
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class RewardItemDecl:
    actions: tuple[str, ...] | None  # None: a state reward
    guard: Expr
    value: Expr
    span: Span | None = field(**_SPAN)


@dataclass(frozen=True)
class RewardsBlock:
    name: str
    items: tuple[RewardItemDecl, ...]
    span: Span | None = field(**_SPAN)


Item = Union[
    ConstDecl, TargetsDecl, IncludeDecl, LayoutGrid, LayoutParametric, ZoneDecl, RobotDecl,
    KinematicsDecl, PlayerDecl, ShelvesDecl, RequestsDecl, CostDecl, RewardDecl, DiscountDecl,
    AbstractionDecl, ForbidDecl, TrainDecl, LabelDecl, FormulaDecl, PropertyDecl, ModuleDecl,
    RenamedModuleDecl, GlobalDecl, InitDecl, PlayerBlock, RewardsBlock,
]


@dataclass(frozen=True)
class Spec:
    """A whole spec. ``items`` are in source order, those of included files spliced in where the
    ``include`` stood (each keeps the span of its own file); ``includes`` lists the files read."""

    name: str | None
    items: tuple[Item, ...]
    file: str = "<spec>"
    includes: tuple[str, ...] = ()
    span: Span | None = field(**_SPAN)

    def of_type(self, *types: type) -> list:
        return [item for item in self.items if isinstance(item, types)]


# --- printing --------------------------------------------------------------------------------------------


def dump(spec: Spec) -> str:
    """A readable, indented listing of the AST (``scmgc compile --emit ast``)."""
    lines = [f"scmg {spec.name}"]
    for item in spec.items:
        _dump_node(item, 1, lines)
    return "\n".join(lines)


def _expr_text(e: Expr) -> str:
    return re.sub(r"attr\((\w+), (\w+)\)", r"\1.\2", _printer.print_expr(e))


def _value_text(value: object) -> str | None:
    """One-line text of a field value, or None for nodes that get their own lines."""
    if isinstance(value, Expr):
        return _expr_text(value)
    if isinstance(value, Cell):
        return f"({_expr_text(value.x)}, {_expr_text(value.y)})"
    if isinstance(value, CellRange):
        return _value_text(value.start) + ("" if value.end is None else f"..{_value_text(value.end)}")  # type: ignore[operator]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return repr(value)
    if isinstance(value, tuple):
        parts = [_value_text(v) for v in value]
        if all(p is not None for p in parts):
            return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"  # type: ignore[arg-type]
    return None


def _dump_node(node: object, depth: int, lines: list[str]) -> None:
    pad = "  " * depth
    simple, nested = [], []
    for f in fields(node):  # type: ignore[arg-type]
        if f.name in ("span", "text_span"):
            continue
        value = getattr(node, f.name)
        text = _value_text(value)
        if text is not None:
            simple.append(f"{f.name}={text}")
        else:
            nested.append((f.name, value))
    lines.append(f"{pad}{type(node).__name__} " + " ".join(simple) if simple else f"{pad}{type(node).__name__}")
    for name, value in nested:
        children = value if isinstance(value, tuple) else (value,)
        lines.append(f"{pad}  {name}:")
        for child in children:
            if isinstance(child, tuple):
                lines.append(f"{pad}    " + " ".join(_value_text(c) or type(c).__name__ for c in child))
            elif hasattr(child, "__dataclass_fields__"):
                _dump_node(child, depth + 2, lines)
