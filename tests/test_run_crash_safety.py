"""No lost runs (scmgc/train/run_folder.py, docs/training.md): the latest checkpoint is found
without its marker, a torn progress row is tolerated, read-only commands leave a run
byte-identical (only resume drops the rows after its checkpoint), sweep resumes (never deletes) a
run with a complete checkpoint, and `scmgc train` killed with SIGKILL at random moments resumes
every time (benchmarks/kill_resume.py, whose 50-kill run is in docs/benchmarks.md)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.cli import main
from scmgc.experiments.sweep import execute, plan
from scmgc.train import run_folder
from scmgc.train import trainer as T

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "examples" / "corridor-2ag.scmg"
HEADER = b"updates,env_steps,episodes,mean_return,cost/collision,sps\r\n"


def progress(*updates: int) -> bytes:
    """progress.csv's bytes with a row per update (as csv writes them: CRLF line ends)."""
    return HEADER + b"".join(f"{u},{40 * u},{u},0.5,0,900.5\r\n".encode() for u in updates)


@pytest.fixture
def run(tmp_path, trained_run) -> Path:
    """A copy of the trained run (checkpoints 1-3) where sweep expects it, under tmp_path/out."""
    folder = tmp_path / "out" / "iac" / trained_run.name
    shutil.copytree(trained_run, folder)
    return folder


def files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("marker", [None, "", "update_1.pt", "update_9.pt", "garbage\x00\xff", "update_3.pt"])
def test_the_latest_checkpoint_is_found_whatever_the_marker_says(run, marker):
    latest = run / "checkpoints" / "latest"
    if marker is None:
        latest.unlink()
    else:
        latest.write_bytes(marker.encode("utf-8", "surrogateescape") + b"\n")
    assert run_folder.latest(run) == 3
    assert T.Trainer.resume(run).updates == 3


def test_read_only_commands_leave_the_run_byte_identical(run, tmp_path):
    """The issue's case: simulate truncated a policy run's 8 rows to 2 and rewrote its line ends."""
    (run / "progress.csv").write_bytes(progress(*range(1, 9)))
    (run / "checkpoints" / ".update_4.pt.999.tmp").write_bytes(b"half a checkpoint")  # a killed write
    before = files(run)
    for args in (["simulate", CORRIDOR, "--policy", run, "--steps", "3"],
                 ["simulate", CORRIDOR, "--policy", run, "--env", "warehouse"],  # refused: trained on model
                 ["report", run, "-o", tmp_path / "report"],
                 ["verify-policy", run, "--episodes", "8"]):
        res = CliRunner().invoke(main, [str(a) for a in args])
        assert res.exit_code in (0, 2) and "Traceback" not in res.output, res.output
        after = files(run)
        new = set(after) - set(before)
        assert new <= {"verify/update_3.json", "verify.log"}, new  # verify-policy's own report
        assert {k: after[k] for k in before} == before, args


def test_resume_drops_the_rows_after_its_checkpoint_and_a_torn_row_only(run):
    (run / "progress.csv").write_bytes(progress(1, 2, 3, 4, 5) + b"6,240,6,0.")  # killed mid-append
    (run / "checkpoints" / ".update_4.pt.999.tmp").write_bytes(b"half a checkpoint")
    assert [r["updates"] for r in run_folder.read_progress(run)] == [1, 2, 3, 4, 5]
    T.Trainer.resume(run)
    assert (run / "progress.csv").read_bytes() == progress(1, 2, 3)  # CRLF kept, byte for byte
    assert not list((run / "checkpoints").glob("*.tmp"))


def test_a_torn_header_is_an_empty_progress_file(run, tmp_path):
    (run / "progress.csv").write_bytes(b"updates,env_st")
    assert run_folder.read_progress(run) == []


def test_sweep_resumes_a_run_whose_marker_is_missing(run, tmp_path):
    """A kill between a checkpoint's rename and the marker's: the run is resumed, not retrained."""
    (run / "checkpoints" / "latest").unlink()
    (run / "summary.json").unlink()
    first = (run / "checkpoints" / "update_1.pt").read_bytes()
    (spec,) = plan(CORRIDOR, "iac", "0", tmp_path / "out", {"steps": 240})
    assert spec.folder == run
    result = execute(spec)
    assert result["status"] == "resumed" and result["env_steps"] == 240
    assert [r["env_steps"] for r in run_folder.read_progress(run)] == [120, 240]  # the first row kept
    assert (run / "checkpoints" / "update_1.pt").read_bytes() == first
    assert run_folder.checkpoints(run) == [1, 2, 3, 4, 5, 6]
    assert run_folder.read_run(run).resolved().steps == 240


def test_files_are_replaced_whole(tmp_path):
    path = tmp_path / "summary.json"
    path.write_text("old")
    run_folder.write_summary(tmp_path, {"updates": 1, "env_steps": 40, "mean_return": 0.5, "mean_costs": {},
                                        "steps_per_second": 1.0, "interrupted": False})
    assert run_folder.read_summary(tmp_path)["env_steps"] == 40
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]  # no temporary file left


@pytest.mark.slow
def test_killed_runs_resume_every_time(tmp_path):
    """Three SIGKILLs at random moments and a SIGTERM, each followed by a resume
    (benchmarks/kill_resume.py; docs/benchmarks.md has its 50-kill run)."""
    out = tmp_path / "kill.json"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "kill_resume.py"), "--kills", "3",
                           "--seed", "7", "--json", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = json.loads(out.read_text())
    assert result["ok"] and not result["failures"] and len(result["cycles"]) == 4
    for c in result["cycles"]:
        assert c["latest_after_kill"] is not None and c["rows_before_kill"] - c["latest_after_kill"] <= result["every"]
        assert c["latest_after_kill"] >= c["resumed_from"]
    assert result["cycles"][-1]["status"] == 130 and result["updates"] > 0
