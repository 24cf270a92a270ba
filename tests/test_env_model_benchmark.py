"""Smoke test of benchmarks/env.py: one short run prints every row, and the rows it measures
have positive rates (the figures themselves are recorded in docs/benchmarks.md, not asserted)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.benchmark  # runs benchmarks/env.py in a subprocess (docs/testing.md)

REPO = Path(__file__).resolve().parent.parent


def test_env_benchmark_runs_every_row(tmp_path):
    out = tmp_path / "env.json"
    run = subprocess.run([sys.executable, str(REPO / "benchmarks" / "env.py"), "--seconds", "0.05", "--json", str(out)],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    rows = json.loads(out.read_text())
    measured = {(r["model"], r["env"], r["copies"]) for r in rows if r["steps_s"] is not None}
    for model in ("paper-warehouse (mdp)", "paper-warehouse (csg)", "rware-tiny-2ag (csg)", "rware-small-4ag (csg)"):
        assert {(model, "model env", 1), (model, "model vector env", 256), (model, "model vector env", 1024)} <= measured
    notes = {r["note"] for r in rows}
    # Storm and rware are optional extras: measured when installed, said so when not
    assert ("paper-warehouse (mdp)", "Storm sparse simulator", 1) in measured or "stormpy not installed" in notes
    assert {("rware-tiny-2ag-v2", "rware", 1), ("rware-small-4ag-v2", "rware", 1)} <= measured \
        or "rware not installed" in notes
    assert all(r["steps_s"] > 0 for r in rows if r["steps_s"] is not None)
    assert "env-steps/s" in run.stdout.splitlines()[1]
