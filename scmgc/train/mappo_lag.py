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
from torch import nn

from scmgc.train.collector import Collector, CostInfo
from scmgc.train.config import MAPPOLagConfig
from scmgc.train.constrained import ConstrainedCritics, Lagrange, normalise
from scmgc.train.policy import Actors, masked_log_probs
from scmgc.train.state_codec import check_optimizer


class MAPPOLag:
    def __init__(self, cfg: MAPPOLagConfig, collector: Collector, costs: CostInfo):
        self.cfg, self.collector, self.costs = cfg, collector, costs
        c = collector
        self.actors = Actors(c.n_agents, c.encoder.obs_dim, c.n_actions, cfg.hidden)
        self.optimizers = [torch.optim.Adam(self.actors.agent_parameters(i), lr=cfg.lr) for i in range(c.n_agents)]
        self.critics = ConstrainedCritics(c.encoder.state_dim, len(costs.names), c.n_agents, cfg.hidden,
                                          cfg.critic_lr, cfg.replay_rollouts)
        self.lagrange = Lagrange(costs.limits, cfg.lagrange_lr, cfg.lagrange_init)

    def iteration(self) -> dict[str, float]:
        cfg, gen = self.cfg, self.collector.generator
        r = self.collector.rollout(self.actors, cfg.rollout_length, self.costs.names)
        adv = self.critics.advantages(r, cfg.gamma, cfg.gae_lambda, cfg.max_steps)
        critic_loss = self.critics.fit(cfg.critic_epochs, cfg.critic_minibatches, gen)
        valid, lam = r.valid, self.lagrange.values
        A_r = normalise(adv.reward, valid)[valid]
        factor = torch.ones(int(valid.sum()))
        policy_losses = []
        for i in torch.randperm(self.collector.n_agents, generator=gen).tolist():
            obs, mask = r.obs[:, i][valid], r.masks[:, i][valid]
            act, old = r.actions[:, i][valid].unsqueeze(-1), r.logp[:, i][valid]
            A_c = normalise(adv.cost[..., i], valid.unsqueeze(-1).expand_as(adv.cost[..., i]), centre=False)[valid]
            A_L = (A_r - (A_c * lam).sum(-1)) / (1 + lam.sum())
            for _ in range(cfg.ppo_epochs):
                for idx in torch.randperm(len(A_L), generator=gen).chunk(max(1, cfg.minibatches)):
                    lp_all = masked_log_probs(self.actors.agent_logits(i, obs[idx]), mask[idx])
                    ratio = (lp_all.gather(-1, act[idx]).squeeze(-1) - old[idx]).exp()
                    surr = torch.min(ratio * A_L[idx], ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * A_L[idx])
                    entropy = -(lp_all.exp() * lp_all).sum(-1).mean()
                    loss = -(factor[idx] * surr).mean() - cfg.entropy_coef * entropy
                    self.optimizers[i].zero_grad()
                    loss.backward()
                    nn.utils.clip_grad_norm_(self.actors.agent_parameters(i), cfg.max_grad_norm)
                    self.optimizers[i].step()
                    policy_losses.append(float(loss.detach()))
            with torch.no_grad():
                lp = masked_log_probs(self.actors.agent_logits(i, obs), mask).gather(-1, act).squeeze(-1)
                factor = factor * (lp - old).exp()
        self.lagrange.update(adv.cost_rate)
        stats = {"losses/policy": sum(policy_losses) / max(1, len(policy_losses)), "losses/critic": critic_loss}
        stats.update({f"lagrange/{n}": v for n, v in zip(self.costs.names, self.lagrange.values.tolist())})
        return stats

    def state_dict(self) -> dict:
        return {"actors": self.actors.state_dict(), "optimizers": [o.state_dict() for o in self.optimizers],
                "critics": self.critics.state_dict(), "lagrange": self.lagrange.values.clone()}

    def load_state_dict(self, state: dict) -> None:
        self.actors.load_state_dict(state["actors"])
        for i, (o, s) in enumerate(zip(self.optimizers, state["optimizers"])):
            o.load_state_dict(s)
            check_optimizer(o, f"algorithm.optimizers[{i}]")
        self.critics.load_state_dict(state["critics"])
        self.lagrange.values = state["lagrange"].clone()
