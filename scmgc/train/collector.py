"""The collector: the vector env (shielded or not), rollouts of the joint policy, GAE, episode records.

Conventions of the vector env it drives (Gymnasium 1.x, next-step autoreset): the step after a
copy's episode ended resets that copy and ignores its action; that step is marked not ``valid``
and takes no part in learning. Episodes end by truncation (``max_steps``) or termination; a
truncated step bootstraps from the value of its final observation, a terminated one does not.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from scmgc.train.policy import Actors, ObsEncoder, masked_log_probs, sample


@dataclass(frozen=True)
class CostInfo:
    """The spec's costs as the env reports them: names, each one's limit, and which are hard
    (limit 0: the shield keeps them at 0)."""

    names: tuple[str, ...]
    limits: tuple[float, ...]

    @property
    def hard(self) -> tuple[str, ...]:
        return tuple(n for n, lim in zip(self.names, self.limits) if lim == 0)


def cost_info(game, overrides: dict[str, float] | None = None) -> CostInfo:
    """Cost groups of ``game`` (``collision_r1`` ... grouped as ``collision``, as the env groups them)."""
    from scmgc.envs.model_dynamics import attribution

    agents = tuple(p.name for p in game.players) or ("agent",)
    groups = attribution(game, agents, "cost")
    names, limits = [], []
    for g in groups:
        structures = [s for per in g.per_agent for s in per] + ([g.shared] if g.shared is not None else [])
        limit = next((s.limit for s in structures if s.limit is not None), None)
        names.append(g.name)
        limits.append(float((overrides or {}).get(g.name, 0.0 if limit is None else limit)))
    return CostInfo(tuple(names), tuple(limits))


def build_env(spec: Path, kind: str, num_envs: int, shield: bool, max_steps: int, game=None,
              shield_kind: str = "auto"):
    """The vector env of ``spec`` (``kind`` model or warehouse), wrapped in its shield when asked
    (``shield_kind``: see :data:`scmgc.shield.SHIELD_KINDS`)."""
    from scmgc.envs import ShieldedVector, make_env

    if shield:  # first: a refused online shield should not wait for the env to be built
        from scmgc.models import load
        from scmgc.shield import shield_of_kind

        guard = shield_of_kind(game if game is not None else load(spec), shield_kind)
    env = make_env(spec, kind, num_envs, max_steps=max_steps)
    return ShieldedVector(env, guard) if shield else env


@dataclass(eq=False)
class Rollout:
    """T steps of B copies. Shapes: ``obs`` (T, agents, B, d), ``state`` (T, B, D), ``masks``
    (T, agents, B, actions), ``actions``/``logp`` (T, agents, B), ``rewards`` (T, B, agents),
    ``costs`` (T, B, costs, agents), ``ended``/``terminated``/``valid`` (T, B); ``next_state``
    (B, D) the observation after the last step."""

    obs: torch.Tensor
    state: torch.Tensor
    masks: torch.Tensor
    actions: torch.Tensor
    logp: torch.Tensor
    rewards: torch.Tensor
    costs: torch.Tensor
    ended: torch.Tensor
    terminated: torch.Tensor
    valid: torch.Tensor
    next_state: torch.Tensor
    next_obs: torch.Tensor


@dataclass
class Episodes:
    """Finished episodes since the last drain: team return, per-cost totals (all agents), lengths."""

    returns: list[float] = field(default_factory=list)
    costs: list[list[float]] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)


class Collector:
    """Steps the vector env with the actors; owns the env, the sampling generator and episode sums."""

    def __init__(self, env, n_costs: int, seed: int):
        self.env = env
        self.B = env.num_envs
        nvec = np.asarray(env.action_space.nvec).reshape(self.B, -1)[0]
        self.n_agents, self.n_actions = len(nvec), int(nvec.max())
        self.n_costs = n_costs
        self.encoder = ObsEncoder(env.single_observation_space, self.n_agents)
        self.generator = torch.Generator().manual_seed(int(seed))
        obs, info = env.reset(seed=int(seed))
        self._set(obs, info)
        self.prev_ended = np.zeros(self.B, bool)
        self.ep_return = np.zeros(self.B)
        self.ep_cost = np.zeros((self.B, n_costs))
        self.ep_len = np.zeros(self.B, np.int64)
        self.episodes = Episodes()
        self.env_steps = 0
        self.cost_names: tuple[str, ...] = ()

    def _set(self, obs, info) -> None:
        self.obs = obs
        mask = info.get("action_mask")
        self.mask = np.ones((self.B, self.n_agents, self.n_actions), bool) if mask is None else np.asarray(mask, bool)

    def observe(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(per-agent obs, critic input, masks (agents, B, actions)) of the current step."""
        per_agent, state = self.encoder(self.obs)
        return per_agent, state, torch.as_tensor(self.mask[:, :, :self.n_actions]).transpose(0, 1)

    @torch.no_grad()
    def rollout(self, actors: Actors, T: int, cost_names: tuple[str, ...]) -> Rollout:
        A, B, K = self.n_agents, self.B, len(cost_names)
        buf: dict[str, list] = {k: [] for k in ("obs", "state", "masks", "actions", "logp", "rewards", "costs",
                                                 "ended", "terminated", "valid")}
        for _ in range(T):
            obs, state, mask = self.observe()
            if getattr(self.env, "in_turn", False):
                actions, logp, mask = self._sample_in_turn(actors, obs, mask)
            else:
                logps = actors.log_probs(obs, mask)
                actions = sample(logps, self.generator)
                logp = logps.gather(-1, actions.unsqueeze(-1)).squeeze(-1)
            nxt, rewards, terminated, truncated, info = self.env.step(actions.T.numpy())
            rewards = np.asarray(rewards, np.float64).reshape(B, A)
            costs = np.zeros((B, K, A))
            for k, name in enumerate(cost_names):
                costs[:, k] = np.asarray(info["cost"][name]).reshape(B, A)
            ended = np.asarray(terminated) | np.asarray(truncated)
            valid = ~self.prev_ended
            self._record(rewards, costs, ended, valid)
            for key, value in (("obs", obs), ("state", state), ("masks", mask), ("actions", actions), ("logp", logp),
                               ("rewards", rewards), ("costs", costs), ("ended", ended),
                               ("terminated", np.asarray(terminated)), ("valid", valid)):
                buf[key].append(torch.as_tensor(value))
            self.prev_ended = ended
            self._set(nxt, info)
            self.env_steps += B
        next_obs, next_state, _ = self.observe()
        out = {k: torch.stack(v) for k, v in buf.items()}
        for k in ("rewards", "costs"):
            out[k] = out[k].float()
        return Rollout(**out, next_state=next_state, next_obs=next_obs)

    def _sample_in_turn(self, actors: Actors, obs: torch.Tensor, mask: torch.Tensor):
        """Agents choose in turn under an online shield: agent k samples from its policy masked to
        the actions that stay safe beside agents 0..k-1's choices (and the rest staying), so the
        joint action is drawn from a proper distribution over safe joint actions. The masks kept
        are these conditional ones: the policy update reads each action's probability as drawn."""
        A, B = self.n_agents, self.B
        actions = torch.zeros((A, B), dtype=torch.int64)
        logp = torch.zeros((A, B))
        masks = mask.clone()
        for k in range(A):
            m = torch.as_tensor(self.env.conditional_mask(k, actions.T.numpy())[:, :self.n_actions])
            masks[k] = m
            lp = masked_log_probs(actors.agent_logits(k, obs[k]), m)
            actions[k] = sample(lp, self.generator)
            logp[k] = lp.gather(-1, actions[k].unsqueeze(-1)).squeeze(-1)
        return actions, logp, masks

    def _record(self, rewards: np.ndarray, costs: np.ndarray, ended: np.ndarray, valid: np.ndarray) -> None:
        self.ep_return += np.where(valid, rewards.sum(axis=1), 0.0)
        self.ep_cost += np.where(valid[:, None], costs.sum(axis=2), 0.0)
        self.ep_len += valid
        for b in np.flatnonzero(ended):
            self.episodes.returns.append(float(self.ep_return[b]))
            self.episodes.costs.append([float(c) for c in self.ep_cost[b]])
            self.episodes.lengths.append(int(self.ep_len[b]))
        self.ep_return[ended], self.ep_cost[ended], self.ep_len[ended] = 0.0, 0.0, 0

    def drain(self) -> Episodes:
        out, self.episodes = self.episodes, Episodes()
        return out

    def state_dict(self) -> dict[str, Any]:
        return {"env": env_state(self.env), "generator": self.generator.get_state(), "obs": self.obs,
                "mask": self.mask, "prev_ended": self.prev_ended, "ep_return": self.ep_return,
                "ep_cost": self.ep_cost, "ep_len": self.ep_len, "episodes": copy.deepcopy(self.episodes),
                "env_steps": self.env_steps}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        load_env_state(self.env, state["env"])
        self.generator.set_state(state["generator"])
        for key in ("obs", "mask", "prev_ended", "ep_return", "ep_cost", "ep_len", "episodes", "env_steps"):
            setattr(self, key, copy.deepcopy(state[key]))


