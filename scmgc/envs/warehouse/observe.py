"""rware's observations of B copies at once: the flattened vector element for element, the
dict form, and the image layers.

Flattened, per robot (``rware.warehouse.Warehouse._get_default_obs`` with ``msg_bits = 0``)::

    [x, y, carrying, up, down, left, right, on_highway]                     the robot itself
    then for each cell of the (2r+1)^2 square around it, row by row:
    [has_agent, up, down, left, right, has_shelf, shelf_requested]         (no robot: 0, 1, 0, 0, 0)

Cells outside the grid read as empty (rware pads with zeros). The image form is rware's
``ImageLayer`` default (shelves, requests, agents, goals, accessible), rotated into the robot's
heading as rware's ``image_observation_directional`` does.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from scmgc.envs.warehouse.core import State
from scmgc.envs.warehouse.settings import Tables

#: What the observations are, as run.json records it (:mod:`scmgc.train.run_observation`):
#: 1 until 21 Dec 2026; 2 since a loaded robot under absolute kinematics sees its carried shelf in
#: its own cell (:meth:`Observer._seen_shelves`). Raise it whenever a policy would see other inputs.
OBSERVATION_VERSION = 2
SELF_BITS, CELL_BITS = 8, 7
IMAGE_LAYERS = ("shelves", "requests", "agents", "goals", "accessible")
ONE_HOT = np.eye(4, dtype=np.float32)
#: The 7 sensor values of each look (robot code * 3 + shelf code); rware writes "up" for no robot.
LOOKS = np.array([[r > 0, *(ONE_HOT[max(r - 1, 0)]), sh > 0, sh == 2] for r in range(5) for sh in range(3)],
                 dtype=np.float32)


class Observer:
    def __init__(self, tables: Tables, n_robots: int, kind: str):
        self.t, self.n, self.kind = tables, n_robots, kind
        side = 2 * tables.pad + 1
        self.side, self.cells = side, side * side
        self.size = SELF_BITS + CELL_BITS * self.cells
        # np.rot90 of rware's image per heading (up: none, down: 180, left: k=3, right: k=1)
        square = np.arange(self.cells).reshape(side, side)
        self.rotated = np.stack([tables.window[np.rot90(square, k).reshape(-1)] for k in (0, 2, 3, 1)])
        inside = np.zeros(tables.padded_size, dtype=bool)
        inside[tables.padded] = True
        self.inside = inside
        goals = np.zeros(tables.padded_size, dtype=np.float32)
        goals[tables.padded[tables.goals]] = 1
        self.goal_layer = goals

    # --- spaces ------------------------------------------------------------------------------------

    def space(self) -> spaces.Space:
        """One robot's observation space (rware's: an unbounded float32 box for the flattened form;
        the trainers' encoder scales by finite bounds, so declaring them would change what every
        warehouse run learns from: :meth:`bounded_space` has them, for the single-agent view)."""
        if self.kind == "flattened":
            return spaces.Box(-np.inf, np.inf, (self.size,), np.float32)
        if self.kind == "image":
            return spaces.Box(0.0, 1.0, (len(IMAGE_LAYERS), self.side, self.side), np.float32)
        top = max(self.t.width, self.t.height)
        c = self.cells
        return spaces.Dict({
            "self": spaces.Dict({
                "location": spaces.Box(0, top, (2,), np.int32),
                "carrying_shelf": spaces.MultiBinary(1),
                "direction": spaces.Discrete(4),
                "on_highway": spaces.MultiBinary(1),
            }),
            "sensors": spaces.Dict({
                "has_agent": spaces.MultiBinary(c),
                "direction": spaces.MultiDiscrete(np.full(c, 4)),
                "has_shelf": spaces.MultiBinary(c),
                "shelf_requested": spaces.MultiBinary(c),
            }),
        })

    def bounded_space(self) -> spaces.Space:
        """:meth:`space` with its true bounds: the flattened vector's x in 0..width-1, y in
        0..height-1 and every other entry 0 or 1 (rware declares it unbounded)."""
        if self.kind != "flattened":
            return self.space()
        high = np.ones(self.size, dtype=np.float32)
        high[:2] = self.t.width - 1, self.t.height - 1
        return spaces.Box(np.zeros(self.size, dtype=np.float32), high, dtype=np.float32)

    # --- observations -------------------------------------------------------------------------------

    def observe(self, s: State, agents: np.ndarray, shelves: np.ndarray):
        """Observations of every robot of every copy: an array (B, n, ...) or a dict of them."""
        shelves = self._seen_shelves(s, shelves)
        if self.kind == "image":
            return self._image(s, agents, shelves)
        B, n = s.pos.shape
        rows = np.arange(B)[:, None, None]
        requested = _requested(s)
        win = self.t.padded[s.pos][..., None] + self.t.window  # (B, n, cells)
        flat = win + (np.arange(B) * self.t.padded_size)[:, None, None]
        agent_at, shelf_at = agents.reshape(-1).take(flat), shelves.reshape(-1).take(flat)
        carrying = s.load > 0
        on_highway = self.t.highway[s.pos]
        if self.kind == "dict":
            heading_ext = np.concatenate([np.zeros((B, 1), dtype=np.int64), s.heading], axis=1)
            return {
                "self": {"location": np.stack([s.pos % self.t.width, s.pos // self.t.width], axis=-1).astype(np.int32),
                         "carrying_shelf": carrying[..., None].astype(np.int8),
                         "direction": s.heading.copy(), "on_highway": on_highway[..., None].astype(np.int8)},
                "sensors": {"has_agent": (agent_at > 0).astype(np.int8), "direction": heading_ext[rows, agent_at],
                            "has_shelf": (shelf_at > 0).astype(np.int8),
                            "shelf_requested": requested[rows, shelf_at].astype(np.int8)},
            }
        # what a sensor sees in a cell is one of 15 looks: (no robot | a robot facing up, down,
        # left, right) x (no shelf | a shelf | a requested shelf)
        robot_code = np.concatenate([np.zeros((B, 1), dtype=np.int64), s.heading + 1], axis=1)
        shelf_code = np.concatenate([np.zeros((B, 1), dtype=np.int64), 1 + requested[:, 1:]], axis=1)
        code = (robot_code.reshape(-1).take(agent_at + (np.arange(B) * (n + 1))[:, None, None]) * 3
                + shelf_code.reshape(-1).take(shelf_at + (np.arange(B) * shelf_code.shape[1])[:, None, None]))
        self_part = np.empty((B, n, SELF_BITS), dtype=np.float32)
        self_part[..., 0] = s.pos % self.t.width
        self_part[..., 1] = s.pos // self.t.width
        self_part[..., 2] = carrying
        self_part[..., 3:7] = ONE_HOT[s.heading]
        self_part[..., 7] = on_highway
        return np.concatenate([self_part, LOOKS.take(code, axis=0).reshape(B, n, -1)], axis=2)

    def _seen_shelves(self, s: State, shelves: np.ndarray) -> np.ndarray:
        """The shelf grid the sensors read. rware's shelves move with the robots that carry them,
        so its sensors see a carried shelf, requested or not, in its robot's cell; under absolute
        kinematics the racks stay (the lowering's reading), so the carried shelf is put in its
        robot's cell here. Without it a loaded robot cannot tell a shelf that can be delivered from
        one that is never requested (docs/learning-diagnosis.md, "SCPO: why the seeds split")."""
        carrying = s.carry >= 0
        if self.t.kinematics != "absolute" or not carrying.any():
            return shelves
        seen = shelves.copy()
        b, i = np.nonzero(carrying)
        seen[b, self.t.padded[s.pos[b, i]]] = s.carry[b, i] + 1
        return seen

    def _image(self, s: State, agents: np.ndarray, shelves: np.ndarray) -> np.ndarray:
        B = len(s.pos)
        requests = np.take_along_axis(_requested(s), shelves, axis=1)  # the seen shelf of each cell, requested?
        layers = np.stack([shelves > 0, requests > 0, agents > 0, np.broadcast_to(self.goal_layer > 0, shelves.shape),
                           self.inside & (agents == 0)], axis=1).astype(np.float32)  # (B, L, padded)
        win = self.t.padded[s.pos][..., None] + self.rotated[s.heading]  # (B, n, cells)
        out = layers[np.arange(B)[:, None, None, None], np.arange(len(IMAGE_LAYERS))[None, None, :, None], win[:, :, None, :]]
        return out.reshape(B, self.n, len(IMAGE_LAYERS), self.side, self.side)


def _requested(s: State) -> np.ndarray:
    """(B, shelves + 1): whether the shelf read in a shelf grid (0: none, k + 1: shelf k) is requested."""
    requested = np.zeros((len(s.pos), s.shelf_pos.shape[1] + 1), dtype=bool)
    requested[np.arange(len(s.pos))[:, None], s.requests + 1] = True
    return requested
