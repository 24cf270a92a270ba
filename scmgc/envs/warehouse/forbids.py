"""The spec's ``forbid`` rules in the warehouse env, with the lowering's reading.

``forbid r1.up when cond``: where ``cond`` holds, ``up`` is not available to ``r1``
(``info["action_mask"]`` says so); chosen anyway, it is cancelled: under heading kinematics it is
read as ``noop``, under absolute kinematics the robot stays, as for any action that is not
enabled. A condition that names other robots' simultaneous actions (``does(r2, down)``) cannot
take the action away in advance; it cancels the move in the joint actions where it holds, as the
lowering's joint commands do (docs/warehouse.md, Forbids), and masks nothing.
"""

from __future__ import annotations

import numpy as np

from scmgc.envs.warehouse.accounting import Accounting
from scmgc.envs.warehouse.core import State
from scmgc.warehouse.model import ACTIONS, Warehouse


class Forbids:
    def __init__(self, wh: Warehouse, accounting: Accounting, width: int):
        self.acc, self.width = accounting, width
        names = [r.name for r in wh.robots]
        actions = ACTIONS[wh.kinematics]
        self.n, self.k = len(names), len(actions)
        rules = [(names.index(f.robot), actions.index(f.action), accounting.term(f.when, {})) for f in wh.forbids]
        self.state_rules = [r for r in rules if not r[2].on_step]
        self.step_rules = [r for r in rules if r[2].on_step]

    def __bool__(self) -> bool:
        return bool(self.state_rules or self.step_rules)

    def _holds(self, s: State, actions: np.ndarray | None, rules) -> np.ndarray:
        """(B, n, k): where one of ``rules`` forbids the action."""
        out = np.zeros((len(s.pos), self.n, self.k), dtype=bool)
        if rules:
            M = self.acc.matrix(s.pos, s.load, s.heading, actions, self.width)
            for robot, action, term in rules:
                out[:, robot, action] |= np.broadcast_to(np.asarray(term.fn(M), dtype=bool), (len(s.pos),))
        return out

    def masked(self, s: State) -> np.ndarray:
        """(B, n, k) True where a state rule takes the action away."""
        return self._holds(s, None, self.state_rules)

    def cancelled(self, s: State, actions: np.ndarray, masked: np.ndarray) -> np.ndarray:
        """(B, n) True where the chosen action is forbidden: by a state rule (``masked``, from
        :meth:`masked` of ``s``), or by a ``does`` rule that holds for this joint action."""
        rows = np.arange(len(s.pos))[:, None]
        forbidden = masked | self._holds(s, actions, self.step_rules)
        return forbidden[rows, np.arange(self.n), actions]