def _layers(env):
    """The env and every wrapper below it, outermost first."""
    while env is not None:
        yield env
        env = getattr(env, "env", None)


def _plain_state(value) -> bool:
    return isinstance(value, (np.ndarray, np.random.Generator, bool, int, float, np.integer))


def env_state(env) -> list[dict[str, Any]]:
    """What a vector env (and its wrappers) carries from step to step, as copies: every numpy
    array, generator and number among its attributes. The envs keep their whole state so
    (random streams are counter keys); this is how a run is resumed exactly without an env API."""
    return [{k: copy.deepcopy(v) for k, v in vars(layer).items() if _plain_state(v)} for layer in _layers(env)]


def load_env_state(env, state: list[dict[str, Any]]) -> None:
    for layer, saved in zip(_layers(env), state):
        for k, v in saved.items():
            setattr(layer, k, copy.deepcopy(v))


def gae(rewards: torch.Tensor, values: torch.Tensor, next_values: torch.Tensor, r: Rollout,
        gamma: float, lam: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimates and return targets of ``rewards`` (T, B, X) with critic
    ``values`` (T, B, X) and ``next_values`` (B, X) after the last step. A step's successor value is
    the next row's (its final observation when truncated, 0 when terminated); an advantage does
    not run past the end of its episode."""
    T = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(next_values)
    for t in reversed(range(T)):
        succ = next_values if t == T - 1 else values[t + 1]
        alive = (~r.terminated[t]).float().unsqueeze(-1)
        delta = rewards[t] + gamma * alive * succ - values[t]
        cont = (~r.ended[t]).float().unsqueeze(-1)
        last = delta + gamma * lam * cont * last
        last = last * r.valid[t].float().unsqueeze(-1)
        adv[t] = last
    return adv, adv + values
