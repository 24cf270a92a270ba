"""The warehouse env's three faces over one :class:`~scmgc.envs.warehouse.sim.Simulator`.

``WarehouseEnv`` (Gymnasium)
    Observation space: a ``Tuple`` of one space per robot (rware's layout, see
    :mod:`.observe`); action space: a ``Tuple`` of ``Discrete(5)`` (heading: noop, forward,
    left, right, toggle_load, rware's ``Action``) or ``Discrete(6)`` (absolute: up, down, left,
    right, load, unload). ``step(actions)`` takes one int per robot (spec order) and returns a
    tuple of per-robot observations, a tuple of per-robot float rewards, ``terminated`` (always
    False: a warehouse has no terminal state), ``truncated`` (``max_steps`` or
    ``max_inactivity_steps`` reached) and ``info`` with ``"cost"`` (cost name → tuple of
    per-robot values of this step), ``"action_mask"`` ((n, actions) int8, for the next step)
    and ``"model_actions"`` (the actions as the verification model reads them, see
    :meth:`.core.Dynamics.step`).
    ``reset(seed=..., options={"state": snapshot})`` starts from a snapshot; ``snapshot()``,
    ``model_state()``, ``render()`` (``rgb_array``).
``WarehouseVectorEnv`` (Gymnasium ``VectorEnv``)
    B copies in one numpy step: observations ``(B, n, ...)``, rewards and costs ``(B, n)``,
    terminated/truncated ``(B,)``, next-step autoreset (Gymnasium 1.x). Copy i seeded ``seed + i``
    equals a single env seeded ``seed + i``.
``WarehouseParallelEnv`` (PettingZoo ``ParallelEnv``)
    Agents are the spec's robot names; dicts per agent.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from pettingzoo import ParallelEnv

from scmgc.envs.warehouse import rng
from scmgc.envs.warehouse.render import render_rgb
from scmgc.envs.warehouse.sim import Simulator, per_robot
from scmgc.warehouse.model import Warehouse


def _first_seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**62))


class _Models:
    """The model the spec lowers to, for :meth:`model_state` (built on first use)."""

    def __init__(self, sim: Simulator):
        self.sim, self._game = sim, None

    @property
    def game(self):
        if self._game is None:
            if self.sim.source is not None:
                self._game = self.sim.source.base_game
            else:
                from scmgc.lower.warehouse import lower_warehouse

                self._game = lower_warehouse(self.sim.wh).game(self.sim.name)
        return self._game


class _Named:
    """What the single, vector and PettingZoo envs share about names."""

    sim: Simulator

    @property
    def robots(self) -> tuple[str, ...]:
        """The agents: the spec's robots, in spec order (rware's agent order)."""
        return self.sim.robots

    @property
    def action_labels(self) -> tuple[tuple[str, ...], ...]:
        """Per robot, the model's action label of each action index (``r1_forward``): map env
        actions to a player's actions in the explored game by these, not by position."""
        return tuple(tuple(f"{r}_{a}" for a in self.sim.actions) for r in self.sim.robots)


class WarehouseEnv(_Named, gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, spec: str | Path | Warehouse, **overrides: Any):
        self.sim = Simulator(spec, overrides)
        self.render_mode = self.sim.settings.render_mode
        n = len(self.sim.robots)
        self.observation_space = spaces.Tuple([self.sim.observer.space()] * n)
        #: The same with the observations' true bounds (the single-agent view declares them).
        self.bounded_observation_space = spaces.Tuple([self.sim.observer.bounded_space()] * n)
        self.action_space = spaces.Tuple([spaces.Discrete(len(self.sim.actions))] * n)
        self._models = _Models(self.sim)
        self._seeded = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None or not self._seeded:
            seeds = rng.seed_states(np.array([seed if seed is not None else _first_seed(self.np_random)]))
            self._seeded = True
        else:
            seeds = self.sim.state.seeds
        obs = self.sim.reset(seeds, (options or {}).get("state"))
        return per_robot(obs, 0, len(self.robots)), {"action_mask": self.sim.action_mask()[0]}

    def step(self, actions):
        obs, rewards, costs, truncated, mask, model_actions = self.sim.step_one(actions)
        info = {"cost": costs, "action_mask": mask, "model_actions": model_actions}
        return tuple(obs), rewards, False, truncated, info

    def snapshot(self) -> dict[str, Any]:
        """The full state as JSON-able data (see :mod:`scmgc.envs.warehouse.snapshot`)."""
        return self.sim.snapshot(0)

    def set_requests(self, requests: list[int]):
        """Replace the request queue (e.g. to follow another simulator's random draw); returns
        the observations under the new queue."""
        self.sim.set_requests(0, requests)
        return per_robot(self.sim.observe(), 0, len(self.robots))

    def model_state(self) -> dict[str, int | bool]:
        """The verification model's variables for the current state (the spec's abstraction)."""
        from scmgc.envs.abstraction import model_state

        return model_state(self._models.game, self.snapshot())

    def render(self):
        return render_rgb(self.sim.tables, self.sim.state, 0)


