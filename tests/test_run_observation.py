"""A run trained on warehouse observations that have changed since (run.json's ``observation``,
scmgc/train/run_observation.py) is refused by every reader of its policy — resume, verify-policy,
simulate, sweep's resume — with the reason, and nothing in it is changed; where the change cannot
reach the run's spec (heading kinematics), the run loads as before."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.cli import main
from scmgc.diagnostics import SpecError
from scmgc.envs.warehouse.observe import OBSERVATION_VERSION
from scmgc.experiments.sweep import execute, plan
from scmgc.train import load_policy, run_folder
from scmgc.train.run_observation import CHANGES

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "examples" / "corridor-2ag.scmg"  # kinematics absolute


def files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def with_observation(run: Path, value) -> None:
    """run.json with ``observation`` set to ``value`` (None: removed, as in a run from before it was recorded)."""
    meta = json.loads((run / "run.json").read_text())
    meta.pop("observation", None)
    if value is not None:
        meta["observation"] = value
    (run / "run.json").write_text(json.dumps(meta))


@pytest.fixture
def work(tmp_path, trained_run) -> Path:
    """A copy of the trained run where a sweep of it would find it."""
    run = tmp_path / "out" / "iac" / trained_run.name
    shutil.copytree(trained_run, run)
    return run


def test_a_new_warehouse_run_records_todays_observation_version(trained_run):
    meta = json.loads((trained_run / "run.json").read_text())
    assert meta["env"] == "warehouse" and meta["observation"] == OBSERVATION_VERSION == max(CHANGES)
    assert run_folder.read_run(trained_run).observation == OBSERVATION_VERSION


@pytest.mark.parametrize("version, message", [
    (None, "observations of version 1; since version 2 a loaded robot sees its carried shelf"),
    (1, "observations of version 1; since version 2 a loaded robot sees its carried shelf"),
    (OBSERVATION_VERSION + 1, f"version {OBSERVATION_VERSION + 1}, newer than this scmgc's {OBSERVATION_VERSION}"),
])
def test_a_run_on_other_observations_is_refused_by_every_reader(work, version, message):
    with_observation(work, version)
    before = files(work)
    for args in (["train", "--resume", work], ["verify-policy", work, "--episodes", "4"],
                 ["simulate", CORRIDOR, "--policy", work, "--steps", "3"]):
        res = CliRunner().invoke(main, [str(a) for a in args])
        assert res.exit_code == 2 and message in res.output and "Traceback" not in res.output, (args, res.output)
    with pytest.raises(SpecError, match="inputs it never saw|newer than"):
        load_policy(work)
    (extend,) = plan(CORRIDOR, "iac", "0", work.parents[1], {"steps": 240})
    assert extend.folder == work
    with pytest.raises(SpecError, match="inputs it never saw|newer than"):
        execute(extend)
    assert files(work) == before


@pytest.mark.parametrize("value", ["2", 0, True, 2.0])
def test_a_bad_observation_field_is_named(work, value):
    with_observation(work, value)
    with pytest.raises(SpecError, match="field `observation` is .*, not an observation version"):
        run_folder.read_run(work)


def test_a_heading_run_from_before_the_change_still_loads(tmp_path):
    """rware's kinematics: version 2 changed nothing there, so an unversioned run's policy loads."""
    (tmp_path / "cfg.yaml").write_text("max_steps: 10\n")
    res = CliRunner().invoke(main, ["train", str(ROOT / "specs" / "rware-tiny-2ag.scmg"), "--algo", "iac",
                                    "--steps", "40", "--envs", "4", "--config", str(tmp_path / "cfg.yaml"),
                                    "--out", str(tmp_path / "runs"), "-q"])
    assert res.exit_code == 0, res.output
    (run,) = (tmp_path / "runs").iterdir()
    with_observation(run, None)
    assert load_policy(run).updates == 2
    res = CliRunner().invoke(main, ["verify-policy", str(run), "--episodes", "2"])
    assert res.exit_code == 0, res.output
