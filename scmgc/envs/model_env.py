"""The model env: a game IR (any spec, any PRISM-games model) as an environment.

This is the exact semantics of what was verified: the state is the model's variables, each agent
(a player) picks one of its player's actions, the next state is drawn from the joint command's
distribution by :class:`scmgc.verify.kernel.Kernel` (the reading of the model the explorer uses),
the rewards and costs are the model's reward structures (:mod:`scmgc.envs.model_dynamics`).

Spaces and conventions (all three classes):

- observation: ``Box(lows, highs, (n_vars,), int64)``, the variables in the explorer's order
  (globals, then each module's; booleans as 0/1). Every agent observes the whole state.
- action: agent ``i`` picks ``Discrete(len(actions[i]))``, indices into ``model_actions[i]``
  (the explorer's per-player actions). A single env takes a tuple of ints, the vector env an
  ``(B, agents)`` array. An agent whose choice is disabled in the state takes its first enabled
  action (``info["replaced"]``); one with nothing enabled is idle. ``info["action_mask"]`` says
  what is enabled.
- reward: a tuple of floats, one per agent; ``info["cost"]``: cost name -> per-agent values;
  ``info["labels"]``: label name -> value in the new state.
- episodes end by truncation at ``max_steps``, never by termination (a deadlock state keeps its
  value, PRISM's self-loop, and is reported as ``info["deadlock"]``).
- ``snapshot()`` is ``{"step": t, "variables": {name: value}}``; ``reset(options={"state":
  snapshot})`` starts there.
- seeding: ``reset(seed=s)`` starts the random stream ``s``; a vector env seeded ``s`` runs copy
  ``i`` on stream ``s + i``, so it equals B single envs seeded ``s, s+1, ...`` step for step.
"""

from __future__ import annotations

import copy
from functools import cached_property
from pathlib import Path
from typing import Any, Mapping

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from pettingzoo import ParallelEnv

from scmgc.diagnostics import DiagnosticBag, SpecError, brief, did_you_mean
from scmgc.envs import streams
from scmgc.envs.model_dynamics import DEFAULT_MAX_STEPS, ModelDynamics
from scmgc.ir.game import Game
from scmgc.verify.compile import Scalar


class _ModelBase:
    """What the single and vector env share: the dynamics, spaces and snapshots."""

    def _setup(self, game: Game, constants: Mapping[str, Scalar] | None, max_steps: int, emitted=None,
               agent_names: tuple[str, ...] | None = None) -> None:
        self.dynamics = ModelDynamics(game, constants, max_steps, emitted)
        k = self.dynamics.kernel
        self.game = game
        #: The model's players (what shields and properties name).
        self.players = k.agents
        if agent_names is not None and len(agent_names) != len(k.agents):
            raise ValueError(f"{len(agent_names)} agent names for the model's {len(k.agents)} players")
        #: The agents: the robots' names for a warehouse spec's game (as the warehouse env), else the players.
        self.agents = tuple(agent_names) if agent_names is not None else k.agents
        self.variables = k.variables
        #: Per agent, the model action name of each action index.
        self.model_actions = k.agent_actions
        self.max_steps = self.dynamics.max_steps
        self.single_observation_space = spaces.Box(k.lows.copy(), k.highs.copy(), (len(k.variables),), np.int64)
        self.single_action_space = spaces.Tuple(tuple(spaces.Discrete(n) for n in self.dynamics.n_actions))

    def _read_snapshot(self, snap: Any) -> tuple[np.ndarray, int]:
        """A snapshot's state row and step, checked against the model: every variable given, an
        integer variable an integer in its range, a boolean one true/false (or 0/1, as observations
        write it), the step an integer in 0..max_steps; every mistake reported at once."""
        if not isinstance(snap, Mapping) or "variables" not in snap or set(snap) - {"step", "variables"}:
            raise SpecError('a model-env snapshot is {"step": t, "variables": {name: value}}',
                            hint="use what snapshot() returned")
        values = snap["variables"]
        if not isinstance(values, Mapping):
            raise SpecError(f"snapshot `variables` must map each model variable to its value, not {brief(values)}",
                            hint="use what snapshot() returned")
        unknown = [n for n in values if n not in self.variables]
        missing = [n for n in self.variables if n not in values]
        if unknown:
            raise SpecError(f"snapshot sets `{str(unknown[0])[:40]}`, which is not a variable of the model",
                            hint=did_you_mean(str(unknown[0]), self.variables))
        if missing:
            raise SpecError(f"snapshot gives no value to {', '.join(missing)}",
                            hint="a model-env snapshot lists every variable")
        k = self.dynamics.kernel
        booleans = k.compiler.booleans
        bag = DiagnosticBag()
        row = np.zeros(len(self.variables), dtype=np.int64)
        for i, name in enumerate(self.variables):
            value = values[name]
            if name in booleans and not (isinstance(value, bool) or (isinstance(value, int) and value in (0, 1))):
                bag.error(f"snapshot key `variables.{name}`: `{name}` is a boolean variable, not {brief(value)}",
                          hint="give true or false")
            elif name not in booleans and (isinstance(value, bool) or not isinstance(value, (int, np.integer))):
                bag.error(f"snapshot key `variables.{name}`: `{name}` is an integer variable in "
                          f"[{k.lows[i]}..{k.highs[i]}], not {brief(value)}")
            elif not k.lows[i] <= value <= k.highs[i]:
                bag.error(f"snapshot gives `{name}` the value {value}, outside its range [{k.lows[i]}..{k.highs[i]}]")
            else:
                row[i] = int(value)
        step = snap.get("step", 0)
        if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or not 0 <= step <= self.max_steps:
            bag.error(f"snapshot key `step`: {brief(step)} is not an integer in 0..{self.max_steps} (max_steps)")
        bag.raise_if_errors()
        return row, int(step)

    def _snapshot(self, row: np.ndarray, t: int) -> dict:
        return {"step": int(t), "variables": self.dynamics.kernel.state_dict(row)}


