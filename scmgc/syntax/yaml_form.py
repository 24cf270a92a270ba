"""The YAML form of a spec: the same AST as the DSL, one key per construct.

Expressions, properties, commands and reward items are strings parsed with the DSL's own rules,
at their position in the YAML file, so every diagnostic points at ``file:line:col`` there.
docs/language.md lists the keys; examples/paper-warehouse.yaml is the paper's case study.

>>> spec = parse_yaml("scmg: demo\\nconstants: {n: 3}\\nlabels: {big: 'n > 2'}\\n", "demo.yaml")
>>> [type(i).__name__ for i in spec.items], str(spec.items[1].expr.span)
(['ConstDecl', 'LabelDecl'], 'demo.yaml:3:16')
"""

from __future__ import annotations

from typing import Callable

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from scmgc.diagnostics import SOURCES, DiagnosticBag, Span, SpecError, did_you_mean
from scmgc.ir.expr import Expr, Lit
from scmgc.syntax import ast as A
from scmgc.syntax.parser import parse_text
from scmgc.syntax.yaml_limits import MAX_YAML_DEPTH, check_expansion


class _Reader:
    def __init__(self, file: str, bag: DiagnosticBag):
        self.file, self.bag = file, bag

    # --- positions and plain values ---

    def span(self, node: Node) -> Span:
        m = node.start_mark
        return Span(self.file, m.line + 1, m.column + 1)

    def error(self, node: Node, message: str, hint: str | None = None) -> None:
        self.bag.error(message, self.span(node), hint=hint, code="yaml")

    def mapping(self, node: Node, what: str) -> list[tuple[str, Node, Node]]:
        if not isinstance(node, MappingNode):
            self.error(node, f"{what} must be a mapping (`key: value` lines)")
            return []
        out = []
        for k, v in node.value:
            if not isinstance(k, ScalarNode):
                self.error(k, f"the keys of {what} must be names")
                continue
            out.append((k.value, k, v))
        return out

    def sequence(self, node: Node, what: str) -> list[Node]:
        if isinstance(node, SequenceNode):
            return list(node.value)
        self.error(node, f"{what} must be a list")
        return []

    def scalar(self, node: Node, what: str) -> str | None:
        if isinstance(node, ScalarNode):
            return node.value
        self.error(node, f"{what} must be a single value, not a {'list' if isinstance(node, SequenceNode) else 'mapping'}")
        return None

    def names(self, node: Node, what: str) -> tuple[str, ...]:
        if isinstance(node, ScalarNode):
            return tuple(n.strip() for n in node.value.split(",") if n.strip())
        return tuple(v for n in self.sequence(node, what) if (v := self.scalar(n, what)) is not None)

    def plain(self, node: Node) -> object:
        """YAML's own value of ``node`` (numbers, lists, mappings) as plain Python."""
        try:
            return yaml.constructor.SafeConstructor().construct_object(node, deep=True)
        except yaml.YAMLError as err:
            self.error(node, f"not a plain YAML value: {err}")
            return None

    # --- DSL fragments ---

    def parse(self, node: Node, start: str, what: str):
        if isinstance(node, ScalarNode) and node.tag.endswith((":int", ":float", ":bool")) and start == "expr_only":
            value = self.plain(node)
            return Lit(value, span=self.span(node)) if isinstance(value, (int, float, bool)) else None
        text = self.scalar(node, what)
        if text is None:
            return None
        m = node.start_mark
        line, column = m.line + 1, m.column + 1
        if node.style in ("'", '"'):
            column += 1
        elif node.style in ("|", ">"):
            line, column = line + 1, 1
            text = "\n".join(text.split("\n"))
        try:
            return parse_text(str(text), self.file, start, line, column)
        except SpecError as err:
            self.bag.extend(err.diagnostics)
            return None

    def expr(self, node: Node, what: str) -> Expr | None:
        return self.parse(node, "expr_only", what)


Handler = Callable[[_Reader, Node, Node], list[A.Item]]


class _CountingLoader(yaml.SafeLoader):
    """A safe composer that counts the aliases it resolves and refuses nesting deeper than
    :data:`~scmgc.syntax.yaml_limits.MAX_YAML_DEPTH` (it composes recursively)."""

    aliases = 0
    depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self.aliases += 1
        self.depth += 1
        try:
            if self.depth > MAX_YAML_DEPTH:
                mark = self.peek_event().start_mark
                raise SpecError(f"the YAML spec nests more than {MAX_YAML_DEPTH} levels deep",
                                Span(self.name, mark.line + 1, mark.column + 1),
                                hint="a spec needs a few levels of nesting, not dozens")
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


