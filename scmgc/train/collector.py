"""The collector: the vector env (shielded or not), rollouts of the joint policy, GAE, episode records.

Conventions of the vector env it drives (Gymnasium 1.x, next-step autoreset): the step after a
copy's episode ended resets that copy and ignores its action; that step is marked not ``valid``
and takes no part in learning. Episodes end by truncation (``max_steps``) or termination; a
truncated step bootstraps from the value of its final observation, a terminated one does not.
"""

from __future__ import annotations

import copy
import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import torch

from scmgc.train.policy import ObsEncoder, masked_log_probs, sample
from scmgc.train.protocol import JointPolicy
from scmgc.train.state_codec import StateError, check_like


def training_game(spec):
    """The game training trains on: the spec's game as written (a spec's csg, whose players are
    the warehouse env's robots; a PRISM model's own type), whatever model type ``targets`` lists
    first. Its env, its shield and its costs all come from this one game."""
    return spec.base_game


def build_env(spec, kind: str, num_envs: int, shield: bool, max_steps: int, game=None,
              shield_kind: str = "auto", guard=None):
    """The vector env of ``spec`` (a path or a :class:`scmgc.models.LoadedSpec`; ``kind`` model
    or warehouse), wrapped in its shield when asked: ``guard`` when given (a shield built or
    loaded before, scmgc/train/run_shield.py), else one of ``shield_kind`` (see
    :data:`scmgc.shield.SHIELD_KINDS`) built here. ``game`` (default :func:`training_game`) is the
    game of both the model env and the shield, so their players agree."""
    from scmgc.envs import ShieldedVector, make_env
    from scmgc.models import loaded

    spec = loaded(spec)
    game = game if game is not None else training_game(spec)
    if shield and guard is None:  # first: a refused online shield should not wait for the env to be built
        from scmgc.train.run_shield import build

        guard = build(spec.path, game, shield_kind)
    env = make_env(spec, kind, num_envs, model_type=game.model_type, max_steps=max_steps)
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
    dist: torch.Tensor | None = None
    """(T, agents, B, actions): the rollout policy's log-probabilities at every step, kept only
    while the collector ``traces`` (docs/learning-diagnosis.md); None otherwise."""
    intervened: torch.Tensor | None = None
    """(T, B): whether the shield replaced the sampled joint action, kept only while tracing."""


