"""What a warehouse env is built from: the spec's warehouse, its settings, and static grid tables.

Cells are numbered ``y * width + x`` (row-major, rware's shelf order). The tables here are the
per-cell lookups the batched dynamics index into (forward targets, moves, the padded sensor
window), computed once per env.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError, did_you_mean
from scmgc.warehouse.model import ACTIONS, Warehouse
from scmgc.warehouse.predicates import HEADING_CODES, STEPS

if TYPE_CHECKING:
    from scmgc.models import LoadedSpec

REWARD_TYPES = ("individual", "global", "two_stage")
OBSERVATIONS = ("flattened", "dict", "image")
HEADING_NAMES = tuple(HEADING_CODES)  # rware's Direction order: up, down, left, right
#: rware's turns (``Agent.req_direction``) as tables indexed by heading code.
TURN_LEFT = np.array([2, 3, 1, 0])
TURN_RIGHT = np.array([3, 2, 0, 1])


@dataclass(frozen=True, kw_only=True)
class Settings:
    """Keyword settings of a warehouse env (``make_warehouse_env(spec, **overrides)``)."""

    #: Episode length; the time limit is truncation (rware's ``max_steps``).
    max_steps: int | None = 500
    #: Steps without a delivery after which the episode is truncated (rware's ``max_inactivity_steps``).
    max_inactivity_steps: int | None = None
    #: Overrides the scope of every reward of the spec (rware's ``reward_type``); None: the spec's.
    reward_type: str | None = None
    #: Half width of the square a robot senses (rware's ``sensor_range``).
    sensor_range: int = 1
    #: ``flattened`` (rware's vector), ``dict`` or ``image`` (rware's image layers).
    observation: str = "flattened"
    #: Shelves requested at once; None: the spec's ``requests`` (else one per robot).
    request_queue_size: int | None = None
    #: ``rgb_array`` or None.
    render_mode: str | None = None

    def check(self) -> "Settings":
        problems = []
        if self.reward_type is not None and self.reward_type not in REWARD_TYPES:
            problems.append(Diagnostic(f"unknown reward_type {self.reward_type!r}", hint=f"one of {', '.join(REWARD_TYPES)}"))
        if self.observation not in OBSERVATIONS:
            problems.append(Diagnostic(f"unknown observation {self.observation!r}", hint=f"one of {', '.join(OBSERVATIONS)}"))
        for name in ("max_steps", "max_inactivity_steps", "request_queue_size"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, int) or value < 1):
                problems.append(Diagnostic(f"{name} must be a positive integer or None, not {value!r}"))
        if not isinstance(self.sensor_range, int) or self.sensor_range < 0:
            problems.append(Diagnostic(f"sensor_range must be a non-negative integer, not {self.sensor_range!r}"))
        if self.render_mode not in (None, "rgb_array"):
            problems.append(Diagnostic(f"unsupported render_mode {self.render_mode!r}", hint="use 'rgb_array' (or None)"))
        if problems:
            raise SpecError(*problems)
        return self


def load_warehouse(spec: str | Path | Warehouse | LoadedSpec) -> tuple[Warehouse, dict[str, Any], str, LoadedSpec | None]:
    """The spec's warehouse, the settings of its default ``train { ... }`` block (an env serves
    every algorithm, so an algorithm's own block is not read here: training passes its settings),
    its name and the loaded spec (None for a bare Warehouse)."""
    if isinstance(spec, Warehouse):
        return spec, {}, "warehouse", None
    from scmgc.models import loaded

    source = loaded(spec)
    if source.warehouse is None:
        raise SpecError(f"{source.path}: the spec has no warehouse layer (no layout or robots), so it has no "
                        f"warehouse env", hint="use make_env(spec, kind='model') for the model env of any spec")
    return source.warehouse, source.train.settings()[0], source.name, source


def settings_for(wh: Warehouse, train: dict[str, Any], overrides: dict[str, Any]) -> Settings:
    """The spec's defaults (``train { max_steps = ... }``) with ``overrides`` on top; unknown keys are errors."""
    known = {f.name for f in fields(Settings)}
    unknown = [k for k in overrides if k not in known]
    if unknown:
        raise SpecError(*(Diagnostic(f"unknown warehouse env setting `{k}`", hint=did_you_mean(k, known) or
                                     f"settings: {', '.join(sorted(known))}") for k in unknown))
    base = Settings()
    if isinstance(train.get("max_steps"), (int, float)):
        base = replace(base, max_steps=int(train["max_steps"]))
    return replace(base, **overrides).check()


@dataclass(frozen=True, eq=False)
class Tables:
    """Static per-cell lookups of one layout (cells numbered ``y * width + x``)."""

    width: int
    height: int
    kinematics: str
    n_actions: int
    shelf_cell: np.ndarray   # (n_cells,) bool: an ``x`` cell
    goal_cell: np.ndarray    # (n_cells,) bool
    wall_cell: np.ndarray    # (n_cells,) bool
    highway: np.ndarray      # (n_cells,) bool: rware's highways (corridors and goals)
    goals: np.ndarray        # (n_goals,) cell ids, in the layout's order
    shelf_home: np.ndarray   # (n_shelves,) cell ids of the shelves on a fresh reset, row-major
    rack_of: np.ndarray      # (n_cells,) index of the shelf whose home is the cell, -1 none
    forward: np.ndarray      # (n_cells, 4) heading: target of ``forward`` (the cell itself at a border/wall)
    moves: np.ndarray        # (n_cells, 4) absolute: target of up/down/left/right, -1 off the grid / a wall
    pad: int                 # sensor range: the padded grids' border
    padded: np.ndarray       # (n_cells,) index of each cell in the padded grid
    window: np.ndarray       # (side * side,) offsets of the sensor square, row-major
    padded_size: int         # cells of the padded grid

    @property
    def n_cells(self) -> int:
        return self.width * self.height


def build_tables(wh: Warehouse, sensor_range: int, n_shelves: int | None) -> Tables:
    lay = wh.layout
    W, H = lay.width, lay.height
    cells = [(x, y) for y in range(H) for x in range(W)]
    shelf = np.array([c in lay.shelves for c in cells])
    goal = np.array([c in set(lay.goals) for c in cells])
    wall = np.array([c in lay.walls for c in cells])
    home = np.flatnonzero(shelf)[: n_shelves if n_shelves is not None else None]
    rack_of = np.full(W * H, -1)
    rack_of[home] = np.arange(len(home))
    forward = np.zeros((W * H, 4), dtype=np.int64)
    moves = np.full((W * H, 4), -1, dtype=np.int64)
    for i, (x, y) in enumerate(cells):
        for name, code in HEADING_CODES.items():
            dx, dy = STEPS[name]
            tx, ty = min(max(x + dx, 0), W - 1), min(max(y + dy, 0), H - 1)  # rware clamps to the grid
            t = ty * W + tx
            forward[i, code] = i if wall[t] else t
            inside = 0 <= x + dx < W and 0 <= y + dy < H
            moves[i, code] = t if inside and not wall[t] else -1
    r = sensor_range
    PW = W + 2 * r
    padded = np.array([(y + r) * PW + (x + r) for x, y in cells])
    window = np.array([dy * PW + dx for dy in range(-r, r + 1) for dx in range(-r, r + 1)])
    return Tables(W, H, wh.kinematics, len(ACTIONS[wh.kinematics]), shelf, goal, wall, ~shelf & ~wall,
                  np.array([y * W + x for x, y in lay.goals]), home, rack_of, forward, moves, r, padded, window,
                  PW * (H + 2 * r))
