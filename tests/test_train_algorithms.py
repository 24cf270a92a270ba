"""A smoke run of every algorithm (a few hundred env steps), shielded and not, on both envs (the
model env, and the warehouse env with its per-agent observations): the run finishes its budget,
finishes episodes, changes every agent's policy and logs finite losses."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import torch

from scmgc.train.config import resolve
from scmgc.train.trainer import Trainer, read_progress, set_threads

pytestmark = pytest.mark.learning  # twenty smoke trainings (docs/testing.md)

CORRIDOR = Path(__file__).resolve().parents[1] / "examples" / "corridor-2ag.scmg"
SMALL = {"num_envs": 8, "max_steps": 10, "steps": 400}
PER_ALGO = {
    "scpo": {"rollout_length": 25, "critic_epochs": 1},
    "mappo-lag": {"rollout_length": 25, "critic_epochs": 1, "ppo_epochs": 2},
    "seac": {}, "snac": {}, "iac": {},
    "mappo": {"rollout_length": 25, "ppo_epochs": 2}, "ippo": {"rollout_length": 25, "ppo_epochs": 2},
}

set_threads(1)


@pytest.mark.parametrize("env", ["model", "warehouse"])
@pytest.mark.parametrize("shield", [True, False], ids=["shield", "no-shield"])
@pytest.mark.parametrize("algo", list(PER_ALGO))
def test_smoke_run(algo, shield, env, tmp_path):
    cfg = resolve(algo, SMALL, PER_ALGO[algo], {"shield": shield})
    tr = Trainer.create(CORRIDOR, algo, cfg, 0, tmp_path, env)
    start = copy.deepcopy(tr.algorithm.actors)
    result = tr.train()
    assert result.env_steps >= 400 and not result.interrupted
    rows = read_progress(tr.run / "progress.csv")
    assert rows[-1]["episodes"] >= 8 * 3  # 10-step episodes
    losses = [v for k, v in rows[-1].items() if k.startswith("losses/")]
    assert losses and all(math.isfinite(v) for v in losses)
    # every agent's policy, not just some parameter: each agent's logits on fixed observations
    # (SNAC's agents share one network and differ by their one-hot index, so compare outputs)
    obs = torch.randn(16, tr.collector.encoder.obs_dim, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        unchanged = [i for i in range(start.n_agents)
                     if torch.equal(start.agent_logits(i, obs), tr.algorithm.actors.agent_logits(i, obs))]
    assert start.n_agents == 2 and not unchanged, f"{algo}: agents {unchanged} kept their initial policy"
    if shield:
        assert rows[-1]["cost/collision"] == 0.0
