"""The spec's ``forbid`` rules in the warehouse env, with the lowering's reading.

``forbid r1.up when cond``: where ``cond`` holds, ``up`` is not available to ``r1``
(``info["action_mask"]`` says so); chosen anyway, it is cancelled: under heading kinematics it is
read as ``noop``, under absolute kinematics the robot stays, as for any action that is not
enabled. A condition that names other robots' simultaneous actions (``does(r2, down)``) cannot
take the action away in advance; it cancels the move in the joint actions where it holds, as the
lowering's joint commands do (docs/warehouse.md, Forbids), and masks nothing.

What the state rules take away depends only on the robots' cells, loads and headings, so it is
computed once per distinct state: the compiled conditions run on states not seen before, and
their masks are remembered in a cache keyed by the state's mixed-radix code (a refined spec's
dozens of rules, evaluated every step, cost several times the step itself).
"""

from __future__ import annotations

import numpy as np

from scmgc.envs.warehouse.accounting import Accounting
from scmgc.envs.warehouse.core import State
from scmgc.warehouse.model import ACTIONS, Warehouse

#: Slots of the mask cache (direct-mapped: a state's slot is its code modulo this; a state whose
#: slot another one took is evaluated again). A smaller state space gets one slot per state.
CACHE_SLOTS = 1 << 20


class Forbids:
    def __init__(self, wh: Warehouse, accounting: Accounting, width: int, n_cells: int):
        self.acc, self.width = accounting, width
        names = [r.name for r in wh.robots]
        actions = ACTIONS[wh.kinematics]
        self.n, self.k = len(names), len(actions)
        rules = [(names.index(f.robot), actions.index(f.action), accounting.term(f.when, {})) for f in wh.forbids]
        self.state_rules = [r for r in rules if not r[2].on_step]
        self.step_rules = [r for r in rules if r[2].on_step]
        self._cache = _MaskCache(n_cells, [max(r.capacity, 1) + 1 for r in wh.robots], (self.n, self.k))

    def __bool__(self) -> bool:
        return bool(self.state_rules or self.step_rules)

    def _holds(self, s: State, actions: np.ndarray | None, rules) -> np.ndarray:
        """(B, n, k): where one of ``rules`` forbids the action."""
        return self._evaluate(s.pos, s.load, s.heading, actions, rules)

    def _evaluate(self, pos, load, heading, actions, rules) -> np.ndarray:
        out = np.zeros((len(pos), self.n, self.k), dtype=bool)
        if rules:
            M = self.acc.matrix(pos, load, heading, actions, self.width)
            for robot, action, term in rules:
                out[:, robot, action] |= np.broadcast_to(np.asarray(term.fn(M), dtype=bool), (len(pos),))
        return out

    def masked(self, s: State) -> np.ndarray:
        """(B, n, k) True where a state rule takes the action away."""
        if not self.state_rules:
            return np.zeros((len(s.pos), self.n, self.k), dtype=bool)
        return self._cache.lookup(s, lambda rows: self._evaluate(s.pos[rows], s.load[rows], s.heading[rows],
                                                                 None, self.state_rules))

    def cancelled(self, s: State, actions: np.ndarray, masked: np.ndarray) -> np.ndarray:
        """(B, n) True where the chosen action is forbidden: by a state rule (``masked``, from
        :meth:`masked` of ``s``), or by a ``does`` rule that holds for this joint action."""
        rows = np.arange(len(s.pos))[:, None]
        forbidden = masked | self._holds(s, actions, self.step_rules) if self.step_rules else masked
        return forbidden[rows, np.arange(self.n), actions]


class _MaskCache:
    """Masks remembered per state code (cell, load, heading of every robot, in mixed radix), as
    bits, in a direct-mapped cache: lookups and stores are a few numpy calls for any batch."""

    def __init__(self, n_cells: int, load_radix: list[int], shape: tuple[int, int], slots: int = CACHE_SLOTS):
        radix = [n_cells * r * 4 for r in load_radix]
        self.load_radix = np.array(load_radix, dtype=np.int64)
        space = float(np.prod(np.array(radix, dtype=float)))
        #: None: codes would not fit in int64 (many robots); every state is then evaluated afresh.
        self.weights = None if space >= 2.0**62 else np.cumprod([1, *radix[:0:-1]], dtype=np.int64)[::-1].copy()
        self.shape, self.slots = shape, int(min(space, slots))
        self.keys: np.ndarray | None = None  # (slots,) the code held in each slot, -1 none
        self.bits: np.ndarray | None = None  # (slots, bytes) its mask, packed
        self.misses = 0  # states evaluated (for tests and benchmarks)

    def lookup(self, s: State, evaluate) -> np.ndarray:
        """(B, n, k) masks of ``s``'s copies; ``evaluate(rows)`` computes those of copies not held."""
        if self.weights is None:
            self.misses += len(s.pos)
            return evaluate(np.arange(len(s.pos)))
        if self.keys is None:
            self.keys = np.full(self.slots, -1, dtype=np.int64)
            self.bits = np.zeros((self.slots, -(-self.shape[0] * self.shape[1] // 8)), dtype=np.uint8)
        codes = ((s.pos * self.load_radix + s.load) * 4 + s.heading) @ self.weights
        slot = codes % self.slots
        new = np.flatnonzero(self.keys[slot] != codes)
        out = np.unpackbits(self.bits[slot], axis=1, count=self.shape[0] * self.shape[1]).view(bool)
        out = out.reshape(len(codes), *self.shape)
        if len(new):
            fresh = evaluate(new)
            out[new] = fresh  # two of them may share a slot: each keeps its own mask
            self.keys[slot[new]] = codes[new]
            self.bits[slot[new]] = np.packbits(fresh.reshape(len(new), -1), axis=1)
            self.misses += len(new)
        return out
