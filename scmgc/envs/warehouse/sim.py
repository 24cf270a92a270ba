"""B copies of one warehouse with everything an env returns: the piece the single env, the
vector env and the PettingZoo env share (each is a thin Gymnasium/PettingZoo face on it)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.envs.warehouse.accounting import Accounting
from scmgc.envs.warehouse.core import Dynamics, State
from scmgc.envs.warehouse.observe import Observer
from scmgc.envs.warehouse.settings import Settings, build_tables, load_warehouse, settings_for
from scmgc.envs.warehouse.snapshot import from_snapshot, to_snapshot
from scmgc.warehouse.model import ACTIONS, Warehouse


@dataclass(eq=False)
class Outcome:
    """One step of B copies."""

    obs: Any                     # (B, n, ...) array, or a dict of them
    rewards: np.ndarray          # (B, n)
    costs: dict[str, np.ndarray]  # name -> (B, n)
    truncated: np.ndarray        # (B,)
    action_mask: np.ndarray      # (B, n, n_actions)
    model_actions: np.ndarray    # (B, n): the actions as the verification model reads them


class Simulator:
    def __init__(self, spec: str | Path | Warehouse, overrides: dict[str, Any]):
        wh, train, self.name, self.spec_path = load_warehouse(spec)
        self.wh = wh
        self.settings: Settings = settings_for(wh, train, overrides)
        requests = wh.requests
        n_shelves = requests.shelves if requests and requests.shelves and wh.kinematics == "heading" else None
        self.tables = build_tables(wh, self.settings.sensor_range, n_shelves)
        requestable = requests.shelves if requests and requests.shelves else len(self.tables.shelf_home)
        queue = self.settings.request_queue_size or (requests.size if requests else len(wh.robots))
        if queue > requestable:
            raise SpecError(Diagnostic(f"a request queue of {queue} shelves, but only {requestable} shelves can be requested",
                                       hint="lower request_queue_size"))
        self.robots = tuple(r.name for r in wh.robots)
        self.actions = ACTIONS[wh.kinematics]
        self.dynamics = Dynamics(wh, self.tables, queue, requestable)
        self.observer = Observer(self.tables, len(wh.robots), self.settings.observation)
        self.accounting = Accounting(wh, self.settings.reward_type)
        self.state: State | None = None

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
        return self.observe()

    def reset_where(self, mask: np.ndarray) -> None:
        """Copies where ``mask`` holds afresh, each from its own random stream."""
        s = self.state
        fresh = self.dynamics.reset(s.seeds[mask])
        for name in s.__dataclass_fields__:
            if name not in ("agent_grid", "shelf_grid"):
                getattr(s, name)[mask] = getattr(fresh, name)
        if s.agent_grid is not None:
            self.dynamics.refresh_grids(s, np.flatnonzero(mask))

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
        self.accounting.remember(s)
        events = self.dynamics.step(s, actions)
        rewards, costs = self.accounting.evaluate(s, events, self.tables.width)
        st = self.settings
        truncated = np.zeros(len(s.pos), dtype=bool)
        if st.max_steps:
            truncated |= s.step >= st.max_steps
        if st.max_inactivity_steps:
            truncated |= s.inactive >= st.max_inactivity_steps
        return Outcome(self.observe(), rewards, costs, truncated, self.dynamics.action_mask(s), events.actions)

    def action_mask(self) -> np.ndarray:
        return self.dynamics.action_mask(self.state)
