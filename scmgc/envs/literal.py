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


def from_literal(value):
    """The IR a :func:`to_literal` literal describes."""
    if isinstance(value, dict):
        name = value.get("$")
        if name == "frozenset":
            return frozenset(from_literal(v) for v in value["items"])
        if name not in NODES:
            raise ValueError(f"not a node of the game IR: {name!r}")
        return NODES[name](**{k: from_literal(v) for k, v in value.items() if k != "$"})
    if isinstance(value, (tuple, list)):
        return tuple(from_literal(v) for v in value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise ValueError(f"not part of a game literal: a {type(value).__name__}")

