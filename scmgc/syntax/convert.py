"""``scmgc convert``: a spec's AST written as a ``.scmg`` spec or as its YAML form.

Both forms map one-to-one onto the AST, so a conversion is a printer per item kind. What does
not survive: comments (the AST has none, except a forbid rule's), and the interleaving of item
kinds in a YAML file (its keys group them; the order within each kind is kept, which is all the
compiled model depends on). Includes stay includes: the included files are not converted.

>>> from scmgc.syntax.parser import parse_text
>>> spec = parse_text('scmg s\\nconst n = 2\\nlabel big = n > 1 & true\\n', "s.scmg")
>>> print(to_yaml(spec), end="")
scmg: s
constants:
  n: 2
labels:
  big: n > 1 & true
>>> print(to_dsl(spec), end="")
scmg s
const n = 2
label big = n > 1 & true
"""

from __future__ import annotations

from textwrap import dedent
from typing import Callable

import yaml

from scmgc.diagnostics import SpecError
from scmgc.ir.expr import Expr, Lit
from scmgc.syntax import ast as A
from scmgc.syntax.spec_printer import print_spec_expr as ex


def _number(v: float | bool) -> str:
    return ("true" if v else "false") if isinstance(v, bool) else repr(v)


def _name(name: str) -> str:
    from scmgc.syntax.errors import spec_keywords

    return name if name.isidentifier() and name not in spec_keywords() else f'"{name}"'


def _cell(c: A.Cell) -> str:
    return f"({ex(c.x)}, {ex(c.y)})"


def _part(p: A.CellRange) -> str:
    return _cell(p.start) + (f"..{_cell(p.end)}" if p.end is not None else "")


def _train_value(v: object) -> str:
    if isinstance(v, A.TrainBlock):
        return "{ " + "  ".join(f"{e.key} = {_train_value(e.value)}" for e in v.entries) + " }"
    if isinstance(v, tuple):
        return "[" + ", ".join(_train_value(x) for x in v) + "]"
    if isinstance(v, str):
        return v if v.isidentifier() else f'"{v}"'
    return _number(v)  # type: ignore[arg-type]


def _assignments(u: A.UpdateDecl) -> str:
    return " & ".join(f"({a.variable}'={ex(a.value)})" for a in u.assignments) or "true"


def command_text(c: A.CommandDecl) -> str:
    updates = " + ".join(_assignments(u) if u.probability is None else f"{ex(u.probability)} : {_assignments(u)}"
                         for u in c.updates)
    return f"[{', '.join(c.actions)}] {ex(c.guard)} -> {updates};"


def reward_item_text(i: A.RewardItemDecl) -> str:
    actions = "" if i.actions is None else f"[{', '.join(i.actions)}] "
    return f"{actions}{ex(i.guard)} : {ex(i.value)};"


def _var_type(v: A.VarDecl) -> str:
    return "bool" if v.type == "bool" else f"[{ex(v.type.lo)}..{ex(v.type.hi)}]"


def _var(v: A.VarDecl) -> str:
    return f"{v.name} : {_var_type(v)}" + (f" init {ex(v.init)}" if v.init is not None else "") + ";"


# --- the .scmg form: one printer per item kind ----------------------------------------------------------

