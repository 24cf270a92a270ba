"""`scmgc train` and its errors (scmgc/cli.py, scmgc/commands/train.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.cli import main
from scmgc.train.trainer import read_progress

CORRIDOR = str(Path(__file__).resolve().parents[1] / "examples" / "corridor-2ag.scmg")


@pytest.mark.learning
def test_train_runs_each_seed_and_reports(tmp_path):
    (tmp_path / "cfg.yaml").write_text("max_steps: 10\nsteps: 100000\n")  # the command line wins over steps
    res = CliRunner().invoke(main, ["train", CORRIDOR, "--algo", "iac", "--steps", "400", "--envs", "8",
                                    "--seeds", "0,1", "--shield", "on", "--config", str(tmp_path / "cfg.yaml"),
                                    "--out", str(tmp_path / "runs")])
    assert res.exit_code == 0, res.output
    runs = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert runs == ["corridor-2ag-iac-s0", "corridor-2ag-iac-s1"]
    assert res.output.count("mean return") == 2 and "cost collision 0 " in res.output
    assert read_progress(tmp_path / "runs" / runs[0] / "progress.csv")[-1]["env_steps"] == 400


@pytest.mark.parametrize("config, message", [
    ("steps: 100\nlr: 0.1\nlearning_rate: 1\n", "cfg.yaml:3:1: error: `train scpo` has no setting `learning_rate`"),
    ("shield: maybe\n", "cfg.yaml:1:1: error: `shield` of `train scpo` is true or false, not \"maybe\""),
])
def test_bad_config_file_is_a_diagnostic(tmp_path, config, message):
    path = tmp_path / "cfg.yaml"
    path.write_text(config)
    res = CliRunner().invoke(main, ["train", CORRIDOR, "--config", str(path), "--out", str(tmp_path)])
    assert res.exit_code == 2 and message in res.output and "Traceback" not in res.output


def test_resume_needs_a_run_folder(tmp_path):
    res = CliRunner().invoke(main, ["train", "--resume", str(tmp_path)])
    assert res.exit_code == 2 and "is not a training run" in res.output


@pytest.mark.learning
def test_verify_policy_of_a_missing_checkpoint(tmp_path):
    res = CliRunner().invoke(main, ["train", CORRIDOR, "--algo", "iac", "--steps", "80", "--envs", "8",
                                    "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    run = tmp_path / "corridor-2ag-iac-s0"
    res = CliRunner().invoke(main, ["verify-policy", str(run), "--checkpoint", "7"])
    assert res.exit_code == 2 and "has no checkpoint after update 7" in res.output and "checkpoints: 2" in res.output
