"""Snapshots: one copy's full state as JSON-able data, and back.

``{"step": t, "robots": {"r1": {"x": 3, "y": 7, "heading": "up", "carrying": 4}, ...},
"shelves": [[x, y], ...], "requests": [4, 9]}``: x the column, y the row from the top (rware's
coordinates), robots in spec order, ``carrying`` an index into ``shelves`` or null, shelves in
rware's order (row-major on a fresh reset), ``requests`` indices into ``shelves``. What a
snapshot does not hold starts afresh on restoring one: the steps since the last delivery
(``max_inactivity_steps``) and rware's two-stage "has delivered" flags.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError, brief, did_you_mean
from scmgc.envs.warehouse.core import Dynamics, State
from scmgc.envs.warehouse.settings import HEADING_NAMES

KEYS = ("step", "robots", "shelves", "requests")


def to_snapshot(dyn: Dynamics, s: State, b: int = 0) -> dict[str, Any]:
    W = dyn.t.width
    robots = {}
    for i, robot in enumerate(dyn.wh.robots):
        carry = int(s.carry[b, i])
        robots[robot.name] = {"x": int(s.pos[b, i] % W), "y": int(s.pos[b, i] // W),
                              "heading": HEADING_NAMES[int(s.heading[b, i])], "carrying": None if carry < 0 else carry}
        if dyn.t.kinematics == "absolute" and robot.capacity > 1:
            robots[robot.name]["load"] = int(s.load[b, i])
    return {"step": int(s.step[b]), "robots": robots,
            "shelves": [[int(c % W), int(c // W)] for c in s.shelf_pos[b]],
            "requests": [int(r) for r in s.requests[b]]}


def from_snapshot(dyn: Dynamics, data: Any, seeds: np.ndarray, where: str = "snapshot") -> State:
    """A one-copy state from a snapshot; every problem is reported together as a SpecError."""
    problems: list[Diagnostic] = []

    def bad(message: str, hint: str | None = None) -> None:
        problems.append(Diagnostic(f"{where}: {message}", hint=hint))

    if not isinstance(data, dict):
        raise SpecError(f"{where}: a snapshot is an object with keys {', '.join(KEYS)}")
    for key in data:
        if key not in KEYS:
            bad(f"unknown key {str(key)[:40]!r}", did_you_mean(str(key), KEYS) or f"keys: {', '.join(KEYS)}")
    for key in KEYS:
        if key not in data:
            bad(f"missing key {key!r}")
    if problems:
        raise SpecError(problems)
    t, W, H = dyn.t, dyn.t.width, dyn.t.height
    names = [r.name for r in dyn.wh.robots]
    n_shelves = len(t.shelf_home)

    def cell(xy: Any, what: str) -> int:
        if (not isinstance(xy, (list, tuple)) or len(xy) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in xy)):
            bad(f"{what} must be [x, y] with integers, not {brief(xy)}")
            return 0
        x, y = xy
        if not (0 <= x < W and 0 <= y < H):
            bad(f"{what} ({x}, {y}) lies outside the {W}x{H} grid", f"x ranges over 0..{W - 1}, y over 0..{H - 1}")
            return 0
        if t.wall_cell[y * W + x]:
            bad(f"{what} ({x}, {y}) is a wall")
        return y * W + x

    robots = data["robots"]
    if not isinstance(robots, dict) or list(robots) != names:
        got = list(robots) if isinstance(robots, dict) else robots
        raise SpecError(f"{where}: \"robots\" must map the spec's robots {names}, in that order, to their state; "
                        f"got {brief(got)}")
    pos, heading, carry, load = [], [], [], []
    for robot, (name, attrs) in zip(dyn.wh.robots, robots.items()):
        if not isinstance(attrs, dict) or set(attrs) - {"x", "y", "heading", "carrying", "load"} or not {"x", "y", "heading", "carrying"} <= set(attrs):
            bad(f"`robots.{name}`: robot `{name}` must have x, y, heading and carrying (and load), not {brief(attrs)}")
            pos.append(0); heading.append(0); carry.append(-1); load.append(0)  # noqa: E702
            continue
        pos.append(cell([attrs["x"], attrs["y"]], f"robot `{name}`"))
        h = attrs["heading"]
        if not isinstance(h, str) or h not in HEADING_NAMES:
            shown = repr(h[:40]) if isinstance(h, str) else brief(h)
            bad(f"robot `{name}` has heading {shown} (`robots.{name}.heading`)", "one of up, down, left, right")
        heading.append(HEADING_NAMES.index(h) if isinstance(h, str) and h in HEADING_NAMES else 0)
        c = attrs["carrying"]
        if c is not None and (not isinstance(c, int) or isinstance(c, bool) or not 0 <= c < n_shelves):
            bad(f"`robots.{name}.carrying` is {brief(c)}: robot `{name}` carries null or a shelf index in "
                f"0..{n_shelves - 1}", "an index into \"shelves\", or null for none")
            c = None
        carry.append(-1 if c is None else c)
        n = attrs.get("load", 0 if c is None else 1)
        if not isinstance(n, int) or isinstance(n, bool) or not 0 <= n <= robot.capacity:
            bad(f"`robots.{name}.load` is {brief(n)}: robot `{name}` carries 0..{robot.capacity} shelves "
                f"(its capacity)", "an integer count of the shelves it carries")
            n = 0
        load.append(n)
    if t.kinematics == "heading":
        for i in range(len(pos)):
            for j in range(i):
                if pos[i] == pos[j]:
                    bad(f"robots `{names[j]}` and `{names[i]}` stand in one cell; rware's robots never do")
    shelves = data["shelves"]
    if not isinstance(shelves, list) or len(shelves) != n_shelves:
        raise SpecError(f"{where}: \"shelves\" must list the {n_shelves} shelves' [x, y] cells")
    shelf_pos = [cell(xy, f"shelf {k}") for k, xy in enumerate(shelves)]
    if t.kinematics == "heading":
        if len(set(shelf_pos)) != len(shelf_pos):
            bad("two shelves stand in one cell")
        for name, p, c in zip(names, pos, carry):
            if c >= 0 and shelf_pos[c] != p:
                bad(f"robot `{name}` carries shelf {c}, which stands elsewhere", "a carried shelf is in its robot's cell")
        if len(set(c for c in carry if c >= 0)) != sum(c >= 0 for c in carry):
            bad("two robots carry one shelf")
    elif shelf_pos != list(t.shelf_home):
        bad("under absolute kinematics shelves are fixed racks; \"shelves\" must list their home cells")
    requests = data["requests"]
    if (not isinstance(requests, list) or len(requests) != dyn.queue_size or len(set(map(repr, requests))) != len(requests)
            or not all(isinstance(r, int) and not isinstance(r, bool) and 0 <= r < dyn.requestable for r in requests)):
        bad(f"\"requests\" must list {dyn.queue_size} distinct shelf indices in 0..{dyn.requestable - 1}, "
            f"not {brief(requests)}")
    step = data["step"]
    if not isinstance(step, int) or isinstance(step, bool) or step < 0:
        bad(f"\"step\" must be a non-negative integer, not {brief(step)}")
    if problems:
        raise SpecError(problems)

    def row(values, dtype=np.int64) -> np.ndarray:
        return np.array([values], dtype=dtype)

    return State(row(pos), row(heading), row(carry), row(load), row([False] * len(pos), bool), row(shelf_pos),
                 row(requests), np.array([step]), np.zeros(1, dtype=np.int64), seeds.copy())
