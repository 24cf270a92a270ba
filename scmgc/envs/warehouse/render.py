"""``render()``: a picture of one copy as an RGB array (shelves, requested shelves, goals, robots
with their load and, under heading kinematics, their heading), drawn with numpy alone; robots are
labelled with their names where the picture is framed (``scmgc simulate --gif``)."""

from __future__ import annotations

import numpy as np

from scmgc.envs.warehouse.core import State
from scmgc.envs.warehouse.settings import Tables

CELL = 24
COLOURS = {
    "floor": (255, 255, 255), "grid": (220, 220, 220), "wall": (60, 60, 60), "goal": (90, 90, 90),
    "shelf": (72, 61, 139), "requested": (0, 150, 150), "robot": (255, 140, 0), "loaded": (220, 20, 60),
    "heading": (0, 0, 0),
}


def render_rgb(t: Tables, s: State, b: int = 0) -> np.ndarray:
    """(height * CELL, width * CELL, 3) uint8."""
    img = np.empty((t.height * CELL, t.width * CELL, 3), dtype=np.uint8)
    img[:] = COLOURS["floor"]

    def fill(cell: int, colour: str, margin: int = 0) -> None:
        y, x = divmod(int(cell), t.width)
        img[y * CELL + margin:(y + 1) * CELL - margin, x * CELL + margin:(x + 1) * CELL - margin] = COLOURS[colour]

    for cell in np.flatnonzero(t.wall_cell):
        fill(cell, "wall")
    for cell in t.goals:
        fill(cell, "goal")
    requested = set(s.requests[b].tolist())
    for k, cell in enumerate(s.shelf_pos[b]):
        fill(cell, "requested" if k in requested else "shelf", 2)
    for i, cell in enumerate(s.pos[b]):
        fill(cell, "loaded" if s.load[b, i] > 0 else "robot", 6)
        if t.kinematics != "heading":  # absolute moves have no heading: a tick would point up, meaning nothing
            continue
        y, x = divmod(int(cell), t.width)
        cy, cx = y * CELL + CELL // 2, x * CELL + CELL // 2
        dy, dx = ((-1, 0), (1, 0), (0, -1), (0, 1))[int(s.heading[b, i])]
        for k in range(CELL // 2 - 2):  # a line from the centre towards the heading
            img[cy + dy * k - 1:cy + dy * k + 2, cx + dx * k - 1:cx + dx * k + 2] = COLOURS["heading"]
    img[::CELL, :] = COLOURS["grid"]
    img[:, ::CELL] = COLOURS["grid"]
    return img
