"""The warehouse domain model: what a spec's warehouse layer says, resolved and checked.

This is the interface between the spec front end (:mod:`scmgc.sema`, which builds a
:class:`Warehouse` from the AST) and the warehouse lowering (:mod:`scmgc.lower.warehouse`, which
turns it into game-IR modules, formulas, labels and cost/reward structures). User expressions
(costs, rewards, labels, forbid conditions) are IR expressions in which robot parameters appear
as ``Ref`` and warehouse predicates as ``Call`` (see :data:`BUILTIN_PREDICATES`); lowering
expands them.

Coordinates are ``(x, y)`` with x the column from the left and y the row from the top, as in
rware; the layout text's first line is row 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from scmgc.diagnostics import Span
from scmgc.ir.expr import Expr

Coord = tuple[int, int]
Kinematics = Literal["absolute", "heading"]
Heading = Literal["up", "down", "left", "right"]

#: Actions per kinematics, in the order rware / the paper number them.
ACTIONS: dict[str, tuple[str, ...]] = {
    "absolute": ("up", "down", "left", "right", "load", "unload"),   # the paper, Section 5.1
    "heading": ("noop", "forward", "left", "right", "toggle_load"),  # rware's Action enum
}

#: What a ``model { keep ...; drop ... }`` block may name: the parts of a robot the lowering can
#: keep as variables, and what it can only drop (nondeterminism in the model).
KEEPABLE = frozenset({"position", "heading", "load"})
DROPPABLE = frozenset({"requests", "shelves"})


@dataclass(frozen=True)
class BuiltinPredicate:
    """A warehouse predicate usable in spec expressions; ``params`` name the argument kinds:
    ``robot`` (a robot or robot parameter), ``robots`` (a robot, ``others`` or ``all``),
    ``zone`` (a zone name, ``goal``/``shelf``/``corridor`` built in), ``int``."""

    name: str
    params: tuple[str, ...]
    doc: str
    transition: bool = False  # True: depends on the joint action (e.g. a swap), not only on the state


BUILTIN_PREDICATES: dict[str, BuiltinPredicate] = {
    p.name: p
    for p in (
        BuiltinPredicate("same_cell", ("robot", "robots"), "r shares its cell with one of the robots"),
        BuiltinPredicate("swap", ("robot", "robots"), "r and one of the robots exchanged cells in this step", True),
        BuiltinPredicate("collision", ("robot", "robots"), "same_cell or swap", True),
        BuiltinPredicate("adjacent", ("robot", "robots"), "r is 4-adjacent to one of the robots"),
        BuiltinPredicate("at", ("robot", "zone"), "r stands on a cell of the zone"),
        BuiltinPredicate("load", ("robot",), "the number of shelves r carries (an int)"),
        BuiltinPredicate("carrying", ("robot",), "load(r) > 0"),
        BuiltinPredicate("shelf_bump", ("robot",), "r, loaded, tried to move into a shelf cell", True),
        BuiltinPredicate("wall_bump", ("robot",), "r tried to move into a wall or off the grid", True),
        BuiltinPredicate("delivered", ("robot",), "r unloaded a requested shelf at a goal in this step", True),
    )
}


@dataclass(frozen=True)
class Layout:
    """The grid: every cell is a corridor unless it is a shelf, goal or wall."""

    width: int
    height: int
    shelves: frozenset[Coord]
    goals: tuple[Coord, ...]
    walls: frozenset[Coord] = frozenset()
    #: Named zones (user zones plus the built-ins ``goal``, ``shelf``, ``corridor``), sorted by name.
    zones: tuple[tuple[str, frozenset[Coord]], ...] = ()
    span: Span | None = field(default=None, compare=False, repr=False)

    def zone(self, name: str) -> frozenset[Coord] | None:
        return dict(self.zones).get(name)

    def cells(self) -> list[Coord]:
        """Every cell a robot may stand on (all but walls), row by row."""
        return [(x, y) for y in range(self.height) for x in range(self.width) if (x, y) not in self.walls]


@dataclass(frozen=True)
class Robot:
    name: str
    #: A cell, a zone name, or ``"random"`` (any free corridor cell: nondeterministic in the model).
    start: Coord | str
    facing: Heading | None = None
    capacity: int = 1
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Requests:
    """rware's request queue: ``size`` shelves requested at once, replaced uniformly at random."""

    size: int
    replacement: Literal["uniform"] = "uniform"
    shelves: int | None = None  # how many shelves exist; None: every shelf cell holds one


@dataclass(frozen=True)
class CostSpec:
    """``cost name(r) = expr limit c``: the paper's C^i_j with limit c^i_j, charged to each robot
    (``param`` names the robot parameter; None for a global cost)."""

    name: str
    expr: Expr
    limit: float
    param: str | None = "r"
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class RewardSpec:
    """``reward name = expr : value``; ``scope`` as rware: ``individual`` (the robot that earned it),
    ``global`` (every robot), ``two_stage`` (rware's split between the delivery and the return)."""

    name: str
    condition: Expr
    value: Expr
    scope: Literal["individual", "global", "two_stage"] = "individual"
    param: str | None = "r"
    discount: float = 0.99
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Forbid:
    """``forbid r1.up when cond``: robot ``robot`` may not take ``action`` where ``cond`` holds.
    ``cond`` may mention other robots' chosen actions as ``Call("does", (Ref(robot), Ref(action)))``."""

    robot: str
    action: str
    when: Expr
    comment: str | None = None
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Abstraction:
    """``model { keep ...; drop ... }``: what the verification model tracks. Dropped parts become
    nondeterminism, so the model over-approximates the environment (sound for safety)."""

    keep: frozenset[str] = frozenset({"position", "heading", "load"})
    drop: frozenset[str] = frozenset({"requests"})


@dataclass(frozen=True)
class Warehouse:
    layout: Layout
    robots: tuple[Robot, ...]
    kinematics: Kinematics = "absolute"
    #: Coalitions: player name → robot names (default: one player per robot, named after it).
    players: tuple[tuple[str, tuple[str, ...]], ...] = ()
    requests: Requests | None = None
    costs: tuple[CostSpec, ...] = ()
    rewards: tuple[RewardSpec, ...] = ()
    forbids: tuple[Forbid, ...] = ()
    abstraction: Abstraction = Abstraction()
