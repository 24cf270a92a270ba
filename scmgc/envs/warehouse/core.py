"""The batched warehouse: B copies' state as numpy arrays, and one step of all copies at once.

``heading`` kinematics is rware 2.0.0's ``Warehouse.step`` (cancelled loaded moves into standing
shelves, conflict resolution, toggle-load, deliveries with rware's request replacement, rewards,
limits); ``absolute`` kinematics is the lowering's semantics (``scmgc/lower/warehouse.py``): a
move that is not enabled leaves the robot where it is, nothing resolves conflicts. Nothing loops
over copies (see :mod:`.resolve` for the one exception rware's tie-breaking forces).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scmgc.envs.warehouse import rng
from scmgc.envs.warehouse.resolve import resolve
from scmgc.envs.warehouse.settings import TURN_LEFT, TURN_RIGHT, Tables
from scmgc.warehouse.model import Warehouse
from scmgc.warehouse.predicates import HEADING_CODES

NOOP, FORWARD, LEFT, RIGHT, TOGGLE = range(5)  # rware's Action
LOAD, UNLOAD = 4, 5  # absolute kinematics: after up, down, left, right


@dataclass(eq=False)
class State:
    """B copies; robots ``(B, n)``, shelves ``(B, n_shelves)``, requests ``(B, queue)``."""

    pos: np.ndarray        # cell id
    heading: np.ndarray    # rware's Direction value
    carry: np.ndarray      # carried shelf index, -1 none
    load: np.ndarray       # shelves carried (absolute: up to capacity; heading: carry >= 0)
    has_delivered: np.ndarray  # rware's two-stage flag
    shelf_pos: np.ndarray  # cell id
    requests: np.ndarray   # shelf indices
    step: np.ndarray
    inactive: np.ndarray
    seeds: np.ndarray      # per-copy random state (:mod:`.rng`)
    #: Padded grids (B, padded_size): robot / shelf index + 1 in each cell, 0 empty; kept up to
    #: date by the dynamics (None: to be computed, see :meth:`Dynamics.grids`).
    agent_grid: np.ndarray | None = None
    shelf_grid: np.ndarray | None = None


@dataclass(eq=False)
class StepEvents:
    """What happened in one step, per copy and robot: what costs and rewards are computed from."""

    before: np.ndarray     # positions at the start of the step
    intended: np.ndarray   # where each robot would be without conflict resolution (the model's successor)
    actions: np.ndarray    # the actions as the model reads them (see :attr:`Dynamics.step`)
    delivered: np.ndarray  # (B, n) deliveries
    returned: np.ndarray   # (B, n) rware's two-stage return of a delivered shelf
    any_delivery: np.ndarray  # (B,)


class Dynamics:
    """Reset and step of ``B`` copies of one warehouse."""

    def __init__(self, wh: Warehouse, tables: Tables, queue_size: int, requestable: int):
        self.wh, self.t = wh, tables
        self.n = len(wh.robots)
        self.queue_size, self.requestable = queue_size, requestable
        self.capacity = np.array([r.capacity for r in wh.robots])
        self.starts = [self._start_cells(r) for r in wh.robots]
        self.facing = np.array([-1 if r.facing is None else HEADING_CODES[r.facing] for r in wh.robots])

    def _start_cells(self, robot) -> np.ndarray:
        """Allowed start cells: fixed, a zone, or ``random`` (heading: any cell, as rware spawns;
        absolute: corridor cells, as the lowering's initial states)."""
        lay, W = self.wh.layout, self.t.width
        if isinstance(robot.start, tuple):
            return np.array([robot.start[1] * W + robot.start[0]])
        if robot.start == "random":
            if self.wh.kinematics == "heading":
                return np.flatnonzero(~self.t.wall_cell)
            zone = lay.zone("corridor")
        else:
            zone = lay.zone(robot.start)
        return np.array(sorted(y * W + x for x, y in zone or ()))

    # --- reset -----------------------------------------------------------------------------------

    def reset(self, seeds: np.ndarray) -> State:
        """Fresh copies: robots at their starts (distinct cells), shelves home, requests drawn."""
        B, n, t = len(seeds), self.n, self.t
        pos = np.zeros((B, n), dtype=np.int64)
        taken = np.zeros((B, t.n_cells), dtype=bool)
        for i, cells in enumerate(self.starts):
            u, seeds = rng.uniforms(seeds, len(cells))
            u = np.where(taken[:, cells], 2.0, u)
            pos[:, i] = cells[u.argmin(axis=1)]
            taken[np.arange(B), pos[:, i]] = True
        u, seeds = rng.uniforms(seeds, n)
        drawn = np.minimum((u * 4).astype(np.int64), 3) if self.t.kinematics == "heading" else 0  # absolute: no heading
        heading = np.where(self.facing >= 0, self.facing, drawn) + np.zeros((B, n), dtype=np.int64)
        n_shelves = len(t.shelf_home)
        u, seeds = rng.uniforms(seeds, self.requestable)
        requests = np.argsort(u, axis=1, kind="stable")[:, : self.queue_size]
        zeros = np.zeros((B, n), dtype=np.int64)
        return State(pos, heading, zeros - 1, zeros.copy(), zeros.astype(bool),
                     np.broadcast_to(t.shelf_home, (B, n_shelves)).copy(), requests,
                     np.zeros(B, dtype=np.int64), np.zeros(B, dtype=np.int64), seeds)

    # --- grids -----------------------------------------------------------------------------------

    def grids(self, s: State) -> tuple[np.ndarray, np.ndarray]:
        """Padded agent and shelf grids ``(B, padded_size)``: robot / shelf index + 1, 0 empty
        (rware's ``_recalc_grid``: later robots and shelves overwrite earlier ones)."""
        if s.agent_grid is None or s.shelf_grid is None:
            B = len(s.pos)
            s.agent_grid = np.zeros((B, self.t.padded_size), dtype=np.int64)
            s.shelf_grid = np.zeros((B, self.t.padded_size), dtype=np.int64)
            self.refresh_grids(s, np.arange(B))
        return s.agent_grid, s.shelf_grid

    def refresh_grids(self, s: State, copies: np.ndarray) -> None:
        """Recompute the grids of ``copies`` (indices) from positions."""
        rows, pad = copies[:, None], self.t.padded
        s.agent_grid[copies] = 0
        s.shelf_grid[copies] = 0
        s.shelf_grid[rows, pad[s.shelf_pos[copies]]] = np.arange(1, s.shelf_pos.shape[1] + 1)
        s.agent_grid[rows, pad[s.pos[copies]]] = np.arange(1, self.n + 1)

    def _moved(self, s: State, rows: np.ndarray, moved: np.ndarray, before: np.ndarray, carried: np.ndarray) -> None:
        """Update the grids for robots (and the shelves they carry) that moved: cells vacated
        first, then the new ones taken, so that rotations come out right."""
        pad = self.t.padded
        r = np.broadcast_to(rows, moved.shape)
        s.agent_grid[r[moved], pad[before[moved]]] = 0
        s.agent_grid[r[moved], pad[s.pos[moved]]] = np.broadcast_to(np.arange(1, self.n + 1), moved.shape)[moved]
        s.shelf_grid[r[carried], pad[before[carried]]] = 0
        s.shelf_grid[r[carried], pad[s.pos[carried]]] = s.carry[carried] + 1

    # --- step ------------------------------------------------------------------------------------

    def step(self, s: State, actions: np.ndarray, cancel: np.ndarray | None = None) -> StepEvents:
        """Advance every copy of ``s`` (in place) by ``actions`` (B, n); returns what happened.

        ``events.actions`` are the actions as the model reads them: under heading kinematics a
        loaded ``forward`` into a standing shelf (rware cancels it) and a ``toggle_load`` with
        no shelf to lift (rware does nothing) are ``noop``, which has the same effect, so every
        env step is a model step (docs/warehouse.md, soundness). ``cancel`` (B, n): actions a
        forbid rule cancels (heading: read as noop; absolute: the robot stays)."""
        if self.t.kinematics == "heading":
            return self._heading(s, actions if cancel is None else np.where(cancel, NOOP, actions))
        return self._absolute(s, actions, cancel)

    def _heading(self, s: State, actions: np.ndarray):
        t, B = self.t, len(s.pos)
        rows = np.arange(B)[:, None]
        agents, shelves = self.grids(s)
        loaded = s.carry >= 0
        forward = actions == FORWARD
        target = np.where(forward, t.forward[s.pos, s.heading], s.pos)
        at_target = agents[rows, t.padded[target]]
        target_loaded = (at_target > 0) & loaded[rows, np.maximum(at_target - 1, 0)]
        blocked = loaded & (target != s.pos) & (shelves[rows, t.padded[target]] > 0) & ~target_loaded
        target = np.where(blocked, s.pos, target)  # rware: a loaded robot cannot enter a standing shelf
        under = shelves[rows, t.padded[s.pos]] - 1  # the shelf above each robot before it moves
        empty_toggle = (actions == TOGGLE) & ~loaded & (under < 0)  # nothing to lift: what noop does
        read_as = np.where(blocked | empty_toggle, NOOP, actions)
        committed = resolve(s.pos, target, t.width)
        before = s.pos.copy()
        moved = committed & (target != s.pos)
        s.pos = np.where(moved, target, s.pos)
        carried = moved & loaded
        s.shelf_pos[rows.repeat(self.n, 1)[carried], s.carry[carried]] = s.pos[carried]
        self._moved(s, rows, moved, before, carried)
        s.heading = np.where(read_as == LEFT, TURN_LEFT[s.heading], np.where(read_as == RIGHT, TURN_RIGHT[s.heading], s.heading))
        toggle = read_as == TOGGLE
        pick = toggle & ~loaded & (under >= 0)
        drop = toggle & loaded & ~t.highway[s.pos]
        returned = drop & s.has_delivered
        s.carry = np.where(pick, under, np.where(drop, -1, s.carry))
        s.has_delivered &= ~drop
        s.load = (s.carry >= 0).astype(np.int64)
        delivered = self._deliver_at_goals(s)
        s.has_delivered |= delivered > 0
        events = StepEvents(before, target, read_as, delivered, returned.astype(np.float64), delivered.sum(axis=1) > 0)
        return self._tick(s, events)

    def _deliver_at_goals(self, s: State) -> np.ndarray:
        """rware: goal by goal, a requested shelf standing on it is delivered (by the robot there)
        and replaced in the queue by a uniformly drawn shelf that is not requested."""
        t, B = self.t, len(s.pos)
        rows = np.arange(B)
        agents, shelves = self.grids(s)
        delivered = np.zeros((B, self.n))
        for goal in t.padded[t.goals]:
            shelf = shelves[:, goal] - 1
            slot = (s.requests == shelf[:, None]) & (shelf[:, None] >= 0)
            hit = slot.any(axis=1)
            if not hit.any():
                continue
            self._replace(s, hit, slot)
            robot = agents[hit, goal] - 1
            delivered[rows[hit], robot] += 1
        return delivered

    def _replace(self, s: State, hit: np.ndarray, slot: np.ndarray) -> None:
        """Replace the requested shelf in ``slot`` of the copies in ``hit`` by a uniform draw
        among the requestable shelves not in the queue."""
        u, s.seeds[hit] = rng.uniforms(s.seeds[hit], self.requestable)
        k = int(hit.sum())
        queued = np.zeros((k, self.requestable), dtype=bool)
        np.put_along_axis(queued, s.requests[hit], True, axis=1)
        new = np.where(queued, 2.0, u).argmin(axis=1)
        req = s.requests[hit]
        col = slot[hit].argmax(axis=1)  # the queue holds distinct shelves: one slot per copy
        # Every requestable shelf already requested (queue size = shelves): rware's draw from no
        # candidates fails; here the delivered shelf stays requested, so the queue stays distinct.
        req[np.arange(k), col] = np.where(queued.all(axis=1), req[np.arange(k), col], new)
        s.requests[hit] = req

    def _absolute(self, s: State, actions: np.ndarray, cancel: np.ndarray | None):
        t, B = self.t, len(s.pos)
        allowed = True if cancel is None else ~cancel
        moving = (actions < LOAD) & allowed
        target = t.moves[s.pos, np.minimum(actions, 3)]
        can_move = moving & (target >= 0) & ((s.load == 0) | ~t.shelf_cell[np.maximum(target, 0)])
        can_load = (actions == LOAD) & allowed & t.shelf_cell[s.pos] & (s.load < self.capacity)
        can_unload = (actions == UNLOAD) & allowed & (s.load > 0) & (t.shelf_cell[s.pos] | t.goal_cell[s.pos])
        before = s.pos.copy()
        s.pos = np.where(can_move, target, s.pos)
        s.agent_grid = None  # robots may share cells: recomputed as rware's _recalc_grid would
        at_goal = can_unload & t.goal_cell[s.pos]
        delivered = np.zeros((B, self.n))
        for i in range(self.n):  # robots in order: each delivery replaces its request before the next
            slot = (s.requests == s.carry[:, i:i + 1]) & at_goal[:, i:i + 1]
            hit = slot.any(axis=1)
            if hit.any():
                self._replace(s, hit, slot)
                delivered[hit, i] = 1
        s.carry = np.where(can_load, t.rack_of[s.pos], np.where(can_unload & (s.load == 1), -1, s.carry))
        s.load = s.load + can_load - can_unload
        events = StepEvents(before, s.pos.copy(), actions, delivered, np.zeros((B, self.n)), delivered.sum(axis=1) > 0)
        return self._tick(s, events)

    def _tick(self, s: State, events: StepEvents):
        s.inactive = np.where(events.any_delivery, 0, s.inactive + 1)
        s.step = s.step + 1
        return events

    # --- masks -------------------------------------------------------------------------------------

    def action_mask(self, s: State) -> np.ndarray:
        """(B, n, n_actions) int8: 1 where the action is enabled (heading: always, as in rware)."""
        t, B = self.t, len(s.pos)
        if t.kinematics == "heading":
            return np.ones((B, self.n, t.n_actions), dtype=np.int8)
        target = t.moves[s.pos]  # (B, n, 4)
        moves = (target >= 0) & ((s.load == 0)[..., None] | ~t.shelf_cell[np.maximum(target, 0)])
        load = t.shelf_cell[s.pos] & (s.load < self.capacity)
        unload = (s.load > 0) & (t.shelf_cell[s.pos] | t.goal_cell[s.pos])
        return np.concatenate([moves, load[..., None], unload[..., None]], axis=2).astype(np.int8)