def parse_yaml(text: str, file: str = "<spec.yaml>") -> A.Spec:
    """The AST of a YAML spec; raises :class:`SpecError` with every problem found."""
    SOURCES.add(file, text)
    loader = None
    try:
        loader = _CountingLoader(text)
        loader.name = file
        root = loader.get_single_node()
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        span = Span(file, mark.line + 1, mark.column + 1) if mark else None
        raise SpecError(f"YAML syntax error: {err.problem or err.context}", span) from None
    except yaml.YAMLError as err:
        raise SpecError(f"YAML error: {err}", Span(file, 1, 1)) from None
    finally:
        if loader is not None:
            loader.dispose()
    if root is not None:
        check_expansion(root, file, loader.aliases)
    bag = DiagnosticBag()
    r = _Reader(file, bag)
    name = None
    items: list[A.Item] = []
    if root is None:
        bag.error("the YAML spec is empty", Span(file, 1, 1), hint="start with `scmg: NAME`")
    for key, knode, value in r.mapping(root, "a YAML spec") if root is not None else []:
        if key == "scmg":
            name = r.scalar(value, "`scmg`")
            continue
        handler = HANDLERS.get(key)
        if handler is None:
            r.error(knode, f"unknown key `{key}`", did_you_mean(key, list(HANDLERS) + ["scmg"]) or
                    f"keys: scmg, {', '.join(HANDLERS)}")
            continue
        items.extend(handler(r, knode, value))
    bag.raise_if_errors()
    return A.Spec(name, tuple(items), file, span=Span(file, 1, 1))


# --- one handler per key -----------------------------------------------------------------------------


