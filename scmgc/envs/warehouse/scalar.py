"""One copy of the heading-kinematics warehouse in plain Python: the single env's fast path.

numpy pays a microsecond or more per call whatever the array size, so a step of one copy through
the batched code (:mod:`.core`, some hundred calls) is slower than rware itself. This module is
the same step for B = 1 over Python ints, reading and writing the same :class:`~.core.State`:
rware's order of effects, its shelf-blocked moves, and its conflict resolution (moves that meet
no other robot commit; any other step goes to :func:`.resolve.rware_commits`, rware's own
procedure). tests/test_env_warehouse.py checks it against the batched step copy for copy, and
tests/test_rware_parity.py both against rware.
"""

from __future__ import annotations

import numpy as np

from scmgc.envs.warehouse import rng
from scmgc.envs.warehouse.core import FORWARD, LEFT, NOOP, RIGHT, TOGGLE, Dynamics, State, StepEvents
from scmgc.envs.warehouse.resolve import rware_commits
from scmgc.envs.warehouse.settings import TURN_LEFT, TURN_RIGHT

_LEFT, _RIGHT = TURN_LEFT.tolist(), TURN_RIGHT.tolist()


class ScalarHeading:
    def __init__(self, dyn: Dynamics):
        t = dyn.t
        self.dyn, self.n, self.width = dyn, dyn.n, t.width
        self.forward = t.forward.tolist()
        self.padded = t.padded.tolist()
        self.highway = t.highway.tolist()
        self.goals = t.padded[t.goals].tolist()
        self.window = t.window.tolist()

    def step(self, s: State, actions: list[int]) -> StepEvents:
        """Advance the one copy of ``s`` in place; the events hold (1, n) nested lists."""
        n, pad = self.n, self.padded
        agents, shelves = self.dyn.grids(s)
        ag, sg = agents[0], shelves[0]
        pos, head, carry = s.pos[0].tolist(), s.heading[0].tolist(), s.carry[0].tolist()
        targets, read_as, under = [], [], []
        for i in range(n):
            a, p = actions[i], pos[i]
            t = self.forward[p][head[i]] if a == FORWARD else p
            below = int(sg[pad[p]]) - 1
            if carry[i] >= 0 and t != p and sg[pad[t]]:
                j = int(ag[pad[t]])
                if not (j and carry[j - 1] >= 0):  # a standing shelf in the way of a loaded robot
                    t, a = p, NOOP
            if a == TOGGLE and carry[i] < 0 and below < 0:
                a = NOOP  # nothing to lift: what noop does (the model's reading)
            targets.append(t)
            read_as.append(a)
            under.append(below)
        occupied = set(pos)
        if len(set(targets)) == n and not any(t != p and t in occupied for t, p in zip(targets, pos)):
            committed = [True] * n
        else:
            W = self.width
            committed = rware_commits([(p % W, p // W) for p in pos], [(t % W, t // W) for t in targets])
        returned = [0.0] * n
        new_pos = list(pos)
        for i in range(n):
            a = read_as[i]
            if a == FORWARD and committed[i] and targets[i] != pos[i]:
                new_pos[i] = targets[i]
            elif a == LEFT:
                head[i] = _LEFT[head[i]]
            elif a == RIGHT:
                head[i] = _RIGHT[head[i]]
            elif a == TOGGLE and carry[i] < 0:
                carry[i] = under[i]
            elif a == TOGGLE and not self.highway[pos[i]]:
                if s.has_delivered[0, i]:
                    returned[i] = 1.0
                s.has_delivered[0, i] = False
                carry[i] = -1
        for i in range(n):  # vacate, then take: rotations come out right
            if new_pos[i] != pos[i]:
                ag[pad[pos[i]]] = 0
                if carry[i] >= 0:
                    sg[pad[pos[i]]] = 0
        for i in range(n):
            if new_pos[i] != pos[i]:
                ag[pad[new_pos[i]]] = i + 1
                if carry[i] >= 0:
                    sg[pad[new_pos[i]]] = carry[i] + 1
                    s.shelf_pos[0, carry[i]] = new_pos[i]
        s.pos[0] = new_pos
        s.heading[0] = head
        s.carry[0] = carry
        s.load[0] = [int(c >= 0) for c in carry]
        delivered = [0.0] * n
        requests = s.requests[0].tolist()
        for goal in self.goals:
            shelf = int(sg[goal]) - 1
            if shelf >= 0 and shelf in requests:
                slot = requests.index(shelf)
                u, s.seeds[:] = rng.uniforms(s.seeds, self.dyn.requestable)
                u[0, requests] = 2.0
                requests[slot] = int(u[0].argmin())
                robot = int(ag[goal]) - 1
                delivered[robot] += 1
                s.has_delivered[0, robot] = True
        s.requests[0] = requests
        any_delivery = any(delivered)
        s.inactive[0] = 0 if any_delivery else s.inactive[0] + 1
        s.step[0] += 1
        return StepEvents([pos], [targets], [read_as], [delivered], [returned], [any_delivery])  # lists: see step_one

    def observe(self, s: State) -> list[np.ndarray]:
        """rware's flattened observation of each robot (see :mod:`.observe`)."""
        agents, shelves = self.dyn.grids(s)
        ag, sg = agents[0].tolist(), shelves[0].tolist()
        pos, head, load = s.pos[0].tolist(), s.heading[0].tolist(), s.load[0].tolist()
        requested = set(r + 1 for r in s.requests[0].tolist())
        W, pad, window = self.width, self.padded, self.window
        looks = [(0.0, 1.0, 0.0, 0.0, 0.0)] + [(1.0,) + _ONE_HOT[h] for h in head]
        out = []
        for i in range(self.n):
            p = pos[i]
            vec = [p % W, p // W, 1.0 if load[i] else 0.0, *_ONE_HOT[head[i]], 1.0 if self.highway[p] else 0.0]
            centre = pad[p]
            for off in window:
                vec += looks[ag[centre + off]]
                shelf = sg[centre + off]
                vec += _NO_SHELF if not shelf else (_REQUESTED if shelf in requested else _SHELF)
            out.append(np.array(vec, dtype=np.float32))
        return out


_ONE_HOT = [(1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0)]
_NO_SHELF, _SHELF, _REQUESTED = (0.0, 0.0), (1.0, 0.0), (1.0, 1.0)
