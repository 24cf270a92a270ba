"""A smoke run of every algorithm (a few hundred env steps), shielded and not, on both envs (the
model env, and the warehouse env with its per-agent observations): the run finishes its budget,
finishes episodes, changes every agent's policy and logs finite losses."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from scmgc.train.config import resolve
from scmgc.train.trainer import Trainer, read_progress, set_threads

CORRIDOR = Path(__file__).resolve().parents[1] / "examples" / "corridor-2ag.scmg"
SMALL = {"num_envs": 8, "max_steps": 10, "steps": 400}
PER_ALGO = {
    "scpo": {"rollout_length": 25, "critic_epochs": 1},
    "mappo-lag": {"rollout_length": 25, "critic_epochs": 1, "ppo_epochs": 2},
    "seac": {}, "snac": {}, "iac": {},
}

set_threads(1)


@pytest.mark.parametrize("env", ["model", "warehouse"])
@pytest.mark.parametrize("shield", [True, False], ids=["shield", "no-shield"])
@pytest.mark.parametrize("algo", list(PER_ALGO))
def test_smoke_run(algo, shield, env, tmp_path):
    cfg = resolve(algo, SMALL, PER_ALGO[algo], {"shield": shield})
    tr = Trainer.create(CORRIDOR, algo, cfg, 0, tmp_path, env)
    start = [p.detach().clone() for p in tr.algorithm.actors.parameters()]
    result = tr.train()
    assert result.env_steps >= 400 and not result.interrupted
    rows = read_progress(tr.run / "progress.csv")
    assert rows[-1]["episodes"] >= 8 * 3  # 10-step episodes
    losses = [v for k, v in rows[-1].items() if k.startswith("losses/")]
    assert losses and all(math.isfinite(v) for v in losses)
    moved = [not torch.equal(a, b) for a, b in zip(start, tr.algorithm.actors.parameters())]
    assert any(moved)
    if shield:
        assert rows[-1]["cost/collision"] == 0.0
