"""Generalisation: a few forbid rules quantified over robots in place of hundreds of per-state
ones, where the counterexamples share the shape of the spec's collision label.

Under absolute kinematics a collision (two robots in one cell, or two robots swapping cells)
happens only when a robot moves into a cell that another robot occupies (it stays, or moves
into the mover's cell: a swap) or that another robot moves into at the same time. So two rules
per direction ``d`` that the counterexamples' robots move in remove every collision:

- *occupied*: ``forbid all r: r.d when any s != r: <s stands on r's target cell>``;
- *contested*: ``forbid all r: r.d when any s < r: <s stands next to r's target cell>``, the
  robot declared later yields (the per-state rules' order); ``> r`` is the second candidate.

A candidate is only a proposal: the refinement loop appends it to the spec text, reloads and
re-checks it, and keeps it only when every safety property then holds and every functional one
keeps its value; otherwise the per-state rules are computed as before (docs/refinement.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scmgc.analysis.semantics import inline
from scmgc.ir.expr import Expr, free_names
from scmgc.verify.explore import ExploredGame
from scmgc.warehouse.predicates import STEPS, swap_var, var

#: What each rule's comment says it forbids (a contested cell's by who yields).
SHAPES = {"occupied": "never into an occupied cell",
          "contested": {"<": "the later robot yields a contested cell", ">": "the earlier robot yields a contested cell"}}


@dataclass(frozen=True)
class QuantifiedRule:
    """``forbid all r: r.<action> when <condition>``, the condition spec text over ``r`` (the
    robot the rule forbids) and ``s`` (another robot)."""

    action: str
    condition: str
    goal: str
    shape: str  # a key of SHAPES
    kind: str = "generalisation"
    note: str = ""

    def line(self) -> str:
        text = f"forbid all r: r.{self.action} when {self.condition}"
        return f"{text}  // {self.note}" if self.note else text


def collision_shaped(explored: ExploredGame, robots: tuple[str, ...], bad: list[Expr]) -> bool:
    """Whether the bad states depend only on the robots' cells and swap monitors (the built-in
    collision label, or a part of it): the shape the quantified rules are proposals for."""
    cells = {var(r, a) for r in robots for a in ("x", "y")}
    swaps = {swap_var(a, b) for i, a in enumerate(robots) for b in robots[i + 1:]}
    names = set().union(*(free_names(inline(e, explored.game)) for e in bad)) & set(explored.variables)
    return bool(names & cells) and names <= cells | swaps


def moving_directions(explored: ExploredGame, bad_choices: np.ndarray) -> list[str]:
    """The directions robots move in during the bad steps (``bad_choices``: a mask over
    choices), in the order of STEPS."""
    used: set[str] = set()
    joints = np.unique(explored.choice_joint[bad_choices], axis=0) if bad_choices.any() else ()
    for row in joints:
        for i, a in enumerate(row):
            if a >= 0:
                label = explored.player_actions[i][a]
                used.update(d for d in STEPS if label.endswith(f"_{d}"))
    return [d for d in STEPS if d in used]


def candidates(directions: list[str], goal: str) -> list[list[QuantifiedRule]]:
    """The candidate rule sets, in order: the later declared robot yields, then the earlier."""
    return [[occupied(d, goal) for d in directions] + [contested(d, order, goal) for d in directions]
            for order in ("<", ">")]


def occupied(direction: str, goal: str) -> QuantifiedRule:
    dx, dy = STEPS[direction]
    return _rule(direction, f"any s != r: {_at(dx, dy)}", goal, "occupied", SHAPES["occupied"])


def contested(direction: str, order: str, goal: str) -> QuantifiedRule:
    dx, dy = STEPS[direction]
    # the target's neighbours, except the mover's own cell
    cells = [(dx + ex, dy + ey) for ex, ey in STEPS.values() if (ex, ey) != (-dx, -dy)]
    return _rule(direction, f"any s {order} r: " + " | ".join(_at(x, y) for x, y in cells), goal, "contested",
                 SHAPES["contested"][order])


def _rule(direction: str, condition: str, goal: str, shape: str, says: str) -> QuantifiedRule:
    return QuantifiedRule(direction, condition, goal, shape, note=f"refine: {goal}, generalised: {says}")


def _at(dx: int, dy: int) -> str:
    """``s.x = r.x + dx & s.y = r.y + dy``, offsets of 0 left out."""
    def offset(axis: str, d: int) -> str:
        return f"s.{axis} = r.{axis}" + ("" if d == 0 else f" {'+' if d > 0 else '-'} {abs(d)}")

    return f"{offset('x', dx)} & {offset('y', dy)}"
