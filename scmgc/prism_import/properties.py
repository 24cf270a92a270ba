"""A PRISM-games properties file → :class:`~scmgc.ir.props.Property` objects of a game.

The file is split into items (:mod:`scmgc.prism_import.items`) and each is parsed on its own, so
that with ``on_unsupported="collect"`` a property using a construct scmgc does not support
(multi-objective, Nash equilibria, LTL, ...) is skipped — and reported in
:attr:`PropertiesFile.skipped` — while the others are kept. Names are resolved against the game:
variables, constants and formulas, labels (``"init"`` and ``"deadlock"`` built in), reward
structures, and coalition members (names or 1-based indices).

>>> from scmgc.prism_import.model import parse_model
>>> game = parse_model("smg\\nplayer p1 m endplayer\\nmodule m x : [0..2]; [] x<2 -> (x'=x+1); endmodule\\n"
...                    "label \\"top\\" = x=2;", "m.prism")
>>> read = read_properties('"reach": <<p1>> Pmax=? [ F "top" ]\\n<<p1:p2>>max=? (P[F x=1])', game,
...                        "m.props", on_unsupported="collect")
>>> [p.name for p in read.properties], read.indices, [s.reason for s in read.skipped]
(['reach'], (0,), ['unsupported: equilibria (Nash) queries `<<p1:p2>>`'])
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from scmgc.diagnostics import DiagnosticBag, SOURCES, Span, SpecError, did_you_mean
from scmgc.ir import props as P
from scmgc.ir.expr import Expr, LabelRef, Primed, Ref
from scmgc.ir.game import Constant, Game, Label
from scmgc.prism_import.items import Item, split_items
from scmgc.prism_import.model import define_constants
from scmgc.prism_import.parser import parse
from scmgc.prism_import.transform import INVALID, ToIR

BUILTIN_LABELS = ("init", "deadlock")


@dataclass(frozen=True)
class SkippedProperty:
    """A property left out because it uses a construct scmgc does not support."""

    index: int
    span: Span
    text: str
    reason: str


@dataclass(frozen=True)
class PropertiesFile:
    """What a properties file holds. ``indices[i]`` is the position of ``properties[i]`` among
    all properties of the file (skipped ones included), as ``// RESULT`` annotations count them."""

    properties: tuple[P.Property, ...]
    indices: tuple[int, ...]
    constants: tuple[Constant, ...] = ()
    labels: tuple[Label, ...] = ()
    skipped: tuple[SkippedProperty, ...] = ()


def read_properties(text: str, game: Game, file: str = "<string>", constants: dict[str, str] | None = None,
                    on_unsupported: Literal["raise", "collect"] = "raise") -> PropertiesFile:
    """Every item of properties ``text`` for ``game``; ``constants`` defines the file's constants."""
    bag = DiagnosticBag()
    consts: list[Constant] = []
    labels: list[Label] = []
    found: list[tuple[int, P.Property]] = []
    skipped: list[SkippedProperty] = []
    index = 0
    for item in split_items(text):
        item_bag = DiagnosticBag()
        node = _parse_item(item, file, item_bag)
        if isinstance(node, Constant):
            consts.append(node)
        elif isinstance(node, Label):
            labels.append(node)
        elif item.kind == "property":
            if node is not None:
                scope = replace(game, constants=game.constants + tuple(consts), labels=game.labels + tuple(labels))
                _resolve(node.formula, scope, item_bag, node.span)
            unsupported = [d for d in item_bag.errors if d.code == "unsupported"]
            if unsupported and on_unsupported == "collect" and len(unsupported) == len(item_bag.errors):
                skipped.append(SkippedProperty(index, unsupported[0].span or Span(file, item.line, item.column),
                                               item.text, unsupported[0].message))
            elif node is not None and not item_bag.errors:
                found.append((index, node))
            index += 1
        bag.extend(item_bag.items)
    SOURCES.add(file, text)
    errors = [d for d in bag.errors if not (on_unsupported == "collect" and d.code == "unsupported")]
    if errors:
        raise SpecError(errors)
    result = PropertiesFile(tuple(p for _, p in found), tuple(i for i, _ in found), tuple(consts), tuple(labels),
                            tuple(skipped))
    if constants:
        # a fresh bag: the skipped properties' diagnostics are not errors of the constants
        defined = DiagnosticBag()
        scope = define_constants(replace(game, constants=result.constants), constants, file, defined)
        defined.raise_if_errors()
        result = replace(result, constants=scope.constants)
    return result