def _fields(r: _Reader, node: Node, what: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> dict[str, Node]:
    out: dict[str, Node] = {}
    for key, knode, value in r.mapping(node, what):
        if key not in allowed:
            r.error(knode, f"unknown key `{key}` in {what}", did_you_mean(key, allowed) or f"keys: {', '.join(allowed)}")
        else:
            out[key] = value
    for key in required:
        if key not in out and isinstance(node, MappingNode):
            r.error(node, f"{what} needs `{key}`")
    return out


def _targets(r, k, v):
    return [A.TargetsDecl(r.names(v, "`targets`"), span=r.span(k))]


def _include(r, k, v):
    paths = [v] if isinstance(v, ScalarNode) else r.sequence(v, "`include`")
    return [A.IncludeDecl(p, span=r.span(n)) for n in paths if (p := r.scalar(n, "an include")) is not None]


def _constants(r, k, v):
    out = []
    for name, knode, value in r.mapping(v, "`constants`"):
        if isinstance(value, MappingNode):
            f = _fields(r, value, f"constant `{name}`", ("type", "value"))
            ctype = r.scalar(f["type"], "a constant's type") if "type" in f else None
            if ctype is not None and ctype not in ("int", "double", "bool"):
                r.error(f["type"], f"unknown constant type `{ctype}`", "int, double or bool")
            out.append(A.ConstDecl(name, ctype, r.expr(f["value"], "a value") if "value" in f else None,
                                   span=r.span(knode)))
        elif isinstance(value, ScalarNode) and value.tag.endswith(":null"):
            out.append(A.ConstDecl(name, None, None, span=r.span(knode)))
        else:
            out.append(A.ConstDecl(name, None, r.expr(value, "a value"), span=r.span(knode)))
    return out


def _layout(r, k, v):
    f = _fields(r, v, "`layout`", ("name", "grid", "parametric"))
    name = r.scalar(f["name"], "the layout's name") if "name" in f else None
    if "grid" in f:
        node = f["grid"]
        text = r.scalar(node, "the grid")
        if text is None:
            return []
        m = node.start_mark
        if node.style in ("|", ">"):
            # YAML strips the block's indentation; put it back (the grid parser ignores the
            # indentation common to all rows) so that grid columns are the file's columns.
            pad = " " * (_block_indent(r, node) - 1)
            text = "\n".join(pad + row if row else row for row in text.split("\n"))
            return [A.LayoutGrid(name, text, Span(r.file, m.line + 2, 1), span=r.span(k))]
        column = m.column + 1 + (node.style in ("'", '"'))
        return [A.LayoutGrid(name, text, Span(r.file, m.line + 1, column), span=r.span(k))]
    if "parametric" in f:
        args = tuple((key, e) for key, _, val in r.mapping(f["parametric"], "`parametric`")
                     if (e := r.expr(val, key)) is not None)
        return [A.LayoutParametric(name, args, span=r.span(k))]
    r.error(v, "`layout` needs `grid` or `parametric`",
            "e.g. `parametric: {shelf_columns: 3, column_height: 8, shelf_rows: 1}`")
    return []


def _block_indent(r: _Reader, node: Node) -> int:
    first = SOURCES.line(r.file, node.start_mark.line + 2)  # registered by parse_yaml
    return 1 if first is None else len(first) - len(first.lstrip(" ")) + 1


def _cell(r: _Reader, node: Node) -> A.Cell | None:
    items = r.sequence(node, "a cell `[x, y]`")
    if len(items) != 2:
        if items:
            r.error(node, "a cell is `[x, y]`")
        return None
    x, y = r.expr(items[0], "x"), r.expr(items[1], "y")
    return None if x is None or y is None else A.Cell(x, y, span=r.span(node))


def _zones(r, k, v):
    out = []
    for name, knode, value in r.mapping(v, "`zones`"):
        parts = []
        for part in r.sequence(value, f"zone `{name}`"):
            if isinstance(part, MappingNode):
                f = _fields(r, part, "a rectangle", ("from", "to"), ("from", "to"))
                a = _cell(r, f["from"]) if "from" in f else None
                b = _cell(r, f["to"]) if "to" in f else None
                if a and b:
                    parts.append(A.CellRange(a, b, span=r.span(part)))
            elif (c := _cell(r, part)) is not None:
                parts.append(A.CellRange(c, span=r.span(part)))
        out.append(A.ZoneDecl(name, tuple(parts), span=r.span(knode)))
    return out


def _robots(r, k, v):
    out = []
    for node in r.sequence(v, "`robots`"):
        f = _fields(r, node, "a robot", ("name", "at", "facing", "capacity"), ("name",))
        if "name" not in f:
            continue
        start = None
        if "at" in f:
            start = _cell(r, f["at"]) if isinstance(f["at"], SequenceNode) else r.scalar(f["at"], "`at`")
        facing = r.scalar(f["facing"], "`facing`") if "facing" in f else None
        capacity = r.expr(f["capacity"], "`capacity`") if "capacity" in f else None
        out.append(A.RobotDecl(r.scalar(f["name"], "a name") or "?", start, facing, capacity, span=r.span(node)))
    return out


def _kinematics(r, k, v):
    name = r.scalar(v, "`kinematics`")
    return [A.KinematicsDecl(name, span=r.span(v))] if name else []


def _players(r, k, v):
    return [A.PlayerDecl(name, r.names(value, f"player `{name}`"), span=r.span(knode))
            for name, knode, value in r.mapping(v, "`players`")]


def _shelves(r, k, v):
    e = r.expr(v, "`shelves`")
    return [A.ShelvesDecl(e, span=r.span(k))] if e is not None else []


def _requests(r, k, v):
    if isinstance(v, MappingNode):
        f = _fields(r, v, "`requests`", ("size", "replacement"), ("size",))
        size = r.expr(f["size"], "size") if "size" in f else None
        repl = r.scalar(f["replacement"], "replacement") if "replacement" in f else None
    else:
        size, repl = r.expr(v, "`requests`"), None
    return [A.RequestsDecl(size, repl, span=r.span(k))] if size is not None else []


def _costs(r, k, v):
    out = []
    for node in r.sequence(v, "`costs`"):
        f = _fields(r, node, "a cost", ("name", "param", "expr", "limit"), ("name", "limit"))
        if "name" not in f or "limit" not in f:
            continue
        limit = r.expr(f["limit"], "limit")
        expr = r.expr(f["expr"], "expr") if "expr" in f else None
        param = r.scalar(f["param"], "param") if "param" in f else None
        if limit is not None:
            out.append(A.CostDecl(r.scalar(f["name"], "name") or "?", param, expr, limit, span=r.span(node)))
    return out


def _rewards(r, k, v):
    out = []
    for node in r.sequence(v, "`rewards`"):
        f = _fields(r, node, "a reward", ("name", "param", "condition", "value", "scope"), ("name", "condition", "value"))
        if not all(key in f for key in ("name", "condition", "value")):
            continue
        cond, value = r.expr(f["condition"], "condition"), r.expr(f["value"], "value")
        if cond is None or value is None:
            continue
        out.append(A.RewardDecl(r.scalar(f["name"], "name") or "?",
                                r.scalar(f["param"], "param") if "param" in f else None, cond, value,
                                r.scalar(f["scope"], "scope") if "scope" in f else None, span=r.span(node)))
    return out


def _discount(r, k, v):
    e = r.expr(v, "`discount`")
    return [A.DiscountDecl(e, span=r.span(k))] if e is not None else []


def _labels(r, k, v):
    return [A.LabelDecl(name, e, False, span=r.span(knode)) for name, knode, value in r.mapping(v, "`labels`")
            if (e := r.expr(value, f"label `{name}`")) is not None]


def _formulas(r, k, v):
    return [A.FormulaDecl(name, e, span=r.span(knode)) for name, knode, value in r.mapping(v, "`formulas`")
            if (e := r.expr(value, f"formula `{name}`")) is not None]


def _properties(r, k, v):
    out = []
    for node in r.sequence(v, "`properties`"):
        f = _fields(r, node, "a property", ("name", "tag", "formula", "expect"), ("formula",))
        if "formula" not in f:
            continue
        tag = r.scalar(f["tag"], "tag") if "tag" in f else "property"
        if tag not in ("property", "safety", "functional"):
            r.error(f["tag"], f"unknown property tag `{tag}`", "safety or functional")
        formula = r.parse(f["formula"], "prop_only", "a property")
        expect = None
        if "expect" in f:
            expect = r.plain(f["expect"])
            if isinstance(expect, int) and not isinstance(expect, bool):
                expect = float(expect)
            if not isinstance(expect, (bool, float)):
                r.error(f["expect"], "`expect` must be a number or true/false")
                expect = None
        if formula is not None:
            out.append(A.PropertyDecl(tag, r.scalar(f["name"], "name") if "name" in f else None, formula, expect,
                                      span=r.span(node)))
    return out


def _model(r, k, v):
    f = _fields(r, v, "`model`", ("keep", "drop"))
    return [A.AbstractionDecl(r.names(f["keep"], "keep") if "keep" in f else (),
                              r.names(f["drop"], "drop") if "drop" in f else (), span=r.span(k))]


def _forbid(r, k, v):
    out = []
    for node in r.sequence(v, "`forbid`"):
        # `for_all: r` instead of `robot:` is `forbid all r: r.<action>` (one rule per robot)
        f = _fields(r, node, "a forbid rule", ("robot", "for_all", "action", "when", "comment"), ("action", "when"))
        if ("robot" in f) == ("for_all" in f):
            if isinstance(node, MappingNode):
                r.error(node, "a forbid rule needs `robot` (one robot) or `for_all` (a variable over every robot), "
                        "not both" if "robot" in f else "a forbid rule needs `robot` (one robot) or `for_all` (a "
                        "variable over every robot)")
            continue
        if not all(key in f for key in ("action", "when")):
            continue
        who = "for_all" if "for_all" in f else "robot"
        when = r.expr(f["when"], "when")
        if when is not None:
            out.append(A.ForbidDecl(r.scalar(f[who], who) or "?", r.scalar(f["action"], "action") or "?", when,
                                    r.scalar(f["comment"], "comment") if "comment" in f else None, span=r.span(node),
                                    for_all=who == "for_all"))
    return out


def _train_block(r: _Reader, node: Node) -> A.TrainBlock:
    entries = []
    for key, knode, value in r.mapping(node, "a train section"):
        if isinstance(value, MappingNode):
            val: object = _train_block(r, value)
        else:
            val = _frozen(r.plain(value))
        entries.append(A.TrainEntry(key, val, span=r.span(knode)))
    return A.TrainBlock(tuple(entries))


def _frozen(value: object) -> object:
    return tuple(_frozen(v) for v in value) if isinstance(value, list) else value


def _train(r, k, v):
    """``train: {default: {...}, scpo: {...}}``: ``default`` is the DSL's unnamed ``train { ... }``."""
    return [A.TrainDecl(None if name == A.DEFAULT_TRAIN_KEY else name, _train_block(r, value), span=r.span(knode))
            for name, knode, value in r.mapping(v, "`train`")]


def _var(r: _Reader, name: str, knode: Node, node: Node) -> A.VarDecl | None:
    f = _fields(r, node, f"variable `{name}`", ("range", "type", "init"))
    init = r.expr(f["init"], "init") if "init" in f else None
    if "range" in f:
        text = r.scalar(f["range"], "range")
        lo_hi = (text or "").split("..")
        if len(lo_hi) != 2:
            r.error(f["range"], "a range is written `lo..hi`, e.g. `0..10`")
            return None
        m = f["range"].start_mark
        lo = _parse_piece(r, lo_hi[0], m)
        hi = _parse_piece(r, lo_hi[1], m, len(lo_hi[0]) + 2)
        if lo is None or hi is None:
            return None
        return A.VarDecl(name, A.IntRange(lo, hi), init, span=r.span(knode))
    if "type" in f and r.scalar(f["type"], "type") == "bool":
        return A.VarDecl(name, "bool", init, span=r.span(knode))
    r.error(node, f"variable `{name}` needs `range: lo..hi` or `type: bool`")
    return None


def _parse_piece(r: _Reader, text: str, mark, offset: int = 0) -> Expr | None:
    try:
        return parse_text(text, r.file, "expr_only", mark.line + 1, mark.column + 1 + offset)
    except SpecError as err:
        r.bag.extend(err.diagnostics)
        return None


def _variables(r: _Reader, node: Node) -> tuple[A.VarDecl, ...]:
    return tuple(v for name, knode, value in r.mapping(node, "`variables`") if (v := _var(r, name, knode, value)))


def _modules(r, k, v):
    out: list[A.Item] = []
    for node in r.sequence(v, "`modules`"):
        f = _fields(r, node, "a module", ("name", "variables", "commands", "rename", "map"), ("name",))
        if "name" not in f:
            continue
        name = r.scalar(f["name"], "name") or "?"
        if "rename" in f:
            renames = tuple((a, r.scalar(b, "a new name") or "?") for a, _, b in r.mapping(f.get("map", f["rename"]), "`map`")) \
                if "map" in f else ()
            out.append(A.RenamedModuleDecl(name, r.scalar(f["rename"], "rename") or "?", renames, span=r.span(node)))
            continue
        variables = _variables(r, f["variables"]) if "variables" in f else ()
        commands = tuple(c for n in (r.sequence(f["commands"], "`commands`") if "commands" in f else [])
                         if (c := r.parse(n, "command_only", "a command")) is not None)
        out.append(A.ModuleDecl(name, variables, commands, span=r.span(node)))
    return out


def _globals(r, k, v):
    return [A.GlobalDecl(var, span=var.span) for var in _variables(r, v)]


def _init(r, k, v):
    e = r.expr(v, "`init`")
    return [A.InitDecl(e, span=r.span(k))] if e is not None else []


def _player_blocks(r, k, v):
    out = []
    for name, knode, value in r.mapping(v, "`player_blocks`"):
        f = _fields(r, value, f"player `{name}`", ("modules", "actions"))
        members = tuple(("module", m) for m in (r.names(f["modules"], "modules") if "modules" in f else ())) + \
            tuple(("action", a) for a in (r.names(f["actions"], "actions") if "actions" in f else ()))
        out.append(A.PlayerBlock(name, members, span=r.span(knode)))
    return out


def _reward_blocks(r, k, v):
    out = []
    for name, knode, value in r.mapping(v, "`reward_blocks`"):
        items = tuple(i for n in r.sequence(value, f'rewards "{name}"')
                      if (i := r.parse(n, "reward_item_only", "a reward item")) is not None)
        out.append(A.RewardsBlock(name, items, span=r.span(knode)))
    return out


HANDLERS: dict[str, Handler] = {
    "targets": _targets, "include": _include, "constants": _constants, "layout": _layout, "zones": _zones,
    "robots": _robots, "kinematics": _kinematics, "players": _players, "shelves": _shelves,
    "requests": _requests, "costs": _costs, "rewards": _rewards, "discount": _discount, "labels": _labels,
    "formulas": _formulas, "properties": _properties, "model": _model, "forbid": _forbid, "train": _train,
    "modules": _modules, "globals": _globals, "init": _init, "player_blocks": _player_blocks,
    "reward_blocks": _reward_blocks,
}
