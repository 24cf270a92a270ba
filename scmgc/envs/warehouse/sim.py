"""B copies of one warehouse with everything an env returns: the piece the single env, the
vector env and the PettingZoo env share (each is a thin Gymnasium/PettingZoo face on it)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.envs.warehouse.accounting import Accounting
from scmgc.envs.warehouse.core import Dynamics, State
from scmgc.envs.warehouse.forbids import Forbids
from scmgc.envs.warehouse.observe import Observer
from scmgc.envs.warehouse.scalar import ScalarHeading
from scmgc.envs.warehouse.settings import Settings, build_tables, load_warehouse, settings_for
from scmgc.envs.warehouse.snapshot import from_snapshot, to_snapshot
from scmgc.warehouse.model import ACTIONS, Warehouse

if TYPE_CHECKING:
    from scmgc.models import LoadedSpec


@dataclass(eq=False)
class Outcome:
    """One step of B copies."""

    obs: Any                     # (B, n, ...) array, or a dict of them
    rewards: np.ndarray          # (B, n)
    costs: dict[str, np.ndarray]  # name -> (B, n)
    truncated: np.ndarray        # (B,)
    action_mask: np.ndarray      # (B, n, n_actions)
    model_actions: np.ndarray    # (B, n): the actions as the verification model reads them


def per_robot(obs: Any, b: int, n: int) -> tuple:
    """Copy ``b``'s observation split per robot: arrays, or dicts of arrays."""
    if isinstance(obs, dict):
        return tuple(_pick(obs, b, i) for i in range(n))
    return tuple(obs[b, i] for i in range(n))


def _pick(tree: Any, b: int, i: int) -> Any:
    if isinstance(tree, dict):
        return {k: _pick(v, b, i) for k, v in tree.items()}
    return tree[b, i]


#: The fields of :class:`State` a saved state holds (not the grids: caches of the positions).
_SAVED = tuple(f for f in State.__dataclass_fields__ if f not in ("agent_grid", "shelf_grid"))


