"""What SCPO and MAPPO-Lagrangian share: centralised reward and cost critics fitted on a replay of
recent rollouts, GAE advantages, per-cost episode-cost estimates, and the Lagrange multipliers.

The reward is the team's (the sum of the agents' rewards: the agents cooperate, as in HAPPO and
MACPO); costs stay per agent (C^i_j of the paper's eq. 2), one critic output per (cost, agent).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import torch

from scmgc.train.collector import Rollout, gae
from scmgc.train.policy import Critic
from scmgc.train.state_codec import StateError, check_optimizer


@dataclass(frozen=True, eq=False)
class Advantages:
    """Per step: ``reward`` (T, B) team advantage, ``cost`` (T, B, costs, agents); ``cost_rate``
    (costs, agents): each agent's estimated episode cost."""

    reward: torch.Tensor
    cost: torch.Tensor
    cost_rate: torch.Tensor


class ConstrainedCritics:
    """A reward critic (1 output) and a cost critic (costs x agents outputs), with their replay."""

    def __init__(self, state_dim: int, n_costs: int, n_agents: int, hidden: int, lr: float, replay: int):
        self.K, self.A, self.state_dim = n_costs, n_agents, state_dim
        self.reward = Critic(state_dim, 1, hidden)
        self.cost = Critic(state_dim, max(1, n_costs * n_agents), hidden)
        self.optimizer = torch.optim.Adam([*self.reward.parameters(), *self.cost.parameters()], lr=lr)
        self.replay: deque = deque(maxlen=max(1, replay))

    @torch.no_grad()
    def advantages(self, r: Rollout, gamma: float, lam: float, max_steps: int) -> Advantages:
        """GAE advantages of the rollout; stores its states and return targets in the replay."""
        T, B = r.valid.shape
        team = r.rewards.sum(dim=2, keepdim=True)
        adv_r, ret_r = gae(team, self.reward(r.state), self.reward(r.next_state), r, gamma, lam)
        costs = r.costs.reshape(T, B, -1)
        if self.K:
            adv_c, ret_c = gae(costs, self.cost(r.state), self.cost(r.next_state), r, gamma, lam)
        else:
            adv_c, ret_c = torch.zeros(T, B, 0), torch.zeros(T, B, 0)
        self.replay.append((r.state.reshape(T * B, -1), ret_r.reshape(T * B, 1), ret_c.reshape(T * B, -1),
                            r.valid.reshape(T * B)))
        valid = r.valid.float().unsqueeze(-1)
        # per-step cost rate times the episode length: an agent's episode cost, also mid-episode
        rate = (costs * valid).sum(dim=(0, 1)) / valid.sum().clamp(min=1.0) * max_steps
        return Advantages(adv_r.squeeze(-1), adv_c.reshape(T, B, self.K, self.A), rate.reshape(self.K, self.A))

    def fit(self, epochs: int, minibatches: int, generator: torch.Generator) -> float:
        """Fit both critics on the replayed rollouts (Algorithm 1, lines 6-7); the mean loss."""
        state, ret_r, ret_c, valid = (torch.cat(x) for x in zip(*self.replay))
        keep = valid.nonzero().squeeze(-1)
        losses = []
        for _ in range(epochs):
            order = keep[torch.randperm(len(keep), generator=generator)]
            for idx in order.chunk(max(1, minibatches)):
                loss = (self.reward(state[idx]) - ret_r[idx]).pow(2).mean()
                if self.K:
                    loss = loss + (self.cost(state[idx]) - ret_c[idx]).pow(2).mean()
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                losses.append(float(loss.detach()))
        return sum(losses) / max(1, len(losses))

    def state_dict(self) -> dict:
        return {"reward": self.reward.state_dict(), "cost": self.cost.state_dict(),
                "optimizer": self.optimizer.state_dict(), "replay": list(self.replay)}

    def load_state_dict(self, state: dict) -> None:
        self.reward.load_state_dict(state["reward"])
        self.cost.load_state_dict(state["cost"])
        self.optimizer.load_state_dict(state["optimizer"])
        check_optimizer(self.optimizer, "algorithm.critics.optimizer")
        self._check_replay(state["replay"])
        self.replay.clear()
        self.replay.extend(tuple(entry) for entry in state["replay"])

    def _check_replay(self, replay) -> None:
        """Saved replay entries as :meth:`advantages` stores them: (states (N, D), reward targets
        (N, 1), cost targets (N, costs x agents), valid (N,) booleans), at most the buffer's length."""
        field = "algorithm.critics.replay"
        if not isinstance(replay, (list, tuple)) or len(replay) > self.replay.maxlen:
            raise StateError(field, f"is not a list of at most {self.replay.maxlen} rollouts")
        for i, entry in enumerate(replay):
            if not (isinstance(entry, (list, tuple)) and len(entry) == 4 and all(isinstance(t, torch.Tensor) for t in entry)):
                raise StateError(f"{field}[{i}]", "is not 4 tensors (states, reward targets, cost targets, valid)")
            state, ret_r, ret_c, valid = entry
            n = state.shape[0] if state.dim() == 2 else -1
            shapes_ok = (state.dim() == 2 and state.shape[1] == self.state_dim and ret_r.shape == (n, 1)
                         and ret_c.dim() == 2 and ret_c.shape[0] == n and ret_c.shape[1] == self.K * self.A
                         and valid.shape == (n,) and valid.dtype == torch.bool)
            if not shapes_ok or not all(t.is_floating_point() for t in (state, ret_r, ret_c)):
                raise StateError(f"{field}[{i}]", f"has shapes {[tuple(t.shape) for t in entry]}, not "
                                 f"[(N, {self.state_dim}), (N, 1), (N, {self.K * self.A}), (N,)] of floats and booleans")


class Lagrange:
    """One multiplier per cost, lambda_j >= 0, ascending on (episode cost - limit) (MAPPO-L's rule)."""

    def __init__(self, limits: tuple[float, ...], lr: float, init: float):
        self.limits = torch.tensor(limits, dtype=torch.float32)
        self.values = torch.full((len(limits),), float(init))
        self.lr = lr

    def update(self, cost_rate: torch.Tensor) -> None:
        """``cost_rate`` (costs, agents): the agents' episode costs; the mean over agents drives it."""
        if len(self.limits):
            self.values = (self.values + self.lr * (cost_rate.mean(dim=1) - self.limits)).clamp(min=0.0)


def normalise(x: torch.Tensor, valid: torch.Tensor, centre: bool = True) -> torch.Tensor:
    """``x`` scaled to unit standard deviation over the valid steps (and centred, for rewards)."""
    v = x[valid]
    if v.numel() < 2:
        return x
    mean = v.mean() if centre else 0.0
    return (x - mean) / (v.std() + 1e-8)