_DSL: dict[type, Callable[[object], str]] = {
    A.ConstDecl: lambda d: f"const {d.type + ' ' if d.type else ''}{d.name}" + (f" = {ex(d.value)}" if d.value is not None else ""),
    A.TargetsDecl: lambda d: "targets " + ", ".join(d.names),
    A.IncludeDecl: lambda d: f'include "{d.path}"',
    A.LayoutGrid: lambda d: f"layout {d.name + ' ' if d.name else ''}= \"\"\"" + ("" if d.text.startswith("\n") else "\n")
    + d.text.rstrip() + '\n"""',
    A.LayoutParametric: lambda d: f"layout {d.name + ' ' if d.name else ''}= parametric("
    + ", ".join(f"{k}={ex(v)}" for k, v in d.args) + ")",
    A.ZoneDecl: lambda d: f"zone {d.name} = [" + ", ".join(_part(p) for p in d.parts) + "]",
    A.RobotDecl: lambda d: f"robot {d.name}" + (
        "" if d.start is None else f" at {_cell(d.start) if isinstance(d.start, A.Cell) else d.start}")
    + (f" facing {d.facing}" if d.facing else "") + (f" capacity {ex(d.capacity)}" if d.capacity is not None else ""),
    A.KinematicsDecl: lambda d: f"kinematics {d.name}",
    A.PlayerDecl: lambda d: f"player {d.name} = " + ", ".join(d.robots),
    A.ShelvesDecl: lambda d: f"shelves {ex(d.count)}",
    A.RequestsDecl: lambda d: f"requests {ex(d.size)}" + (f" {d.replacement}" if d.replacement else ""),
    A.CostDecl: lambda d: f"cost {d.name}" + (f"({d.param})" if d.param else "")
    + (f" = {ex(d.expr)}" if d.expr is not None else "") + f" limit {ex(d.limit)}",
    A.RewardDecl: lambda d: f"reward {d.name}" + (f"({d.param})" if d.param else "")
    + f" = {ex(d.condition)} : {ex(d.value)}" + (f" {d.scope}" if d.scope else ""),
    A.DiscountDecl: lambda d: f"discount {ex(d.value)}",
    A.AbstractionDecl: lambda d: "model { " + "; ".join(
        [f"keep {', '.join(d.keep)}"] * bool(d.keep) + [f"drop {', '.join(d.drop)}"] * bool(d.drop)) + " }",
    A.ForbidDecl: lambda d: f"{d.head} when {ex(d.when)}" + (f"  // {d.comment}" if d.comment else ""),
    A.TrainDecl: lambda d: "train " + (f"{d.algorithm} " if d.algorithm else "") + _train_value(d.body),
    A.LabelDecl: lambda d: f"label {_name(d.name) if not d.quoted else chr(34) + d.name + chr(34)} = {ex(d.expr)}",
    A.FormulaDecl: lambda d: f"formula {d.name} = {ex(d.expr)}",
    A.PropertyDecl: lambda d: f"{d.tag} " + (f"{_name(d.name)}: " if d.name else ": ") + ex(d.formula)
    + (f" expect {_number(d.expect)}" if d.expect is not None else ""),
    A.ModuleDecl: lambda d: "\n".join([f"module {d.name}", *(f"  {_var(v)}" for v in d.variables),
                                       *(f"  {command_text(c)}" for c in d.commands), "endmodule"]),
    A.RenamedModuleDecl: lambda d: f"module {d.name} = {d.source} ["
    + ", ".join(f"{a} = {b}" for a, b in d.renames) + "] endmodule",
    A.GlobalDecl: lambda d: f"global {_var(d.variable)}",
    A.InitDecl: lambda d: f"init {ex(d.expr)} endinit",
    A.PlayerBlock: lambda d: f"player {d.name}\n  "
    + ", ".join(n if k == "module" else f"[{n}]" for k, n in d.members) + "\nendplayer",
    A.RewardsBlock: lambda d: "\n".join([f'rewards "{d.name}"', *(f"  {reward_item_text(i)}" for i in d.items),
                                         "endrewards"]),
}


def to_dsl(spec: A.Spec) -> str:
    """``spec`` as a ``.scmg`` spec."""
    lines = [f"scmg {spec.name}"] if spec.name else []
    return "\n".join(lines + [_DSL[type(item)](item) for item in spec.items]) + "\n"


# --- the YAML form ------------------------------------------------------------------------------------------


