"""``scmgc report`` warns when the runs it sets side by side differ in a setting that changes what
a return or a cost is (env, episode length, cost limits), on hand-made run folders (no training)."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.cli import main
from scmgc.train import run_folder

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "examples" / "corridor-2ag.scmg"


def make_run(root: Path, algo: str, seed: int, env: str = "model", **config) -> Path:
    folder = root / f"{algo}-s{seed}"
    folder.mkdir(parents=True)
    run_folder.write_run(folder, str(CORRIDOR), algo, env, seed, config)
    for k in (1, 2):
        run_folder.append_progress(folder, {"updates": k, "env_steps": 100 * k, "episodes": k,
                                            "mean_return": float(k + seed), "cost/collision": 0.0})
    return folder


# (the runs as (algo, seed, env, config), the warning lines wanted on stderr; none: no warning)
CASES = {
    "alike": ([("scpo", 0, "model", {}), ("seac", 0, "model", {})], []),
    "episode length": ([("scpo", 0, "model", {"max_steps": 100}), ("seac", 0, "model", {"max_steps": 500}),
                        ("seac", 1, "model", {"max_steps": 500})],
                       ["max_steps differs: 100 (scpo s0), 500 (seac s0, seac s1)"]),
    "env and cost limit": ([("iac", 0, "model", {"cost_limit": {"collision": 0.1}}), ("iac", 1, "warehouse", {})],
                           ["env differs: model (iac s0), warehouse (iac s1)",
                            "cost_limit differs: {'collision': 0.1} (iac s0), the spec's (iac s1)"]),
}


@pytest.mark.parametrize("runs, want", CASES.values(), ids=CASES)
def test_report_warns_of_settings_the_runs_differ_in(tmp_path, runs, want):
    for algo, seed, env, config in runs:
        make_run(tmp_path / "runs", algo, seed, env, **config)
    res = CliRunner().invoke(main, ["report", str(tmp_path / "runs"), "-o", str(tmp_path / "report")])
    assert res.exit_code == 0, res.output
    warnings = [line.removeprefix("warning: the runs are not comparable as they stand: ")
                for line in res.stderr.splitlines() if line.startswith("warning:")]
    assert warnings == want
    report = (tmp_path / "report" / "report.md").read_text()
    assert ("**Warning: the runs differ" in report) == bool(want)
    quiet = CliRunner().invoke(main, ["report", str(tmp_path / "runs"), "-o", str(tmp_path / "r2"), "-q"])
    assert quiet.exit_code == 0 and quiet.stderr == ""