def parse_properties(text: str, game: Game, file: str = "<string>",
                     on_unsupported: Literal["raise", "collect"] = "raise") -> tuple[P.Property, ...]:
    """The properties of ``text`` (see :func:`read_properties` for the skipped ones and constants)."""
    return read_properties(text, game, file, on_unsupported=on_unsupported).properties


def load_properties(path: str | Path, game: Game, constants: dict[str, str] | None = None,
                    on_unsupported: Literal["raise", "collect"] = "raise") -> Game:
    """``game`` with the properties, constants and labels of the properties file at ``path``."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise SpecError(f"cannot read properties file `{path}`: {error.strerror}") from None
    read = read_properties(text, game, str(path), constants, on_unsupported)
    return replace(game, constants=game.constants + read.constants, labels=game.labels + read.labels,
                   properties=game.properties + read.properties)


def _parse_item(item: Item, file: str, bag: DiagnosticBag) -> Constant | Label | P.Property | None:
    # Padding keeps Lark's line:column positions those of the whole file.
    padded = "\n" * (item.line - 1) + " " * (item.column - 1) + item.text
    try:
        node = ToIR(file, bag).transform(parse(padded, "props_item", file, register=False))
    except SpecError as error:
        bag.extend(error.diagnostics)
        return None
    if isinstance(node, P.Property) and any(n is INVALID for n in node.formula.walk()):
        return None
    return node


def _resolve(formula: Expr, game: Game, bag: DiagnosticBag, span: Span | None) -> None:
    scalars = {c.name for c in game.constants} | {v.name for v in game.all_variables()} | {f.name for f in game.formulas}
    labels = {lab.name for lab in game.labels} | set(BUILTIN_LABELS)
    players = [p.name for p in game.players]
    rewards = [r.name for r in game.rewards]
    for node in _walk_all(formula):
        where = getattr(node, "span", None) or span
        if isinstance(node, Primed):
            bag.error(f"`{node.name}'` (a successor value) is allowed only inside an update's value", where,
                      hint=f"write `{node.name}`", code="name")
        elif isinstance(node, Ref) and node.name not in scalars:
            bag.error(f"unknown name `{node.name}`", where, hint=did_you_mean(node.name, scalars), code="name")
        elif isinstance(node, LabelRef) and node.name not in labels:
            bag.error(f'unknown label "{node.name}"', where, hint=did_you_mean(node.name, labels), code="name")
        elif isinstance(node, (P.ProbOp, P.RewardOp)) and node.coalition and not node.coalition.everyone:
            if not players:
                bag.error("a coalition `<<...>>` needs a game with players (smg or csg)", where, code="name")
            for member in node.coalition.players:
                if isinstance(member, int) and not 1 <= member <= len(players):
                    bag.error(f"player index {member} out of range 1..{len(players)}", where, code="name")
                elif isinstance(member, str) and member not in players:
                    bag.error(f"unknown player `{member}`", where, hint=did_you_mean(member, players), code="name")
        if isinstance(node, P.RewardOp):
            if isinstance(node.reward, str) and node.reward not in rewards:
                bag.error(f'unknown reward structure "{node.reward}"', where, hint=did_you_mean(node.reward, rewards),
                          code="name")
            elif isinstance(node.reward, int) and not 1 <= node.reward <= len(rewards):
                bag.error(f"reward structure index {node.reward} out of range 1..{len(rewards)}", where, code="name")
            elif node.reward is None and not rewards:
                bag.error("the model has no reward structure", where, code="name")


def _walk_all(e: Expr):
    """Every node of ``e``, step bounds and bound values included (``walk`` skips those)."""
    yield e
    extra: list[Expr] = []
    for attr in ("bound", "step"):
        value = getattr(e, attr, None)
        if isinstance(value, Expr):
            extra.append(value)
        elif isinstance(value, P.Bound):
            extra.append(value.value)
    for child in e.children() + tuple(extra):
        yield from _walk_all(child)