@dataclass
class Episodes:
    """Finished episodes since the last drain: team return, per-cost totals (all agents), lengths,
    and each agent's return."""

    returns: list[float] = field(default_factory=list)
    costs: list[list[float]] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    agent_returns: list[list[float]] = field(default_factory=list)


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
        self.ep_agent_return = np.zeros((self.B, self.n_agents))
        self.episodes = Episodes()
        self.env_steps = 0
        self.traces = False  # keep each step's distribution and interventions (Rollout.dist)
        self.last: Rollout | None = None  # the latest rollout, while tracing

    def _set(self, obs, info) -> None:
        self.obs = obs
        mask = info.get("action_mask")
        self.mask = np.ones((self.B, self.n_agents, self.n_actions), bool) if mask is None else np.asarray(mask, bool)

    def observe(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(per-agent obs, critic input, masks (agents, B, actions)) of the current step."""
        per_agent, state = self.encoder(self.obs)
        return per_agent, state, torch.as_tensor(self.mask[:, :, :self.n_actions]).transpose(0, 1)

    @torch.no_grad()
    def rollout(self, actors: JointPolicy, T: int, cost_names: tuple[str, ...]) -> Rollout:
        A, B, K = self.n_agents, self.B, len(cost_names)
        buf: dict[str, list] = {k: [] for k in ("obs", "state", "masks", "actions", "logp", "rewards", "costs",
                                                 "ended", "terminated", "valid")}
        dists, intervened = [], []
        frozen = getattr(actors, "frozen", None)  # the parameters stay fixed for the whole rollout
        policy = frozen() if frozen is not None else actors
        for _ in range(T):
            obs, state, mask = self.observe()
            if getattr(self.env, "in_turn", False):
                actions, logp, mask, logps = self._sample_in_turn(policy, obs, mask)
            else:
                logps = policy.log_probs(obs, mask)
                actions = sample(logps, self.generator)
                logp = logps.gather(-1, actions.unsqueeze(-1)).squeeze(-1)
            nxt, rewards, terminated, truncated, info = self.env.step(actions.T.numpy())
            if self.traces:
                dists.append(logps)
                intervened.append(torch.as_tensor(np.asarray(info.get("intervened", np.zeros(B, bool)), bool)))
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
        if self.traces:
            out["dist"], out["intervened"] = torch.stack(dists), torch.stack(intervened)
        rollout = Rollout(**out, next_state=next_state, next_obs=next_obs)
        self.last = rollout if self.traces else None
        return rollout

    def _sample_in_turn(self, actors: JointPolicy, obs: torch.Tensor, mask: torch.Tensor):
        """Agents choose in turn under an online shield: agent k samples from its policy masked to
        the actions that stay safe beside agents 0..k-1's choices (and the rest staying), so the
        joint action is drawn from a proper distribution over safe joint actions. The masks kept
        are these conditional ones: the policy update reads each action's probability as drawn.
        Returns (actions, their log-probabilities, the masks, the distributions drawn from)."""
        A, B = self.n_agents, self.B
        actions = torch.zeros((A, B), dtype=torch.int64)
        logp = torch.zeros((A, B))
        masks = mask.clone()
        logps = torch.zeros((A, B, self.n_actions))
        for k in range(A):
            m = torch.as_tensor(self.env.conditional_mask(k, actions.T.numpy())[:, :self.n_actions])
            masks[k] = m
            lp = masked_log_probs(actors.agent_logits(k, obs[k]), m)
            logps[k] = lp
            actions[k] = sample(lp, self.generator)
            logp[k] = lp.gather(-1, actions[k].unsqueeze(-1)).squeeze(-1)
        return actions, logp, masks, logps

    def _record(self, rewards: np.ndarray, costs: np.ndarray, ended: np.ndarray, valid: np.ndarray) -> None:
        self.ep_return += np.where(valid, rewards.sum(axis=1), 0.0)
        self.ep_cost += np.where(valid[:, None], costs.sum(axis=2), 0.0)
        self.ep_len += valid
        self.ep_agent_return += np.where(valid[:, None], rewards, 0.0)
        if not ended.any():  # most steps: nothing to record or reset
            return
        for b in np.flatnonzero(ended):
            self.episodes.returns.append(float(self.ep_return[b]))
            self.episodes.costs.append([float(c) for c in self.ep_cost[b]])
            self.episodes.lengths.append(int(self.ep_len[b]))
            self.episodes.agent_returns.append([float(r) for r in self.ep_agent_return[b]])
        self.ep_return[ended], self.ep_cost[ended], self.ep_len[ended] = 0.0, 0.0, 0
        self.ep_agent_return[ended] = 0.0

    def drain(self) -> Episodes:
        out, self.episodes = self.episodes, Episodes()
        return out

    def state_dict(self) -> dict[str, Any]:
        return {"env": self.env.get_state(), "generator": self.generator.get_state(), "obs": self.obs,
                "mask": self.mask, "prev_ended": self.prev_ended, "ep_return": self.ep_return,
                "ep_cost": self.ep_cost, "ep_len": self.ep_len, "ep_agent_return": self.ep_agent_return,
                "episodes": asdict(self.episodes), "env_steps": self.env_steps}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a saved state, each value checked against this collector's own (a checkpoint is data)."""
        # a checkpoint from before per-agent returns: its running episodes' agent returns start at 0
        state = {"ep_agent_return": np.zeros_like(self.ep_agent_return), **state}
        if set(state) != set(self.state_dict()):
            raise StateError("collector", f"has fields {sorted(state)}, not {sorted(self.state_dict())}")
        for key in ("obs", "mask", "prev_ended", "ep_return", "ep_cost", "ep_len", "ep_agent_return", "env_steps"):
            check_like(state[key], getattr(self, key), f"collector.{key}")
        episodes = state["episodes"]
        if isinstance(episodes, dict) and "agent_returns" not in episodes:  # before per-agent returns
            episodes = {**episodes, "agent_returns": [[math.nan] * self.n_agents for _ in episodes.get("returns", [])]}
        if not isinstance(episodes, dict) or set(episodes) != {"returns", "costs", "lengths", "agent_returns"} \
                or not all(isinstance(v, list) for v in episodes.values()):
            raise StateError("collector.episodes", "is not lists of `returns`, `costs`, `lengths` and `agent_returns`")
        check_episodes(episodes["returns"], episodes["agent_returns"], self.n_agents, "collector.episodes",
                       costs_name="agent_returns")
        check_episodes(episodes["returns"], episodes["costs"], self.n_costs, "collector.episodes")
        if not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in episodes["lengths"]):
            raise StateError("collector.episodes.lengths", "is not a list of non-negative integers")
        check_env_state(state["env"], self.env.get_state())
        self.env.set_state(copy.deepcopy(state["env"]))
        self.generator.set_state(state["generator"])
        for key in ("obs", "mask", "prev_ended", "ep_return", "ep_cost", "ep_len", "ep_agent_return", "env_steps"):
            setattr(self, key, copy.deepcopy(state[key]))
        self.episodes = Episodes(**copy.deepcopy(episodes))