class WarehouseVectorEnv(_Named, VectorEnv):
    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, spec: str | Path | Warehouse, num_envs: int, **overrides: Any):
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, not {num_envs!r}")
        self.sim = Simulator(spec, overrides)
        self.num_envs = num_envs
        self.render_mode = self.sim.settings.render_mode
        n, robot = len(self.sim.robots), self.sim.observer.space()
        self.single_observation_space = _stacked(robot, (n,))
        self.observation_space = _stacked(robot, (num_envs, n))
        self.single_action_space = spaces.MultiDiscrete(np.full(n, len(self.sim.actions)))
        self.action_space = spaces.MultiDiscrete(np.full((num_envs, n), len(self.sim.actions)))
        self._models = _Models(self.sim)
        self._model_columns = None  # where model_states puts each robot's values (worked out once)
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._seeded = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """All copies afresh (copy i seeded ``seed + i``), or from ``options={"state": [snapshot
        of copy 0, ..., of copy B-1]}``."""
        snapshots = (options or {}).get("state")
        if seed is not None or not self._seeded:
            base = seed if seed is not None else _first_seed(np.random.default_rng())
            self.sim.reset(rng.seed_states(np.arange(self.num_envs) + base), snapshots)
            self._seeded = True
        elif snapshots is not None:
            self.sim.reset(self.sim.state.seeds.copy(), snapshots)
        else:
            self.sim.reset_where(np.ones(self.num_envs, dtype=bool))
        self._autoreset[:] = False
        return self.sim.observe(), {"action_mask": self.sim.action_mask()}

    def step(self, actions):
        restart = self._autoreset.copy()
        out = self.sim.step(np.asarray(actions).reshape(self.num_envs, -1))
        if restart.any():  # next-step autoreset: these copies start afresh, their actions ignored
            self.sim.reset_where(restart)
            out.obs = self.sim.observe()
            out.rewards[restart] = 0.0
            for v in out.costs.values():
                v[restart] = 0.0
            out.truncated[restart] = False
            out.action_mask = self.sim.action_mask()
        self._autoreset = out.truncated.copy()
        terminated = np.zeros(self.num_envs, dtype=bool)
        info = {"cost": out.costs, "action_mask": out.action_mask, "model_actions": out.model_actions}
        return out.obs, out.rewards, terminated, out.truncated, info

    def get_state(self) -> dict[str, Any]:
        """The whole state a step depends on (every copy's simulator state, random states and
        counters included, and which copies reset next step), as copies: :meth:`set_state` of it
        makes this env step on exactly as it would have (how a training run resumes exactly)."""
        return {"sim": self.sim.get_state(), "autoreset": self._autoreset.copy(), "seeded": self._seeded}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`get_state` of an env of the same spec, settings and ``num_envs``."""
        self.sim.set_state(state["sim"])
        self._autoreset = np.array(state["autoreset"], dtype=bool)
        self._seeded = bool(state["seeded"])

    def snapshot(self, index: int = 0) -> dict[str, Any]:
        return self.sim.snapshot(index)

    def set_requests(self, index: int, requests: list[int]):
        """Replace copy ``index``'s request queue; returns every copy's observations."""
        self.sim.set_requests(index, requests)
        return self.sim.observe()

    def model_states(self) -> np.ndarray:
        """(B, n_vars) int64 model states, columns in the explorer's variable order."""
        from scmgc.envs.abstraction import ModelColumns

        s, W = self.sim.state, self.sim.tables.width
        values = {"x": s.pos % W, "y": s.pos // W, "load": s.load, "heading": s.heading}
        if self._model_columns is None:
            self._model_columns = ModelColumns.of(self._models.game, self.robots, tuple(values))
        return self._model_columns.fill(values)

    def render(self):
        return render_rgb(self.sim.tables, self.sim.state, 0)


def _stacked(space: spaces.Space, shape: tuple[int, ...]) -> spaces.Space:
    """``space`` with leading dimensions ``shape`` (boxes and dicts of them)."""
    if isinstance(space, spaces.Dict):
        return spaces.Dict({k: _stacked(v, shape) for k, v in space.spaces.items()})
    if isinstance(space, spaces.Box):
        return spaces.Box(np.broadcast_to(space.low, shape + space.shape), np.broadcast_to(space.high, shape + space.shape),
                          dtype=space.dtype)
    if isinstance(space, spaces.MultiBinary):
        return spaces.MultiBinary(list(shape + tuple(np.atleast_1d(space.n))))
    if isinstance(space, spaces.Discrete):
        return spaces.MultiDiscrete(np.full(shape, space.n))
    if isinstance(space, spaces.MultiDiscrete):
        return spaces.MultiDiscrete(np.broadcast_to(space.nvec, shape + space.nvec.shape))
    raise TypeError(f"cannot stack {space}")


class WarehouseParallelEnv(ParallelEnv):
    metadata = {"render_modes": ["rgb_array"], "name": "scmgc_warehouse"}

    def __init__(self, spec: str | Path | Warehouse, **overrides: Any):
        self.env = WarehouseEnv(spec, **overrides)
        self.possible_agents = list(self.env.robots)
        self.agents: list[str] = []
        self.render_mode = self.env.render_mode
        self.metadata = {**self.metadata, "name": f"scmgc_{self.env.sim.name}"}
        self._obs_spaces = dict(zip(self.possible_agents, self.env.observation_space.spaces))
        self._act_spaces = dict(zip(self.possible_agents, self.env.action_space.spaces))

    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return dict(zip(self.agents, obs)), {a: {"action_mask": m} for a, m in zip(self.agents, info["action_mask"])}

    def step(self, actions: dict[str, int]):
        joint = [int(actions[a]) for a in self.possible_agents]
        obs, rewards, terminated, truncated, info = self.env.step(joint)
        names = self.possible_agents
        infos = {a: {"cost": {k: v[i] for k, v in info["cost"].items()}, "action_mask": info["action_mask"][i]}
                 for i, a in enumerate(names)}
        out = (dict(zip(names, obs)), dict(zip(names, rewards)), {a: terminated for a in names},
               {a: truncated for a in names}, infos)
        if terminated or truncated:
            self.agents = []
        return out

    def snapshot(self) -> dict[str, Any]:
        return self.env.snapshot()

    def model_state(self) -> dict[str, int | bool]:
        return self.env.model_state()

    def render(self):
        return self.env.render()
