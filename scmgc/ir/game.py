"""The game IR: a safety-constrained Markov game as guarded commands (PRISM-games' model).

A :class:`Game` is the single interchange format of scmgc: the spec front end lowers into it,
the PRISM importer reads into it, passes rewrite it (with :func:`dataclasses.replace`, never in
place), and every backend and the verifier read it. Names follow PRISM: a module owns its
variables and only its own commands write them; globals may be written by any module.

Semantics of actions per model type:

- ``mdp``: PRISM's synchronous product. Commands labelled ``[a]`` in several modules fire
  together; unlabelled commands interleave.
- ``smg``: as ``mdp``, plus each state is controlled by the one player owning the enabled
  actions/modules (players list modules for unlabelled commands and actions).
- ``csg``: each player picks one of its actions at once (idle if none is enabled); a command
  with ``actions=("a1",)`` fires when its player chose a1, one with ``actions=("a1", "b2")``
  when the players chose a1 *and* b2 (PRISM-games' joint labels ``[a1,b2]``), overriding
  ``[a1]``; unlabelled commands of a module no player owns take part in every joint move
  (see ``docs/verification.md`` for PRISM-games' rules in full).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from scmgc.diagnostics import Span
from scmgc.ir.expr import Expr
from scmgc.ir.props import Property

#: How far a command's probabilities may sum from 1 and still be one distribution: PRISM's
#: default (its `-sumroundoff`, 1e-5). The one tolerance: the spec's checks, the IR's validation,
#: the explorer and the env kernel all accept and refuse the same sums.
PROBABILITY_TOLERANCE = 1e-5

ModelType = Literal["csg", "smg", "mdp"]
MODEL_TYPES: tuple[ModelType, ...] = ("csg", "smg", "mdp")


@dataclass(frozen=True)
class Constant:
    """``const int name = value;`` (``value`` None: undefined until ``-D name=...``)."""

    name: str
    type: Literal["int", "double", "bool"]
    value: Expr | None = None
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class IntType:
    """``[lo..hi]``; bounds may reference constants until folded."""

    lo: Expr
    hi: Expr


@dataclass(frozen=True)
class BoolType:
    pass


@dataclass(frozen=True)
class Variable:
    """A bounded state variable. ``init`` None means the type's default (``lo`` / ``false``)
    unless the game has an ``init ... endinit`` predicate."""

    name: str
    type: IntType | BoolType
    init: Expr | None = None
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Assignment:
    """``(x' = value)``."""

    variable: str
    value: Expr


@dataclass(frozen=True)
class Update:
    """``probability : (x'=..) & (y'=..)``; no assignments is PRISM's ``true`` (stay)."""

    probability: Expr
    assignments: tuple[Assignment, ...] = ()


@dataclass(frozen=True)
class Command:
    """``[actions] guard -> updates;``.

    ``actions`` is ``()`` for an unlabelled command, ``("a",)`` for ``[a]``, and several names
    for a CSG joint label ``[a1,b2]``. ``origin`` says where the command came from (e.g.
    ``"specs/x.scmg:12 robot r1, action up"``); backends print it as a comment."""

    actions: tuple[str, ...]
    guard: Expr
    updates: tuple[Update, ...]
    origin: str | None = field(default=None, compare=False)
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Module:
    name: str
    variables: tuple[Variable, ...]
    commands: tuple[Command, ...]
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Player:
    """A player of an SMG/CSG: the modules whose unlabelled commands it controls and its actions."""

    name: str
    modules: tuple[str, ...] = ()
    actions: tuple[str, ...] = ()
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Formula:
    """``formula name = expr;`` (a macro, inlined wherever ``name`` is referenced)."""

    name: str
    expr: Expr
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Label:
    """``label "name" = expr;``."""

    name: str
    expr: Expr
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class RewardItem:
    """One line of a reward structure.

    ``actions`` None: a state reward ``guard : value;``. ``()``: a reward on unlabelled
    transitions ``[] guard : value;``. ``("a",)`` / ``("a1","b2")``: on transitions labelled
    ``[a]`` / joint action ``[a1,b2]`` (CSG)."""

    guard: Expr
    value: Expr
    actions: tuple[str, ...] | None = None


@dataclass(frozen=True)
class RewardStructure:
    """``rewards "name" ... endrewards``. Costs ``C^i_j`` of the paper (eq. 2) are reward
    structures with ``kind="cost"``, the ``limit`` c^i_j, and the ``agent`` i they charge."""

    name: str
    items: tuple[RewardItem, ...]
    kind: Literal["reward", "cost"] = "reward"
    limit: float | None = None
    agent: str | None = None
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Cancellable:
    """An action whose effect the model takes but the real system may cancel, with the effect of
    ``becomes`` instead, in states where ``when`` holds. The warehouse layer drops where shelves
    stand, so a loaded rware robot's ``forward`` into a shelf cell, or an empty one's
    ``toggle_load`` under a shelf cell, may be cancelled by a shelf the model does not track (its
    effect is then ``noop``'s). Model checking is unaffected (every real step is a model step);
    a shield must keep every outcome safe (scmgc/shield/cancellation.py)."""

    action: str
    when: Expr
    becomes: str


@dataclass(frozen=True)
class Game:
    """A whole model with its properties."""

    name: str
    model_type: ModelType
    constants: tuple[Constant, ...] = ()
    globals: tuple[Variable, ...] = ()
    modules: tuple[Module, ...] = ()
    players: tuple[Player, ...] = ()
    formulas: tuple[Formula, ...] = ()
    labels: tuple[Label, ...] = ()
    rewards: tuple[RewardStructure, ...] = ()
    init: Expr | None = None
    properties: tuple[Property, ...] = ()
    #: Free-form notes that backends print as a header comment (e.g. the abstraction kept).
    notes: tuple[str, ...] = ()
    #: Actions the real system may cancel (see :class:`Cancellable`); read by shields only.
    cancellable: tuple[Cancellable, ...] = ()

    # --- lookups (derived, never stored) ---

    def all_variables(self) -> tuple[Variable, ...]:
        return self.globals + tuple(v for m in self.modules for v in m.variables)

    def variable(self, name: str) -> Variable | None:
        return next((v for v in self.all_variables() if v.name == name), None)

    def module(self, name: str) -> Module | None:
        return next((m for m in self.modules if m.name == name), None)

    def constant(self, name: str) -> Constant | None:
        return next((c for c in self.constants if c.name == name), None)

    def owner_of(self, variable: str) -> str | None:
        """The module owning ``variable``, or None for a global."""
        return next((m.name for m in self.modules if any(v.name == variable for v in m.variables)), None)

    def actions(self) -> tuple[str, ...]:
        """Every action name used by a command, in first-use order."""
        seen: dict[str, None] = {}
        for m in self.modules:
            for c in m.commands:
                for a in c.actions:
                    seen.setdefault(a, None)
        return tuple(seen)

    def player_of_action(self, action: str) -> Player | None:
        return next((p for p in self.players if action in p.actions), None)

