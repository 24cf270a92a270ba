"""MAPPO-Lagrangian (Gu et al., "Multi-agent constrained policy optimisation", the safe-MARL
baseline): SCPO's rollouts, critics and multipliers, with a clipped PPO step instead of the trust
region.

Per iteration: GAE advantages of the team reward and each agent's costs (critics fitted as SCPO's,
:mod:`scmgc.train.constrained`); agents in a random order, each maximising

    E[ M min(r A_L, clip(r, 1 - eps, 1 + eps) A_L) ] + entropy_coef H,
    A_L = (A_r - sum_j lambda_j A_c^{j,i}) / (1 + sum_j lambda_j)

over ``ppo_epochs`` passes, M the product of the ratios of the agents updated before it (HAPPO's
sequential scheme, as MAPPO-L's code); then each lambda_j ascends on (J_c^j - limit_j).
"""

from __future__ import annotations

import torch

from scmgc.train.collector import Collector, Rollout
from scmgc.train.costs import CostInfo
from scmgc.train.config import MAPPOLagConfig
from scmgc.train.constrained import Advantages, ConstrainedAlgorithm, happo_factor, lagrangian
from scmgc.train.optim import adam, clip_grad_norm
from scmgc.train.policy import masked_entropy, masked_log_probs
from scmgc.train.state_codec import check_optimizer


class MAPPOLag(ConstrainedAlgorithm):
    """MAPPO-L on :class:`~scmgc.train.constrained.ConstrainedAlgorithm`, with an Adam per actor."""

    def __init__(self, cfg: MAPPOLagConfig, collector: Collector, costs: CostInfo):
        super().__init__(cfg, collector, costs)
        self.optimizers = [adam(self.actors.agent_parameters(i), lr=cfg.lr)
                           for i in range(collector.n_agents)]

    def iteration(self) -> dict[str, float]:
        r, adv, critic_loss = self.collect()
        policy_loss = self.update_actors(r, adv)
        self.lagrange.update(adv.cost_rate)
        return {"losses/policy": policy_loss, "losses/critic": critic_loss, **self.lagrange_stats()}

    def update_actors(self, r: Rollout, adv: Advantages) -> float:
        """Every agent's clipped PPO passes, in a random order; the mean policy loss."""
        cfg, gen, lam = self.cfg, self.collector.generator, self.lagrange.values
        A_r = self.team_advantage(r, adv)
        factor = torch.ones(int(r.valid.sum()))
        policy_losses = []
        for i in self.agent_order():
            s = self.agent_samples(r, adv, i)
            obs, mask, act, old = s.obs, s.mask, s.actions, s.logp
            A_L = lagrangian(A_r, s.cost_adv, lam)
            for _ in range(cfg.ppo_epochs):
                for idx in torch.randperm(len(A_L), generator=gen).chunk(max(1, cfg.minibatches)):
                    # index_select: the rows ``x[idx]`` takes, 2-3x faster
                    lp_all = masked_log_probs(self.actors.agent_logits(i, obs.index_select(0, idx)),
                                              mask.index_select(0, idx))
                    ratio = (lp_all.gather(-1, act.index_select(0, idx)).squeeze(-1) - old.index_select(0, idx)).exp()
                    a = A_L.index_select(0, idx)
                    surr = torch.min(ratio * a, ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * a)
                    entropy = masked_entropy(lp_all).mean()
                    loss = -(factor.index_select(0, idx) * surr).mean() - cfg.entropy_coef * entropy
                    self.optimizers[i].zero_grad()
                    loss.backward()
                    clip_grad_norm(self.actors.agent_parameters(i), cfg.max_grad_norm)
                    self.optimizers[i].step()
                    policy_losses.append(float(loss.detach()))
            with torch.no_grad():
                lp = masked_log_probs(self.actors.agent_logits(i, obs), mask).gather(-1, act).squeeze(-1)
                factor = happo_factor(factor, lp, old)
        return sum(policy_losses) / max(1, len(policy_losses))

    def state_dict(self) -> dict:
        return {**super().state_dict(), "optimizers": [o.state_dict() for o in self.optimizers]}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        for i, (o, s) in enumerate(zip(self.optimizers, state["optimizers"])):
            o.load_state_dict(s)
            check_optimizer(o, f"algorithm.optimizers[{i}]")
