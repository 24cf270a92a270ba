"""``Shielded(env, shield)``: an env with the verified shield's action masks, enforcing on request.

The wrapper reads the env's state as a model state through the env's abstraction (single env:
``env.unwrapped.model_state()``, a dict variable -> value; vector env: ``env.model_states()``,
an (B, n_vars) array in the model's variable order) and the shield's safe joint actions there:

- ``info["action_mask"]``: per agent, the actions some safe joint action gives it (int8; a
  batch (B, agents, actions) bool array for a vector env);
- ``enforce=True`` (default): a joint action that is not safe is replaced by the safe one that
  changes the fewest agents' choices (the first in the shield's order among those);
  ``info["intervened"]`` says whether it was, ``info["interventions"]`` counts them since the
  wrapper was made. A state outside the shield's region (none of its joint actions is known safe,
  e.g. past a runtime shield's horizon) is passed through, marked ``info["unshielded"]``.

With an online shield (:class:`scmgc.shield.online.OnlineShield`, docs/shields.md) the mask of
each agent is its actions that are safe beside every other agent staying, enforcement keeps the
agents' choices in turn where they stay safe (else the agent stays), and
``conditional_mask(k, chosen)`` gives agent k's safe actions beside the choices of agents 0..k-1:
what a sampler that lets agents choose in turn reads (:mod:`scmgc.train.collector`).

Env action ``a`` of agent ``i`` is the model action ``env.model_actions[i][a]`` where the env
names them (the model env does; the warehouse env maps its action order), else the shield's own
index ``a``; agents are the shield's players, one to one and in order.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper

from scmgc.diagnostics import SpecError
from scmgc.shield.online import OnlineShield
from scmgc.shield.shield import Shield
from scmgc.verify.kernel import Kernel


class _Translation:
    """Env action indices <-> the shield's, and env state columns -> the shield's variables."""

    def __init__(self, env, shield: Shield):
        agents = tuple(getattr(env, "agents", None) or getattr(env, "possible_agents", None) or shield.players)
        if len(agents) != len(shield.players):
            raise SpecError(f"the env has {len(agents)} agents ({', '.join(agents)}) but the shield has "
                            f"{len(shield.players)} players ({', '.join(shield.players)})")
        names = getattr(env, "model_actions", None) or shield.player_actions
        self.to_shield, self.to_env = [], []
        for i, (env_acts, acts) in enumerate(zip(names, shield.player_actions)):
            unknown = [a for a in env_acts if a not in acts]
            if unknown:
                raise SpecError(f"env action `{unknown[0]}` of agent {agents[i]} is not an action of the shield's "
                                f"player {shield.players[i]} ({', '.join(acts)})")
            self.to_shield.append(np.array([acts.index(a) for a in env_acts], np.int64))
            back = np.zeros(len(acts), np.int64)
            back[self.to_shield[-1]] = np.arange(len(env_acts))
            self.to_env.append(back)
        self.width = max(len(a) for a in names)
        self.identity = all(np.array_equal(idx, np.arange(len(idx))) for idx in self.to_shield)
        variables = getattr(env, "variables", None)
        if variables is not None and set(shield.variables) - set(variables):
            missing = sorted(set(shield.variables) - set(variables))
            raise SpecError(f"the shield reads variables the env's model state lacks: {', '.join(missing)}")
        self.columns = None if variables is None else np.array([list(variables).index(v) for v in shield.variables])

    def states(self, S: np.ndarray) -> np.ndarray:
        return S if self.columns is None else S[:, self.columns]

    def env_masks(self, shield_masks: np.ndarray) -> np.ndarray:
        if self.identity and shield_masks.shape[2] == self.width:
            return shield_masks
        out = np.zeros(shield_masks.shape[:2] + (self.width,), bool)
        for i, idx in enumerate(self.to_shield):
            out[:, i, :len(idx)] = shield_masks[:, i, idx]
        return out

    def joint_to_shield(self, joint: np.ndarray) -> np.ndarray:
        if self.identity:
            return joint
        return np.stack([self.to_shield[i][joint[:, i]] for i in range(joint.shape[1])], axis=1)

    def joint_to_env(self, joint: np.ndarray, requested: np.ndarray) -> np.ndarray:
        # an idle player (-1) keeps what the agent asked for: the env ignores it there
        if self.identity:
            return np.where(joint >= 0, joint, requested)
        return np.stack([np.where(joint[:, i] >= 0, self.to_env[i][np.maximum(joint[:, i], 0)], requested[:, i])
                         for i in range(joint.shape[1])], axis=1)


class _ShieldLogic:
    """The batched mask and enforcement both wrappers apply."""

    def _init_shield(self, shield: Shield | OnlineShield, enforce: bool, target) -> None:
        self.shield, self.enforce = shield, enforce
        self._tr = _Translation(target, shield)
        self.interventions = 0
        self._online = isinstance(shield, OnlineShield)
        self._step = None  # the online shield's check of the current states

    def safe_masks(self, S: np.ndarray) -> np.ndarray:
        """(N, agents, actions): per agent, the env actions some safe joint action gives it in model states ``S``
        (an online shield: agent 0's given nobody moved yet, the others' given the rest stay)."""
        if self._online:
            self._step = self.shield.step(self._tr.states(S))
            self._first = self.shield.masks(None, self._step)  # agent 0's conditional mask too
            return self._tr.env_masks(self._first)
        return self._tr.env_masks(self.shield.masks(self._tr.states(S)))

    @property
    def in_turn(self) -> bool:
        """Whether agents should choose in turn (:meth:`conditional_mask`): an online shield."""
        return self._online

    def conditional_mask(self, k: int, chosen: np.ndarray) -> np.ndarray:
        """(B, actions) bool: agent ``k``'s safe env actions beside ``chosen`` ((B, agents) env
        actions; those of agents before ``k`` are read) and every later agent staying. Online
        shields only: a full-model shield's masks are per state, not per choice."""
        if not self._online:
            raise SpecError("conditional masks come from an online shield (--shield-kind online)")
        if k == 0:  # nothing chosen before: everyone else stays
            mask = self._first[:, 0]
        else:
            mask = self.shield.conditional(self._step, k, self._tr.joint_to_shield(np.asarray(chosen, np.int64)))
        if self._tr.identity and mask.shape[1] == self._tr.width:
            return mask
        idx = self._tr.to_shield[k]
        out = np.zeros((len(mask), self._tr.width), bool)
        out[:, :len(idx)] = mask[:, idx]
        return out

    def safe_joint(self, S: np.ndarray, requested: np.ndarray, env_mask: np.ndarray | None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(joint to take, intervened, outside the region) for env joint actions ``requested``;
        ``env_mask`` (N, agents, actions), the env's own enabled actions, makes ``requested``
        what the env would take (a disabled choice is the env's to replace, not the shield's)."""
        if env_mask is not None and not env_mask.all():  # all enabled (rware): every choice is the env's
            requested = np.where(Kernel.legal(requested, env_mask)[1], np.argmax(env_mask, axis=2), requested)
        if not self.enforce:
            inside = ~self._step.outside if self._online else self.shield.indices(self._tr.states(S)) >= 0
            return requested, np.zeros(len(S), bool), ~inside
        wanted = self._tr.joint_to_shield(requested)
        if self._online:
            safe, inside = self.shield.repair(None, wanted, self._step)
        else:
            safe, inside = self.shield.closest(self._tr.states(S), wanted)
        # an idle player's choice (-1) never counts as a change
        changed = inside & ((safe != wanted) & (safe >= 0)).any(axis=1)
        self.interventions += int(changed.sum())
        return self._tr.joint_to_env(safe, requested), changed, ~inside


class Shielded(_ShieldLogic, gym.Wrapper):
    """The single-env shield wrapper (a VectorEnv gets :class:`ShieldedVector`)."""

    def __new__(cls, env, shield: Shield, enforce: bool = True):
        if cls is Shielded and isinstance(env, VectorEnv):
            return ShieldedVector(env, shield, enforce)
        return super().__new__(cls)

    def __init__(self, env: gym.Env, shield: Shield, enforce: bool = True):
        gym.Wrapper.__init__(self, env)
        self._init_shield(shield, enforce, env.unwrapped)
        self._state: np.ndarray | None = None

    def _model_state(self) -> np.ndarray:
        return self.shield.vector(self.env.unwrapped.model_state())[None, :]

    def _with_mask(self, info: dict) -> dict:
        own = info.get("action_mask")
        self._env_mask = None if own is None else _stack_masks(own)[None]
        self._state = self._model_state()
        mask = self.safe_masks(self._state)[0]
        space = self.env.action_space
        n = [int(s.n) for s in space.spaces] if hasattr(space, "spaces") else [int(k) for k in space.nvec]
        return {**info, "action_mask": tuple(mask[i, :k].astype(np.int8) for i, k in enumerate(n))}

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, self._with_mask(info)

    def step(self, action):
        requested = np.asarray(action, dtype=np.int64).reshape(1, -1)
        joint, changed, outside = self.safe_joint(self._state, requested, self._env_mask)
        obs, reward, terminated, truncated, info = self.env.step(tuple(int(a) for a in joint[0]))
        info = self._with_mask(info)
        info.update(intervened=bool(changed[0]), interventions=self.interventions, unshielded=bool(outside[0]),
                    shield_action=tuple(int(a) for a in joint[0]))
        return obs, reward, terminated, truncated, info


class ShieldedVector(_ShieldLogic, VectorWrapper):
    """:class:`Shielded` for a VectorEnv: masks and enforcement for all copies in one call."""

    def __init__(self, env: VectorEnv, shield: Shield, enforce: bool = True):
        VectorWrapper.__init__(self, env)
        self._init_shield(shield, enforce, env.unwrapped)
        self._states: np.ndarray | None = None

    def _with_mask(self, infos: dict) -> dict:
        own = infos.get("action_mask")
        self._env_mask = None if own is None else np.asarray(own, dtype=bool)
        self._states = np.asarray(self.env.unwrapped.model_states(), dtype=np.int64)
        return {**infos, "action_mask": self.safe_masks(self._states)}

    def reset(self, **kwargs):
        obs, infos = self.env.reset(**kwargs)
        return obs, self._with_mask(infos)

    def step(self, actions):
        requested = np.asarray(actions, dtype=np.int64).reshape(self.num_envs, -1)
        joint, changed, outside = self.safe_joint(self._states, requested, self._env_mask)
        resetting = getattr(self.env.unwrapped, "autoresetting", None)
        if resetting is not None and resetting.any():  # these copies ignore the action: no intervention
            self.interventions -= int((changed & resetting).sum())
            changed, outside = changed & ~resetting, outside & ~resetting
        obs, rewards, terminated, truncated, infos = self.env.step(joint)
        infos = self._with_mask(infos)
        infos.update(intervened=changed, interventions=self.interventions, unshielded=outside)
        return obs, rewards, terminated, truncated, infos

    def get_state(self) -> dict:
        """The wrapped env's :meth:`get_state` with what the shield carries between steps (the
        model states and env masks it enforces on next, its intervention count)."""
        state = {"env": self.env.get_state(), "interventions": self.interventions, "states": self._states.copy()}
        if self._env_mask is not None:
            state["env_mask"] = self._env_mask.copy()
        return state

    def set_state(self, state: dict) -> None:
        """Restore a :meth:`get_state` of the same env and shield."""
        self.env.set_state(state["env"])
        self.interventions = int(state["interventions"])
        self._states = np.array(state["states"])
        self._env_mask = np.array(state["env_mask"]) if "env_mask" in state else None
        # The online shield's check of the current states (its masks, its repair) belongs to the
        # restored states, not to those of this env's last reset: a function of the states, so
        # computed again rather than saved.
        self.safe_masks(self._states)


def _stack_masks(masks) -> np.ndarray:
    """Per-agent masks of different lengths as one (agents, max_actions) bool array."""
    width = max(len(m) for m in masks)
    out = np.zeros((len(masks), width), bool)
    for i, m in enumerate(masks):
        out[i, :len(m)] = np.asarray(m, dtype=bool)
    return out