class ModelEnv(_ModelBase, gym.Env):
    """One copy of the model (see the module docstring for spaces and conventions)."""

    metadata = {"render_modes": ["ansi"]}

    def __init__(self, game: Game, constants: Mapping[str, Scalar] | None = None,
                 max_steps: int = DEFAULT_MAX_STEPS, render_mode: str | None = None, emitted=None,
                 agent_names: tuple[str, ...] | None = None):
        if render_mode not in (None, "ansi"):
            raise ValueError(f"render_mode {render_mode!r} is not supported; the model env renders 'ansi' text")
        self._setup(game, constants, max_steps, emitted, agent_names)
        self.render_mode = render_mode
        self.observation_space = self.single_observation_space
        self.action_space = self.single_action_space
        self._key: np.ndarray | None = None
        self._state = self.dynamics.initial(streams.seed_keys(np.array([0])))[0]
        self._t = 0
        self._mask = self.dynamics.masks(self._state[None])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._key = streams.seed_keys(np.array([seed]))
        elif self._key is None:
            self._key = streams.seed_keys(np.array([self.np_random.integers(0, 2 ** 62)]))
        else:
            self._key = streams.next_keys(self._key)
        if options and "state" in options:
            self._state, self._t = self._read_snapshot(options["state"])
        else:
            self._state, self._t = self.dynamics.initial(self._key)[0], 0
        self._mask = self.dynamics.masks(self._state[None])
        return self._state.copy(), self._info(self._state[None], self._mask)

    def step(self, action):
        joint = np.asarray(action, dtype=np.int64).reshape(1, -1)
        if joint.shape[1] != len(self.agents):
            raise ValueError(f"a joint action has one int per agent ({', '.join(self.agents)}), not {joint.shape[1]}")
        S = self._state[None]
        out = self.dynamics.step(S, joint, self._mask, self._key, np.array([self._t], np.uint64))
        self._state, self._t = out.states[0], self._t + 1
        self._mask = self.dynamics.masks(out.states)
        info = self._info(out.states, self._mask)
        info["cost"] = {k: tuple(float(x) for x in v[0]) for k, v in out.costs.items()}
        info["replaced"] = tuple(bool(x) for x in out.replaced[0])
        info["deadlock"] = bool(out.stuck[0])
        return self._state.copy(), tuple(float(r) for r in out.rewards[0]), False, self._t >= self.max_steps, info

    def _info(self, S: np.ndarray, mask: np.ndarray) -> dict:
        return {"action_mask": tuple(mask[0, i, :n].astype(np.int8) for i, n in enumerate(self.dynamics.n_actions)),
                "labels": {k: bool(v[0]) for k, v in self.dynamics.labels(S).items()}}

    def snapshot(self) -> dict:
        """The full state as JSON-able data: ``{"step": t, "variables": {name: value}}``."""
        return self._snapshot(self._state, self._t)

    def model_state(self) -> dict[str, int | bool]:
        """The model variables of the current state (the model env is its own abstraction)."""
        return self.dynamics.kernel.state_dict(self._state)

    def render(self):
        if self.render_mode == "ansi":
            return f"step {self._t}: " + ", ".join(f"{k}={v}" for k, v in self.model_state().items())
        return None