class Simulator:
    def __init__(self, spec: str | Path | Warehouse | LoadedSpec, overrides: dict[str, Any]):
        wh, train, self.name, self.source = load_warehouse(spec)
        self.wh = wh
        self.settings: Settings = settings_for(wh, train, overrides)
        requests = wh.requests
        n_shelves = requests.shelves if requests and requests.shelves and wh.kinematics == "heading" else None
        self.tables = build_tables(wh, self.settings.sensor_range, n_shelves)
        requestable = requests.shelves if requests and requests.shelves else len(self.tables.shelf_home)
        queue = self.settings.request_queue_size or (requests.size if requests else min(len(wh.robots), requestable))
        if queue > requestable:
            raise SpecError(Diagnostic(f"a request queue of {queue} shelves, but only {requestable} shelves can be requested",
                                       hint="lower request_queue_size"))
        self.robots = tuple(r.name for r in wh.robots)
        self.actions = ACTIONS[wh.kinematics]
        self.dynamics = Dynamics(wh, self.tables, queue, requestable)
        self.observer = Observer(self.tables, len(wh.robots), self.settings.observation)
        self.accounting = Accounting(wh, self.settings.reward_type)
        self.forbids = Forbids(wh, self.accounting, self.tables.width, self.tables.n_cells)
        self.scalar = ScalarHeading(self.dynamics) if wh.kinematics == "heading" and not self.forbids else None
        self._all_enabled = np.ones((len(self.robots), len(self.actions)), dtype=np.int8)  # heading: rware offers all
        self.state: State | None = None
        self._forbidden_mask: np.ndarray | None = None

    # --- state -------------------------------------------------------------------------------------

    def reset(self, seeds: np.ndarray, snapshot: Any = None) -> Any:
        """All copies afresh from the random states ``seeds`` (:func:`.rng.seed_states`), or one
        copy from a snapshot; returns observations."""
        if isinstance(snapshot, (list, tuple)):  # one snapshot per copy
            if len(snapshot) != len(seeds):
                raise SpecError(f"{len(snapshot)} snapshots for {len(seeds)} copies; give one per copy")
            parts = [from_snapshot(self.dynamics, snap, seeds[b:b + 1], f"snapshot {b}") for b, snap in enumerate(snapshot)]
            self.state = State(*(np.concatenate([getattr(p, f) for p in parts])
                                 for f in State.__dataclass_fields__ if f not in ("agent_grid", "shelf_grid")))
        elif snapshot is not None:
            self.state = from_snapshot(self.dynamics, snapshot, seeds)
        else:
            self.state = self.dynamics.reset(seeds)
        self._forbidden_mask = None
        return self.observe()

    def get_state(self) -> dict[str, np.ndarray]:
        """Every copy's state as array copies: positions, headings, loads, shelves, requests, the
        step and inactivity counters and the random states: what :meth:`set_state` needs to go
        on exactly (the grids are caches of positions, rebuilt from them)."""
        if self.state is None:
            raise RuntimeError("the warehouse has no state before its first reset")
        return {name: getattr(self.state, name).copy() for name in _SAVED}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore a :meth:`get_state` of a simulator of the same spec and copies. The caller
        checks dtypes and shapes; the values are checked here (a checkpoint is data, and an
        index out of range would fail steps later, far from its cause)."""
        t, n_shelves = self.tables, len(self.tables.shelf_home)
        ranges = {"pos": (0, t.n_cells - 1), "heading": (0, 3), "carry": (-1, n_shelves - 1),
                  "load": (0, int(self.dynamics.capacity.max())), "shelf_pos": (0, t.n_cells - 1),
                  "requests": (0, self.dynamics.requestable - 1), "step": (0, None), "inactive": (0, None)}
        for name, (low, high) in ranges.items():
            a = np.asarray(state[name])
            outside = (a < low) | (a > (np.inf if high is None else high))
            if outside.any():
                within = f"{low}..{high}" if high is not None else f"at least {low}"
                raise ValueError(f"warehouse state field `{name}` holds {a[outside].flat[0]}, not {within}")
        self.state = State(**{name: np.array(state[name]) for name in _SAVED})
        self._forbidden_mask = None

    def reset_where(self, mask: np.ndarray) -> None:
        """Copies where ``mask`` holds afresh, each from its own random stream."""
        s = self.state
        fresh = self.dynamics.reset(s.seeds[mask])
        for name in s.__dataclass_fields__:
            if name not in ("agent_grid", "shelf_grid"):
                getattr(s, name)[mask] = getattr(fresh, name)
        if s.agent_grid is not None:
            self.dynamics.refresh_grids(s, np.flatnonzero(mask))
        self._forbidden_mask = None

    def set_requests(self, b: int, requests: list[int]) -> None:
        """Replace copy ``b``'s request queue (distinct shelf indices), nothing else."""
        req = list(requests)
        if (len(req) != self.dynamics.queue_size or len(set(req)) != len(req)
                or not all(isinstance(r, (int, np.integer)) and 0 <= r < self.dynamics.requestable for r in req)):
            raise SpecError(f"requests must be {self.dynamics.queue_size} distinct shelf indices in "
                            f"0..{self.dynamics.requestable - 1}, not {requests!r}")
        self.state.requests[b] = req

    def observe(self) -> Any:
        return self.observer.observe(self.state, *self.dynamics.grids(self.state))

    def snapshot(self, b: int = 0) -> dict[str, Any]:
        return to_snapshot(self.dynamics, self.state, b)

    # --- stepping ----------------------------------------------------------------------------------

    def step(self, actions: np.ndarray) -> Outcome:
        s = self.state
        actions = np.asarray(actions, dtype=np.int64).reshape(s.pos.shape)
        if actions.min(initial=0) < 0 or actions.max(initial=0) >= len(self.actions):
            raise ValueError(f"actions must lie in 0..{len(self.actions) - 1} ({', '.join(self.actions)}), "
                             f"got {actions.tolist()}")
        if self.accounting.plain is None:
            self.accounting.remember(s)
        cancel = self.forbids.cancelled(s, actions, self._forbidden()) if self.forbids else None
        self._forbidden_mask = None
        events = self.dynamics.step(s, actions, cancel)
        rewards, costs = self.accounting.evaluate_plain(events) or self.accounting.evaluate(s, events, self.tables.width)
        st = self.settings
        truncated = np.zeros(len(s.pos), dtype=bool)
        if st.max_steps:
            truncated |= s.step >= st.max_steps
        if st.max_inactivity_steps:
            truncated |= s.inactive >= st.max_inactivity_steps
        return Outcome(self.observe(), rewards, costs, truncated, self.action_mask(), events.actions)

    def step_one(self, actions) -> tuple:
        """:meth:`step` of a single copy, as the single env returns it: per-robot observations,
        rewards, costs (name -> per-robot tuple), truncated, action mask, the model's actions.
        Heading kinematics runs :mod:`.scalar` (the same step in plain Python)."""
        acts = [int(a) for a in np.asarray(actions).reshape(-1)]
        if self.scalar is None or len(acts) != len(self.robots) or not all(0 <= a < len(self.actions) for a in acts):
            out = self.step(np.array([acts]))
            return (per_robot(out.obs, 0, len(self.robots)), tuple(out.rewards[0].tolist()), {k: tuple(v[0].tolist()) for k, v in out.costs.items()},
                    bool(out.truncated[0]), out.action_mask[0], tuple(out.model_actions[0].tolist()))
        s = self.state
        if self.accounting.plain is None:
            self.accounting.remember(s)
        ev = self.scalar.step(s, acts)
        plain = self.accounting.evaluate_one(ev.before[0], ev.intended[0], ev.delivered[0], ev.returned[0])
        if plain is None:
            for name in ev.__dataclass_fields__:
                setattr(ev, name, np.array(getattr(ev, name)))
            rewards_b, costs_b = self.accounting.evaluate(s, ev, self.tables.width)
            plain = tuple(rewards_b[0].tolist()), {k: tuple(v[0].tolist()) for k, v in costs_b.items()}
        st = self.settings
        truncated = bool((st.max_steps and s.step[0] >= st.max_steps)
                         or (st.max_inactivity_steps and s.inactive[0] >= st.max_inactivity_steps))
        flat = self.settings.observation == "flattened"
        obs = tuple(self.scalar.observe(s)) if flat else per_robot(self.observe(), 0, len(self.robots))
        return obs, plain[0], plain[1], truncated, self._all_enabled.copy(), tuple(ev.actions[0])

    def action_mask(self) -> np.ndarray:
        """(B, n, actions) int8: the kinematics' enabled actions less those forbid rules take away."""
        mask = self.dynamics.action_mask(self.state)
        if self.forbids:
            mask[self._forbidden()] = 0
        return mask

    def _forbidden(self) -> np.ndarray:
        """What forbid rules take away in the current state (computed once per state: every
        change of the state sets ``_forbidden_mask`` to None)."""
        if self._forbidden_mask is None:
            self._forbidden_mask = self.forbids.masked(self.state)
        return self._forbidden_mask
