"""Portable, self-describing runs (scmgc/train/run_spec.py, run_folder.py; docs/training.md): run.json
records the spec by absolute path, a copy of it and its includes with their sha256, the versions and
the command line; a run is read from anywhere, with the original spec or, when that is gone or
changed, the run's copy (and says which); `--resume RUN --steps N` raises the budget; counts such as
`4e1` are accepted on the command line and in config files, whole values only."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

import scmgc
from scmgc.cli import main
from scmgc.train import run_folder

ROOT = Path(__file__).resolve().parents[1]
TRAIN = ["--algo", "iac", "--steps", "4e1", "--envs", "8", "--config", "small.yaml", "--out", "runs"]


def invoke(*args) -> tuple[int, str]:
    res = CliRunner().invoke(main, [str(a) for a in args])
    return res.exit_code, res.output


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """A run trained from a spec folder with an include (examples/forbid-zones.scmg), the spec given
    relative to the folder training ran in. Copy it (with its spec folder) before changing it."""
    work = tmp_path_factory.mktemp("portable") / "specs"
    (work / "parts").mkdir(parents=True)
    shutil.copy(ROOT / "examples" / "forbid-zones.scmg", work)
    shutil.copy(ROOT / "examples" / "parts" / "forbid-zones-common.scmg", work / "parts")
    (work / "small.yaml").write_text("max_steps: 10\ncheckpoint_every: 1\n")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(work)
        mp.setattr("sys.argv", ["/usr/local/bin/scmgc", "train", "forbid-zones.scmg", *TRAIN])  # as a shell runs it
        code, out = invoke("train", "forbid-zones.scmg", *TRAIN)
    assert code == 0, out
    return work


@pytest.fixture
def moved(tmp_path, trained, monkeypatch) -> tuple[Path, Path]:
    """(the spec folder, its run), copied, the run's spec the copied folder's; the working
    directory somewhere else."""
    work = tmp_path / "specs"
    shutil.copytree(trained, work)
    run = work / "runs" / "forbid-zones-iac-s0"
    data = json.loads((run / "run.json").read_text())
    data["spec"] = str(work / "forbid-zones.scmg")
    (run / "run.json").write_text(json.dumps(data))
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    return work, run


def test_run_json_describes_the_run(trained):
    run = trained / "runs" / "forbid-zones-iac-s0"
    data = json.loads((run / "run.json").read_text())
    assert data["spec"] == str((trained / "forbid-zones.scmg").resolve())
    assert [f["path"] for f in data["spec_files"]] == ["spec/forbid-zones.scmg", "spec/parts/forbid-zones-common.scmg"]
    for entry, original in zip(data["spec_files"], ["forbid-zones.scmg", "parts/forbid-zones-common.scmg"]):
        copy = (run / entry["path"]).read_bytes()
        assert copy == (trained / original).read_bytes()
        assert entry["sha256"] == hashlib.sha256(copy).hexdigest()
    assert data["versions"] == {"scmgc": scmgc.__version__, "torch": torch.__version__, "numpy": np.__version__,
                                "python": data["versions"]["python"]}
    assert data["command"] == ["scmgc", "train", "forbid-zones.scmg", *TRAIN]
    assert data["config"]["steps"] == 40


@pytest.mark.parametrize("change, used", [
    (None, "spec: {work}/forbid-zones.scmg\n"),
    ("delete", "(the run's copy: `{work}/forbid-zones.scmg` does not exist here)"),
    ("edit-include", "(the run's copy: `{work}/forbid-zones.scmg` or a file it includes has changed since training)"),
])
def test_verify_policy_from_another_folder(moved, change, used):
    work, run = moved
    if change == "delete":
        (work / "forbid-zones.scmg").unlink()
    elif change == "edit-include":
        with (work / "parts" / "forbid-zones-common.scmg").open("a") as f:
            f.write("// edited after training\n")
    code, out = invoke("verify-policy", run, "--episodes", "4")
    assert code == 0, out
    assert used.format(work=work) in out and "policy after update 1" in out
    if change:
        assert f"spec: {run}/spec/forbid-zones.scmg" in out


def test_a_changed_copy_is_refused(moved):
    work, run = moved
    (work / "forbid-zones.scmg").unlink()
    with (run / "spec" / "parts" / "forbid-zones-common.scmg").open("a") as f:
        f.write("// tampered\n")
    code, out = invoke("verify-policy", run, "--episodes", "4")
    assert code == 2 and "forbid-zones-common.scmg` does not have the sha256 that" in out, out
    assert len(out.strip().splitlines()) == 2  # the error and its hint


def test_an_old_run_json_without_the_new_fields_still_reads(moved):
    work, run = moved
    data = json.loads((run / "run.json").read_text())
    for key in ("spec_files", "versions", "command"):
        del data[key]
    (run / "run.json").write_text(json.dumps(data))
    meta = run_folder.read_run(run)
    assert meta.spec_files == () and meta.versions == {} and meta.command == ()
    code, out = invoke("verify-policy", run, "--episodes", "4")
    assert code == 0 and f"spec: {work}/forbid-zones.scmg" in out, out


@pytest.mark.parametrize("field, value, message", [
    ("spec_files", "spec/x", "field `spec_files` is 'spec/x', not a list of 1 to 1000 files"),
    ("spec_files", [{"path": "spec/../../../etc/passwd", "sha256": "0" * 64}], "field `spec_files[0].path`"),
    ("spec_files", [{"path": "/etc/passwd", "sha256": "0" * 64}], "not a file under the run's spec/"),
    ("spec_files", [{"path": "spec/a.scmg", "sha256": "XYZ"}], "field `spec_files[0].sha256` is 'XYZ', not 64"),
    ("spec_files", [{"path": "spec/a.scmg"}], "field `spec_files[0]` is {'path': 'spec/a.scmg'}, not a `path`"),
    ("versions", ["1.0"], "field `versions` is ['1.0'], not a mapping of package names"),
    ("versions", {"torch": 2}, "field `versions`"),
    ("command", "scmgc train", "field `command` is 'scmgc train', not the command line as a list of strings"),
    ("command", [1, 2], "field `command`"),
])
def test_hostile_new_fields_are_one_line_errors(moved, field, value, message):
    work, run = moved
    data = json.loads((run / "run.json").read_text())
    data[field] = value
    (run / "run.json").write_text(json.dumps(data))
    for args in (["verify-policy", run, "--episodes", "4"], ["train", "--resume", run, "--steps", "80"]):
        code, out = invoke(*args)
        assert code == 2 and message in out and "run.json" in out, (args, out)


def test_a_symlinked_copy_is_not_read(moved, tmp_path):
    work, run = moved
    (work / "forbid-zones.scmg").unlink()
    outside = tmp_path / "outside.scmg"
    shutil.move(run / "spec" / "forbid-zones.scmg", outside)
    (run / "spec" / "forbid-zones.scmg").symlink_to(outside)
    code, out = invoke("verify-policy", run, "--episodes", "4")
    assert code == 2 and "its copy" in out and "is missing" in out, out


def test_resume_with_steps_raises_the_budget(moved):
    work, run = moved
    code, out = invoke("train", "--resume", run, "--steps", "8e1")
    assert code == 0 and f"{run}: 80 steps" in out, out
    assert json.loads((run / "run.json").read_text())["config"]["steps"] == 80
    assert json.loads((run / "run.json").read_text())["spec_files"]  # kept when the budget is rewritten
    assert [r["env_steps"] for r in run_folder.read_progress(run)][-1] == 80


@pytest.mark.parametrize("args, message", [
    (["--steps", "20"], "--steps 20 is less than run `{run}`'s budget of 40 env steps"),
    (["--steps", "80", "--envs", "4"], "--envs cannot be given with it"),
    (["--seeds", "1"], "--seeds cannot be given with it"),
    (["--env", "model"], "--env cannot be given with it"),
])
def test_resume_refuses_what_would_make_another_run(moved, args, message):
    work, run = moved
    code, out = invoke("train", "--resume", run, *args)
    assert code == 2 and message.format(run=run) in out, out


@pytest.mark.parametrize("args, message", [
    (["train", "SPEC", "--steps", "5.5"], "Invalid value for '--steps': `5.5` is not a whole number"),
    (["train", "SPEC", "--envs", "1e-3"], "Invalid value for '--envs': `1e-3` is not a whole number"),
    (["train", "SPEC", "--steps", "lots"], "Invalid value for '--steps': `lots` is not a number"),
    (["sweep", "SPEC", "--steps", "2.5"], "Invalid value for '--steps': `2.5` is not a whole number"),
    (["simulate", "SPEC", "--steps", "1e99"], "Invalid value for '--steps': `1e99` is more than"),
    (["verify-policy", ".", "--episodes", "2.5e0"], "Invalid value for '--episodes': `2.5e0` is not a whole"),
])
def test_counts_that_are_not_whole_are_refused(args, message):
    code, out = invoke(*[ROOT / "examples" / "corridor-2ag.scmg" if a == "SPEC" else a for a in args])
    assert code == 2 and message in out, out


@pytest.mark.parametrize("text, steps", [("steps: 4e1\n", 40), ("steps: 0.8e2\n", 80), ("steps: 1_20\n", 120),
                                         ("steps: 5.5e1\n", 55)])
def test_counts_in_config_files(tmp_path, text, steps):
    from scmgc.train.resolve import resolve_config

    (tmp_path / "c.yaml").write_text(text)
    cfg = resolve_config(ROOT / "examples" / "corridor-2ag.scmg", "iac", tmp_path / "c.yaml", {}, "model")
    assert cfg.steps == steps


@pytest.mark.parametrize("text, message", [
    ("steps: 4.5e0\n", "`steps` of `train iac` is an integer, not \"4.5e0\""),
    ("num_envs: 1e-3\n", "`num_envs` of `train iac` is an integer, not \"1e-3\""),
])
def test_counts_in_config_files_that_are_not_whole(tmp_path, text, message):
    (tmp_path / "c.yaml").write_text(text)
    code, out = invoke("train", ROOT / "examples" / "corridor-2ag.scmg", "--algo", "iac", "--config", tmp_path / "c.yaml")
    assert code == 2 and message in out and "is not a whole number" in out and "c.yaml:1" in out, out