class ModelVectorEnv(_ModelBase, VectorEnv):
    """B copies stepped in one numpy call, with Gymnasium 1.x next-step autoreset: the step after
    a copy's episode ended resets that copy (observation of the new episode, reward 0)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, game: Game, num_envs: int, constants: Mapping[str, Scalar] | None = None,
                 max_steps: int = DEFAULT_MAX_STEPS, emitted=None, agent_names: tuple[str, ...] | None = None):
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, not {num_envs}")
        self._setup(game, constants, max_steps, emitted, agent_names)
        self.num_envs = int(num_envs)
        B = self.num_envs
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, B)
        nvec = np.tile(np.array(self.dynamics.n_actions, dtype=np.int64), (B, 1))
        self.action_space = spaces.MultiDiscrete(nvec)
        self._keys = streams.seed_keys(np.arange(B))
        self._states = self.dynamics.initial(self._keys)
        self._t = np.zeros(B, np.int64)
        self._mask = self.dynamics.masks(self._states)
        self._autoreset = np.zeros(B, bool)
        self._started = False

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        super().reset(seed=seed if isinstance(seed, int) or seed is None else None)
        B = self.num_envs
        if seed is None:
            self._keys = streams.next_keys(self._keys) if self._started else \
                streams.seed_keys(self.np_random.integers(0, 2 ** 62, size=B))
        else:
            seeds = np.arange(seed, seed + B) if isinstance(seed, int) else np.asarray(seed, dtype=np.int64)
            if len(seeds) != B:
                raise ValueError(f"reset got {len(seeds)} seeds for {B} envs")
            self._keys = streams.seed_keys(seeds)
        self._started = True
        if options and "state" in options:
            row, t = self._read_snapshot(options["state"])
            self._states, self._t = np.repeat(row[None], B, axis=0), np.full(B, t, np.int64)
        else:
            self._states, self._t = self.dynamics.initial(self._keys), np.zeros(B, np.int64)
        self._mask = self.dynamics.masks(self._states)
        self._autoreset[:] = False
        return self._states.copy(), self._infos(self._states, self._mask)

    def step(self, actions):
        joint = np.asarray(actions, dtype=np.int64).reshape(self.num_envs, len(self.agents))
        S, B = self._states, self.num_envs
        out = self.dynamics.step(S, joint, self._mask, self._keys, self._t.astype(np.uint64))
        nxt, rewards, costs, replaced, stuck = out.states, out.rewards, out.costs, out.replaced, out.stuck
        t = self._t + 1
        again = self._autoreset
        if again.any():  # next-step autoreset: these copies start their next episode instead
            self._keys[again] = streams.next_keys(self._keys[again])
            nxt[again] = self.dynamics.initial(self._keys[again])
            t[again] = 0
            rewards[again] = 0.0
            for v in costs.values():
                v[again] = 0.0
            replaced[again] = False
            stuck[again] = False
        self._states, self._t = nxt, t
        self._mask = self.dynamics.masks(nxt)
        truncated = (t >= self.max_steps) & ~again
        self._autoreset = truncated.copy()
        infos = self._infos(nxt, self._mask)
        infos["cost"], infos["replaced"], infos["deadlock"] = costs, replaced, stuck
        return nxt.copy(), rewards, np.zeros(B, bool), truncated, infos

    def _infos(self, S: np.ndarray, mask: np.ndarray) -> dict:
        return {"action_mask": mask.copy(), "labels": self.dynamics.labels(S)}

    def get_state(self) -> dict[str, Any]:
        """The whole state a step depends on, as copies: every copy's model state, step count and
        random key, the masks, which copies reset next step, and the generator an unseeded first
        reset draws from. :meth:`set_state` of it makes this env step on exactly as it would have."""
        return {"states": self._states.copy(), "t": self._t.copy(), "keys": self._keys.copy(),
                "mask": self._mask.copy(), "autoreset": self._autoreset.copy(), "started": self._started,
                "np_random": copy.deepcopy(self.np_random)}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`get_state` of an env of the same game and ``num_envs`` (the caller checks
        dtypes and shapes; the values are checked here: a checkpoint is data)."""
        space = self.single_observation_space
        states, t = np.asarray(state["states"]), np.asarray(state["t"])
        if ((states < space.low) | (states > space.high)).any() or (t < 0).any():
            raise ValueError("model env state holds a variable outside its range or a negative step count")
        self._states, self._t = np.array(state["states"]), np.array(state["t"])
        self._keys, self._mask = np.array(state["keys"]), np.array(state["mask"])
        self._autoreset, self._started = np.array(state["autoreset"], dtype=bool), bool(state["started"])
        self._np_random = copy.deepcopy(state["np_random"])

    @property
    def autoresetting(self) -> np.ndarray:
        """(B,) bool: the copies whose next step starts a new episode (and ignores its action)."""
        return self._autoreset.copy()

    def snapshots(self) -> list[dict]:
        """Each copy's :meth:`ModelEnv.snapshot`."""
        return [self._snapshot(row, t) for row, t in zip(self._states, self._t.tolist())]

    def model_states(self) -> np.ndarray:
        """``(B, n_vars)``: every copy's model variables, in the explorer's order."""
        return self._states.copy()


