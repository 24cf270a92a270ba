"""The game IR as a Python literal (dicts, tuples, strings, numbers) and back.

An emitted env carries the model its dynamics read as data, not as code: a node is a dict
``{"$": "Binary", "op": "&", "left": ..., "right": ...}`` (no IR field holds a dict, so reading
is unambiguous), names are strings printed with ``repr``, and reading accepts only the IR's own
classes. Spans and command origins (positions in the source) and properties (the env does not
check them) are left out.

>>> from scmgc.ir.expr import Binary, Lit, Ref
>>> lit = to_literal(Binary("<", Ref("x"), Lit(3)))
>>> lit
{'$': 'Binary', 'op': '<', 'left': {'$': 'Ref', 'name': 'x'}, 'right': {'$': 'Lit', 'value': 3}}
>>> from_literal(lit) == Binary("<", Ref("x"), Lit(3))
True

An emitted module carries the game as a **node table** (:func:`to_table`): one flat entry per
distinct node, children referred to as ``{"@": i}`` (an earlier entry), so a subtree the game
repeats (a refined guard in every joint command) is written once, and the text nests only a
few levels whatever the depth of an expression (a nested literal of a long guard grows with the
square of its depth once indented, and Python refuses to parse 200 nested brackets).

>>> table = to_table(Binary("&", Binary("<", Ref("x"), Lit(3)), Binary("<", Ref("x"), Lit(3))))
>>> table["nodes"][2], table["root"]
({'$': 'Binary', 'op': '<', 'left': {'@': 0}, 'right': {'@': 1}}, {'@': 3})
>>> len(table["nodes"])  # x < 3 once
4
>>> from_table(table) == Binary("&", Binary("<", Ref("x"), Lit(3)), Binary("<", Ref("x"), Lit(3)))
True
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass

from scmgc.ir import expr as E
from scmgc.ir import game as G
from scmgc.syntax.ast import Quantifier
from scmgc.warehouse import model as W

NODES = {cls.__name__: cls for cls in (
    E.Lit, E.Ref, E.LabelRef, E.Unary, E.Binary, E.Ite, E.Call,
    G.Constant, G.IntType, G.BoolType, G.Variable, G.Assignment, G.Update, G.Command, G.Module, G.Player,
    G.Formula, G.Label, G.RewardItem, G.RewardStructure, G.Cancellable, G.Game,
    # The warehouse layer, for the warehouse env of a warehouse spec.
    Quantifier, W.Layout, W.Robot, W.Requests, W.CostSpec, W.RewardSpec, W.Forbid, W.Abstraction, W.Warehouse,
)}
#: Fields not carried: positions in the source, and what only a model checker reads.
SKIPPED = frozenset({"span", "origin", "properties"})


def to_literal(value):
    """``value`` (an IR node, or tuples/scalars of them) as a literal."""
    if is_dataclass(value) and not isinstance(value, type):
        name = type(value).__name__
        if NODES.get(name) is not type(value):
            raise TypeError(f"no literal for {name}: the gym backend carries only the game IR's own nodes")
        out = {"$": name}
        for f in fields(value):
            if f.name not in SKIPPED:
                out[f.name] = to_literal(getattr(value, f.name))
        return out
    if isinstance(value, tuple):
        return tuple(to_literal(v) for v in value)
    if isinstance(value, frozenset):  # sorted, so that the emitted text is reproducible
        return {"$": "frozenset", "items": tuple(sorted(to_literal(v) for v in value))}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"no literal for a {type(value).__name__} in the game IR")


def from_literal(value, built: list | tuple = ()):
    """The IR a :func:`to_literal` literal describes; ``built``: the nodes a node table's
    ``{"@": i}`` references name (:func:`from_table`; a plain literal has none)."""
    if isinstance(value, dict) and set(value) == {"@"}:
        i = value["@"]
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(built):
            raise ValueError(f"node table: a reference to {i!r}, not an earlier entry (0..{len(built) - 1})")
        return built[i]
    if isinstance(value, dict):
        name = value.get("$")
        if name == "frozenset":
            return frozenset(from_literal(v, built) for v in value["items"])
        if name not in NODES:
            raise ValueError(f"not a node of the game IR: {name!r}")
        return NODES[name](**{k: from_literal(v, built) for k, v in value.items() if k != "$"})
    if isinstance(value, (tuple, list)):
        return tuple(from_literal(v, built) for v in value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise ValueError(f"not part of a game literal: a {type(value).__name__}")


def to_table(value) -> dict:
    """``value`` as a node table ``{"nodes": (entry, ...), "root": ...}``: each distinct node once,
    after its children (entries refer only to earlier ones)."""
    nodes: list[dict] = []
    seen: dict[str, int] = {}
    # A node object the IR holds in many places (the lowering puts one forbid condition in many
    # guards) is read once: the value is alive throughout, so an id names one node.
    done: dict[int, dict] = {}

    def inline(v):
        if id(v) in done:
            return done[id(v)]
        if is_dataclass(v) and not isinstance(v, type):
            name = type(v).__name__
            if NODES.get(name) is not type(v):
                raise TypeError(f"no literal for {name}: the gym backend carries only the game IR's own nodes")
            entry = {"$": name, **{f.name: inline(getattr(v, f.name)) for f in fields(v) if f.name not in SKIPPED}}
            key = repr(entry)  # flat, so cheap: equal subtrees get equal entries
            if key not in seen:
                seen[key] = len(nodes)
                nodes.append(entry)
            ref = done[id(v)] = {"@": seen[key]}
            return ref
        if isinstance(v, tuple):
            return tuple(inline(x) for x in v)
        if isinstance(v, frozenset):  # sorted, so that the emitted text is reproducible
            return {"$": "frozenset", "items": tuple(sorted((inline(x) for x in v), key=repr))}
        if v is None or isinstance(v, (bool, int, float, str)):
            return v
        raise TypeError(f"no literal for a {type(v).__name__} in the game IR")

    root = inline(value)
    return {"nodes": tuple(nodes), "root": root}


def from_table(table) -> object:
    """The IR a :func:`to_table` table describes (a reference must name an earlier entry)."""
    if not isinstance(table, dict) or set(table) != {"nodes", "root"} or not isinstance(table["nodes"], (tuple, list)):
        raise ValueError('a node table is {"nodes": (entry, ...), "root": ...}')
    built: list = []
    for entry in table["nodes"]:
        if not (isinstance(entry, dict) and entry.get("$") in NODES):
            raise ValueError(f"node table: an entry must be a node of the game IR, not {str(entry)[:60]}")
        built.append(from_literal(entry, built))
    return from_literal(table["root"], built)


def table_source(table: dict, indent: str = "    ") -> str:
    """A :func:`to_table` table as Python source, one entry a line (``repr`` of data only)."""
    lines = "".join(f"{indent * 2}{entry!r},\n" for entry in table["nodes"])
    return f"{{\n{indent}'nodes': (\n{lines}{indent}),\n{indent}'root': {table['root']!r},\n}}"
