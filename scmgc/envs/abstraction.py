"""The abstraction: a warehouse env state (a snapshot) → the verification model's state.

The spec's ``model { keep ...; drop ... }`` decides what the model tracks; the lowering
(:mod:`scmgc.lower.warehouse`) has one variable per kept part of each robot: ``r_x``, ``r_y``,
``r_load`` and, under heading kinematics, ``r_dir``. Everything else a snapshot holds is dropped:
``step``, ``shelves`` (where shelves stand, which one a robot carries: only *whether* it carries
one is kept) and ``requests``; so is ``heading`` where the model has no ``r_dir`` (absolute
kinematics). The swap monitors ``swap_a_b`` say whether the step *into* the state was a swap; a
snapshot does not know, so they are false unless given. This one function serves the shield
wrapper, the runtime checks (``scmgc check SPEC --init SNAPSHOT``) and the fidelity tests.

>>> from scmgc.warehouse.layout import parse_grid
>>> from scmgc.lower.warehouse import lower_warehouse
>>> from scmgc.warehouse.model import Robot, Warehouse
>>> wh = Warehouse(parse_grid("...\\n.x.\\n.g."), (Robot("r1", (0, 0)), Robot("r2", (2, 0))))
>>> game = lower_warehouse(wh).game("w")
>>> model_state(game, {"step": 3, "robots": {"r1": {"x": 1, "y": 1, "heading": "up", "carrying": 0},
...                                         "r2": {"x": 2, "y": 2, "heading": "left", "carrying": None}},
...                    "shelves": [[1, 1]], "requests": [0]})
{'r1_x': 1, 'r1_y': 1, 'r1_load': 1, 'r2_x': 2, 'r2_y': 2, 'r2_load': 0, 'swap_r1_r2': False}
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from scmgc.diagnostics import SpecError
from scmgc.ir.game import BoolType, Game
from scmgc.passes.runtime_snapshot import ROBOT_ATTRIBUTES, complete_assignment, snapshot_assignment


def model_state(game: Game, snapshot: Mapping[str, Any], swaps: Mapping[str, bool] | None = None,
                where: str = "snapshot") -> dict[str, int | bool]:
    """Every variable of ``game``, in the explorer's order, for the env state ``snapshot``;
    ``swaps`` gives monitor flags (``{"swap_r1_r2": True}``) where the last step was a swap.
    The reading of a snapshot is :func:`scmgc.passes.runtime_snapshot.snapshot_assignment`'s,
    the one ``scmgc check --init`` uses."""
    assignment = snapshot_assignment(dict(snapshot), where)
    for v in game.all_variables():
        if v.name.startswith("swap_") and isinstance(v.type, BoolType):
            assignment[v.name] = bool((swaps or {}).get(v.name, False))
    values = complete_assignment(game, assignment)
    missing = [v.name for v in game.all_variables() if v.name not in values]
    if missing:
        raise SpecError(f"{where}: the snapshot does not determine the model's variables {', '.join(missing)}",
                        hint="a warehouse snapshot gives every robot of the spec")
    return {v.name: values[v.name] for v in game.all_variables()}


def model_arrays(game: Game, robots: Sequence[str], robot_values: Mapping[str, np.ndarray]) -> np.ndarray:
    """:func:`model_state` of N states at once: ``robot_values`` maps ``x``, ``y``, ``load``,
    ``heading`` (codes) to (N, robots) arrays; returns (N, n_vars) int64 in the explorer's order
    (swap monitors false). The variable names are runtime_snapshot's ``ROBOT_ATTRIBUTES``."""
    return ModelColumns.of(game, robots, tuple(robot_values)).fill(robot_values)


@dataclass(frozen=True, eq=False)
class ModelColumns:
    """Where :func:`model_arrays` puts each robot attribute, worked out once for a game (an env
    fills model states every step; the game's variables do not change)."""

    n_vars: int
    #: (column, attribute, robot index) of every variable the robots' values give
    places: tuple[tuple[int, str, int], ...]

    @staticmethod
    def of(game: Game, robots: Sequence[str], attributes: Sequence[str]) -> "ModelColumns":
        source = {template.format(robot=robot): (attr, i) for attr, template in ROBOT_ATTRIBUTES.items()
                  if attr in attributes for i, robot in enumerate(robots)}
        places, missing = [], []
        variables = game.all_variables()
        for k, v in enumerate(variables):
            if v.name in source:
                places.append((k, *source[v.name]))
            elif not (v.name.startswith("swap_") and isinstance(v.type, BoolType)):
                missing.append(v.name)
        if missing:
            raise SpecError(f"the env's state does not determine the model's variables {', '.join(missing)}")
        return ModelColumns(len(variables), tuple(places))

    def fill(self, robot_values: Mapping[str, np.ndarray]) -> np.ndarray:
        n = len(next(iter(robot_values.values())))
        out = np.zeros((n, self.n_vars), dtype=np.int64)
        for k, attr, i in self.places:
            out[:, k] = robot_values[attr][:, i]
        return out