class ModelParallelEnv(ParallelEnv):
    """The model env as a PettingZoo ParallelEnv: dicts keyed by agent (the model's players);
    per-agent infos carry that agent's ``action_mask`` and ``cost`` values."""

    metadata = {"render_modes": ["ansi"], "name": "scmgc_model"}

    def __init__(self, game: Game, constants: Mapping[str, Scalar] | None = None,
                 max_steps: int = DEFAULT_MAX_STEPS, render_mode: str | None = None, emitted=None,
                 agent_names: tuple[str, ...] | None = None):
        self.env = ModelEnv(game, constants, max_steps, render_mode, emitted, agent_names)
        self.metadata = {**self.metadata, "name": f"scmgc_{game.name}"}
        self.render_mode = render_mode
        self.possible_agents = list(self.env.agents)
        self.agents: list[str] = []

    @cached_property
    def _spaces(self) -> dict[str, spaces.Discrete]:
        return dict(zip(self.possible_agents, self.env.action_space.spaces))

    def observation_space(self, agent: str) -> spaces.Box:
        return self.env.observation_space

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return {a: obs.copy() for a in self.agents}, self._split(info)

    def step(self, actions: dict[str, int]):
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for agent {missing[0]}; a ParallelEnv step takes one per agent")
        obs, rewards, terminated, truncated, info = self.env.step(tuple(int(actions[a]) for a in self.possible_agents))
        out = ({a: obs.copy() for a in self.agents}, dict(zip(self.agents, rewards)),
               {a: terminated for a in self.agents}, {a: truncated for a in self.agents}, self._split(info))
        if terminated or truncated:
            self.agents = []
        return out

    def _split(self, info: dict) -> dict[str, dict]:
        out = {}
        for i, a in enumerate(self.possible_agents):
            mine = {"action_mask": info["action_mask"][i], "labels": info["labels"]}
            if "cost" in info:
                mine["cost"] = {k: v[i] for k, v in info["cost"].items()}
                mine["replaced"] = info["replaced"][i]
                mine["deadlock"] = info["deadlock"]
            out[a] = mine
        return out

    def snapshot(self) -> dict:
        return self.env.snapshot()

    def model_state(self) -> dict[str, int | bool]:
        return self.env.model_state()

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()


def from_prism(model: str | Path | Game, props: str | Path | None = None, constants: Mapping[str, Scalar] | None = None,
               num_envs: int | None = None, parallel: bool = False, **overrides):
    """The model env of a PRISM-games model file (or an IR ``Game``); ``props`` adds its properties
    file's labels. ``num_envs``: a :class:`ModelVectorEnv`; ``parallel``: a :class:`ModelParallelEnv`."""
    if isinstance(model, Game):
        game = model
    else:
        from scmgc.models import load_for_check

        game, _, _ = load_for_check(Path(model), None if props is None else Path(props),
                                    {k: str(v) for k, v in (constants or {}).items()})
        constants = None
    return model_env(game, constants, num_envs, parallel, **overrides)


def model_env(game: Game, constants: Mapping[str, Scalar] | None = None, num_envs: int | None = None,
              parallel: bool = False, **overrides):
    """A single, vector (``num_envs``) or PettingZoo (``parallel``) model env of ``game``
    (``agent_names``: what to call the players, as :func:`scmgc.envs.make_env` names robots)."""
    unknown = set(overrides) - {"max_steps", "render_mode", "agent_names"}
    if unknown:
        raise SpecError(f"the model env has no setting `{sorted(unknown)[0]}`", hint="settings: max_steps, render_mode")
    if parallel:
        return ModelParallelEnv(game, constants, **overrides)
    if num_envs is not None:
        overrides.pop("render_mode", None)
        return ModelVectorEnv(game, num_envs, constants, **overrides)
    return ModelEnv(game, constants, **overrides)