def check_episodes(returns, costs, n_costs: int, field: str, costs_name: str = "costs") -> None:
    """Saved episode records: ``returns`` numbers, ``costs`` one list of ``n_costs`` numbers each
    (``costs_name``: what the file calls them; per-agent returns are checked the same way)."""
    def number(x) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool)

    if not isinstance(returns, list) or not all(map(number, returns)):
        raise StateError(f"{field}.returns", "is not a list of numbers")
    if not isinstance(costs, list) or not all(isinstance(c, list) and len(c) == n_costs and all(map(number, c))
                                              for c in costs):
        raise StateError(f"{field}.{costs_name}", f"is not a list of {n_costs} numbers per episode")
    if len(costs) != len(returns):
        raise StateError(f"{field}.{costs_name}", f"has {len(costs)} episodes, not {len(returns)} as `returns`")


def check_env_state(saved: Any, own: Any, field: str = "collector.env") -> None:
    """A saved env state (``get_state()`` of the envs, nested for wrappers) has the fields of this
    run's env's own and each value is like its own (same dtype and shape, same kind of number or
    generator): what ``set_state`` then sets on the live env is checked, not trusted."""
    if isinstance(own, dict):
        if field == "collector.env" and isinstance(saved, list):
            raise StateError(field, "is the env state of an older scmgc (one mapping of attributes per env layer, "
                             "without the warehouse simulator's state), which cannot resume exactly; train the run "
                             "again, or resume it with the scmgc that trained it")
        if not isinstance(saved, dict) or set(saved) != set(own):
            got = sorted(saved) if isinstance(saved, dict) else type(saved).__name__
            raise StateError(field, f"has fields {got}, not this run's env's {sorted(own)}")
        for key in own:
            check_env_state(saved[key], own[key], f"{field}.{key}")
    else:
        check_like(saved, own, field)


def valid_rows(x: torch.Tensor, valid: torch.Tensor, agents: list[int] | None = None) -> torch.Tensor:
    """``x[valid]`` of ``x`` (T, B, ...), the valid steps' rows in (t, b) order; with ``agents``,
    ``x`` is (T, agents, B, ...) and row k of the result (len(agents), N, ...) is
    ``x[:, agents[k]][valid]``. The same rows as boolean indexing, by one ``index_select`` (at a
    rollout's sizes boolean indexing is 2-3x slower, and a copy is a copy: the same bits)."""
    T, B = valid.shape
    t, b = valid.nonzero(as_tuple=True)
    if agents is None:
        return x.reshape(T * B, *x.shape[2:]).index_select(0, t * B + b)
    A = x.shape[1]
    index = torch.stack([(t * A + k) * B + b for k in agents]).reshape(-1)
    return x.reshape(T * A * B, *x.shape[3:]).index_select(0, index).reshape(len(agents), len(t), *x.shape[3:])


def gae(rewards: torch.Tensor, values: torch.Tensor, next_values: torch.Tensor, r: Rollout,
        gamma: float, lam: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimates and return targets of ``rewards`` (T, B, X) with critic
    ``values`` (T, B, X) and ``next_values`` (B, X) after the last step. A step's successor value is
    the next row's (its final observation when truncated, 0 when terminated); an advantage does
    not run past the end of its episode."""
    T = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(next_values)
    # every step's factors made at once (elementwise: each step's are the values the loop made)
    discount = gamma * (~r.terminated).float().unsqueeze(-1)
    trace = gamma * lam * (~r.ended).float().unsqueeze(-1)
    valid = r.valid.float().unsqueeze(-1)
    for t in reversed(range(T)):
        succ = next_values if t == T - 1 else values[t + 1]
        delta = rewards[t] + discount[t] * succ - values[t]
        last = (delta + trace[t] * last) * valid[t]
        adv[t] = last
    return adv, adv + values
