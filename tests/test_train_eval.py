"""Evaluation episodes (scmgc/train/evaluation.py): greedy and sampled, on their own env copy,
logged as ``eval/...`` columns, and leaving training exactly as it is without them."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
import torch

from scmgc.train import evaluation, trainer as T
from scmgc.train.config import resolve
from scmgc.train.run_folder import TIMING_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "examples" / "corridor-2ag.scmg"
SMALL = {"num_envs": 4, "max_steps": 10, "shield": True, "n_steps": 5, "steps": 80}  # 4 IAC updates

T.set_threads(1)


def train(tmp_path: Path, env: str, **extra) -> tuple[T.Trainer, list[dict]]:
    cfg = resolve("iac", SMALL, extra)
    tr = T.Trainer.create(CORRIDOR, "iac", cfg, 0, tmp_path, env, log_every=0)
    tr.train()
    with (tr.run / "progress.csv").open() as f:
        return tr, [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]


@pytest.mark.parametrize("env", ["model", "warehouse"])
def test_evaluation_leaves_training_as_it_is_and_logs_apart(tmp_path, env):
    plain, plain_rows = train(tmp_path / "plain", env)
    evald, rows = train(tmp_path / "eval", env, eval_every=2, eval_episodes=4)
    # training's columns and parameters are exactly those of the run without evaluations
    assert [{k: v for k, v in r.items() if not k.startswith("eval/")} for r in rows] == plain_rows
    for a, b in zip(plain.algorithm.actors.parameters(), evald.algorithm.actors.parameters()):
        assert torch.equal(a, b)
    names = evaluation.columns(evald.costs)
    assert [k for k in rows[0] if k.startswith("eval/")] == names
    # before the first evaluation: eval/updates 0 and NaN; then the latest one's, carried
    assert [r["eval/updates"] for r in rows] == ["0", "2", "2", "4"]
    assert all(math.isnan(float(rows[0][c])) for c in names[1:])
    assert rows[1] == {**rows[1], **{c: rows[2][c] for c in names}}
    for r in rows[1:]:
        assert float(r["eval/length_greedy"]) == float(r["eval/length_sampled"]) == 10.0  # no early end
        assert float(r["eval/cost/collision_greedy"]) == float(r["eval/cost/collision_sampled"]) == 0.0  # shielded
    # an evaluation is a function of the policy: the same numbers again
    again = evaluation.Evaluator(CORRIDOR, env, evald.cfg, evald.game, evald.costs, 0).evaluate(evald.algorithm.actors, 4)
    assert {k: str(v) if k != "eval/updates" else str(v) for k, v in again.items()} == {c: rows[3][c] for c in names}


def test_greedy_picks_the_most_likely_allowed_action():
    class Fixed:
        n_actions = 3

        def log_probs(self, obs, mask):
            return torch.log(torch.tensor([[0.2, 0.5, 0.3], [0.6, 0.1, 0.3]]))
    logp = evaluation.Greedy(Fixed()).log_probs(None, None)
    assert logp.argmax(-1).tolist() == [1, 0] and torch.isinf(logp).sum() == 4