class _Block(str):
    """A string dumped as a YAML literal block (``|``): layout grids."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(_Block, lambda d, s: d.represent_scalar("tag:yaml.org,2002:str", str(s), style="|"))
# Lists of plain values (cells, targets, seeds) on one line; everything else in block style.
_Dumper.add_representer(list, lambda d, xs: d.represent_sequence(
    "tag:yaml.org,2002:seq", xs, flow_style=all(not isinstance(x, (list, dict)) for x in xs)))


def _value(e: Expr) -> object:
    """A literal as a YAML value, any other expression as its DSL text."""
    return e.value if isinstance(e, Lit) else ex(e)


def _yaml_cell(c: A.Cell) -> list:
    return [_value(c.x), _value(c.y)]


def _yaml_var(v: A.VarDecl) -> dict:
    out: dict = {"type": "bool"} if v.type == "bool" else {"range": f"{ex(v.type.lo)}..{ex(v.type.hi)}"}
    return out | ({"init": _value(v.init)} if v.init is not None else {})


def _train_plain(v: object) -> object:
    if isinstance(v, A.TrainBlock):
        return {e.key: _train_plain(e.value) for e in v.entries}
    return [_train_plain(x) for x in v] if isinstance(v, tuple) else v


def _const(d: A.ConstDecl) -> object:
    if d.type is None:
        return None if d.value is None else _value(d.value)
    return {"type": d.type} | ({"value": _value(d.value)} if d.value is not None else {})


def _optional(**fields: object) -> dict:
    return {k: v for k, v in fields.items() if v is not None}


#: item kind -> (YAML key, how the key holds items: "one" value, a "list", a "map" by name, or a
#: "merge" of mappings; the item's entry)
_YAML: dict[type, tuple[str, str, Callable[[object], object]]] = {
    A.ConstDecl: ("constants", "map", lambda d: (d.name, _const(d))),
    A.TargetsDecl: ("targets", "one", lambda d: list(d.names)),
    A.IncludeDecl: ("include", "list", lambda d: d.path),
    A.LayoutGrid: ("layout", "one", lambda d: _optional(name=d.name, grid=_Block(dedent(d.text).strip("\n") + "\n"))),
    A.LayoutParametric: ("layout", "one", lambda d: _optional(name=d.name, parametric={k: _value(v) for k, v in d.args})),
    A.ZoneDecl: ("zones", "map", lambda d: (d.name, [
        _yaml_cell(p.start) if p.end is None else {"from": _yaml_cell(p.start), "to": _yaml_cell(p.end)}
        for p in d.parts])),
    A.RobotDecl: ("robots", "list", lambda d: _optional(
        name=d.name, at=_yaml_cell(d.start) if isinstance(d.start, A.Cell) else d.start, facing=d.facing,
        capacity=None if d.capacity is None else _value(d.capacity))),
    A.KinematicsDecl: ("kinematics", "one", lambda d: d.name),
    A.PlayerDecl: ("players", "map", lambda d: (d.name, list(d.robots))),
    A.ShelvesDecl: ("shelves", "one", lambda d: _value(d.count)),
    A.RequestsDecl: ("requests", "one", lambda d: _optional(size=_value(d.size), replacement=d.replacement)),
    A.CostDecl: ("costs", "list", lambda d: _optional(
        name=d.name, param=d.param, expr=None if d.expr is None else ex(d.expr), limit=_value(d.limit))),
    A.RewardDecl: ("rewards", "list", lambda d: _optional(
        name=d.name, param=d.param, condition=ex(d.condition), value=_value(d.value), scope=d.scope)),
    A.DiscountDecl: ("discount", "one", lambda d: _value(d.value)),
    A.AbstractionDecl: ("model", "one", lambda d: {"keep": list(d.keep), "drop": list(d.drop)}),
    A.ForbidDecl: ("forbid", "list", lambda d: _optional(**{"for_all" if d.for_all else "robot": d.robot},
                                                         action=d.action, when=ex(d.when), comment=d.comment)),
    A.TrainDecl: ("train", "map", lambda d: (d.algorithm or A.DEFAULT_TRAIN_KEY, _train_plain(d.body))),
    A.LabelDecl: ("labels", "map", lambda d: (d.name, ex(d.expr))),
    A.FormulaDecl: ("formulas", "map", lambda d: (d.name, ex(d.expr))),
    A.PropertyDecl: ("properties", "list", lambda d: _optional(name=d.name, tag=d.tag, formula=ex(d.formula),
                                                               expect=d.expect)),
    A.ModuleDecl: ("modules", "list", lambda d: {"name": d.name, "variables": {v.name: _yaml_var(v) for v in d.variables},
                                                 "commands": [command_text(c) for c in d.commands]}),
    A.RenamedModuleDecl: ("modules", "list", lambda d: {"name": d.name, "rename": d.source, "map": dict(d.renames)}),
    A.GlobalDecl: ("globals", "map", lambda d: (d.variable.name, _yaml_var(d.variable))),
    A.InitDecl: ("init", "one", lambda d: ex(d.expr)),
    A.PlayerBlock: ("player_blocks", "map", lambda d: (d.name, {
        "modules": [n for k, n in d.members if k == "module"], "actions": [n for k, n in d.members if k == "action"]})),
    A.RewardsBlock: ("reward_blocks", "map", lambda d: (d.name, [reward_item_text(i) for i in d.items])),
}


def to_yaml(spec: A.Spec) -> str:
    """``spec`` in its YAML form; a construct the YAML form holds once (``targets``, ``layout``,
    ...) given twice is a :class:`SpecError` (the spec would not check either)."""
    doc: dict[str, object] = {"scmg": spec.name} if spec.name else {}
    for item in spec.items:
        key, how, entry = _YAML[type(item)]
        value = entry(item)
        if how == "one":
            if key in doc:
                raise SpecError(f"cannot convert: the spec has two `{key}` declarations", item.span,
                                hint="the YAML form holds one; remove the other")
            doc[key] = value
        elif how == "list":
            doc.setdefault(key, []).append(value)  # type: ignore[union-attr]
        else:
            name, body = value
            doc.setdefault(key, {})[name] = body  # type: ignore[index]
    return yaml.dump(doc, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100, default_flow_style=False)
