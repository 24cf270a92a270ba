"""Smoke test of benchmarks/verify.py: its quick subset runs, prints the expected columns, and the
embedded engine and Storm build the same mdp state space and the same values. The runs leave
PRISM-games out (``--no-prism-games``): no test reads its figures, and its JVM costs seconds of
CPU per run (tests/test_engines.py checks PRISM-games' values)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.benchmark  # runs benchmarks/*.py --quick in subprocesses (docs/testing.md)

REPO = Path(__file__).resolve().parent.parent
SCRIPT = REPO / "benchmarks" / "verify.py"
COLUMNS = ("model", "type", "states", "transitions", "embedded_s", "explore_s", "prism_games_s", "storm_s",
           "pg/emb", "emb/storm", "storm_size", "values", "rss_mb")
#: The quick subset's state counts, worked out by hand. Every step changes each robot's
#: x + y + shelf by exactly one, so the robots' parities flip together and the parity of each robot
#: relative to robot 1 never changes; every other combination (collisions included: robots may
#: step into one free cell at once) is reachable. 2 robots on 5x4 with 0..2 shelves: (5*4*3)^2 / 2
#: = 1800; 3 robots on 3x2 with 0..1 shelves: (3*2*2)^3 / 4 = 432. (The paper's 11x10 model:
#: (11*10*3)^2 / 2 = 54,450.)
EXPECTED = {("grid-2r-5x4-s2", "csg"): 1800, ("grid-2r-5x4-s2", "mdp"): 1800, ("grid-3r-3x2-s1", "mdp"): 432}


@pytest.fixture(scope="session")
def quick(shared_script_run) -> tuple[str, dict]:
    """One ``verify.py --quick`` run for every test below, whichever xdist worker runs them."""
    pytest.importorskip("stormpy")
    stdout, folder = shared_script_run("verify-quick", [str(SCRIPT), "--quick", "--no-prism-games", "--json",
                                                        "{out}/quick.json"], timeout_s=120)
    return stdout, json.loads((folder / "quick.json").read_text())


def test_prints_every_column(quick: tuple[str, dict]) -> None:
    stdout, _ = quick
    header = next(line for line in stdout.splitlines() if line.startswith("model"))
    assert tuple(header.split()) == COLUMNS


def test_measures_every_quick_model(quick: tuple[str, dict]) -> None:
    _, data = quick
    states = {(r["model"], r["model_type"]): r["embedded"]["states"] for r in data["rows"]}
    assert states == EXPECTED
    for row in data["rows"]:
        assert row["embedded"]["problem"] is None
        assert 0 < row["embedded"]["explore_s"] and 0 < row["embedded"]["time_s"]


def test_embedded_and_storm_agree_on_the_mdp_target(quick: tuple[str, dict]) -> None:
    _, data = quick
    mdp_rows = [r for r in data["rows"] if r["model_type"] == "mdp"]
    assert len(mdp_rows) == 2
    for row in mdp_rows:
        embedded, storm = row["embedded"], row["external"]
        assert storm["engine"] == "storm" and storm["problem"] is None
        assert (embedded["states"], embedded["transitions"], embedded["choices"]) == \
            (storm["states"], storm["transitions"], storm["choices"])
        assert embedded["values"] == pytest.approx(storm["values"], rel=1e-6)
        assert row["cells"]["storm_size"] == "same" and row["cells"]["values"] == "agree"


def test_prism_games_column_and_verdicts(quick: tuple[str, dict]) -> None:
    stdout, data = quick
    csg = next(r for r in data["rows"] if r["model_type"] == "csg")
    from scmgc.engines import find_prism_games

    # not found, else left out by --no-prism-games (never measured, never a failure)
    found = find_prism_games() is not None
    assert (csg["cells"]["prism_games_s"], csg["external"]["problem"]) == \
        (("skipped", "skipped: --no-prism-games") if found else ("not found", "not found"))
    assert [line.split(" (")[0] for line in data["verdicts"][:2]] == ["target 1", "target 2"]
    assert all(line in stdout for line in data["verdicts"])


def test_zero_sum_family_quick(tmp_path: Path) -> None:
    """``--zero-sum --quick``: the 4x4 grid crossing's six split-coalition properties, with values
    that hold by hand (a's time to its goal is 3 / 0.8) and by duality (G = 1 - F of the other side)."""
    out = tmp_path / "zero_sum.json"
    run = subprocess.run([sys.executable, str(SCRIPT), "--zero-sum", "--quick", "--no-prism-games", "--json", str(out)],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    rows = {r["kind"]: r for r in json.loads(out.read_text())}
    assert {r["prism_games_s"] for r in rows.values()} == {"skipped"}
    assert {r["states"] for r in rows.values()} == {256}
    assert rows["reward F"]["value"] == pytest.approx(3 / 0.8, rel=1e-6)
    assert rows["safety (G, dual)"]["value"] == pytest.approx(1 - rows["reach"]["value"], abs=1e-6)
    assert 0 < rows["bounded"]["value"] < rows["until"]["value"] < 1


def test_memory_quick_measures_both_engines_on_the_same_model(tmp_path: Path) -> None:
    """``--memory --quick``: one member (1,800 states), both engines, the same transitions; the
    embedded arrays within Storm's sparse layout per transition."""
    pytest.importorskip("stormpy")
    out = tmp_path / "memory.json"
    run = subprocess.run([sys.executable, str(SCRIPT), "--memory", "--quick", "--json", str(out)], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "BUG" not in run.stdout
    rows = {r["engine"]: r for r in json.loads(out.read_text())}
    assert rows["embedded"]["states"] == rows["storm"]["states"] == 1800
    assert rows["embedded"]["transitions"] == rows["storm"]["transitions"] > 0
    assert rows["embedded"]["model_b_per_t"] <= rows["storm"]["model_b_per_t"]


REAL_LOGS = REPO.parent / "shared" / "reference" / "prism-games-logs"


@pytest.mark.usefixtures("shared_reference")
def test_zero_sum_reads_prism_games_own_times_from_its_real_log(capsys) -> None:
    """``--zero-sum`` puts PRISM-games' own "Time for model checking" of each property beside the
    embedded time: here read from real PRISM-games 3.2.5 output (the paper's csg, 4 properties)."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    import csg_zero_sum

    from scmgc.engines import parse_prism_games_output

    result = parse_prism_games_output((REAL_LOGS / "paper_listing.log").read_text(encoding="utf-8"))
    times = csg_zero_sum.times_by_kind(result, ["P1", "P2", "P3", "S1"])
    assert times == {"build": 28.018, "P1": 133.427, "P2": 46.8, "P3": 30.661, "S1": 82.722}
    row = {"model": "paper-listing", "states": 54450, "transitions": 1317452, "explore_s": 0.5, "kind": "P1",
           "property": "P1", "embedded_s": 0.5, "value": 1.0, "unsupported": None, "prism_games_s": times["P1"]}
    csg_zero_sum.print_row(row)
    printed = capsys.readouterr().out.split()
    assert "133.43" in printed and "266.9x" in printed  # PRISM-games' seconds, then its time / ours


UNDEFINE = [
    # PRISM-games refuses `-const N=4` for a constant the model defines: the copy it gets has none
    ("const int N = 4;\nformula atA = xa = N-1;", "N", "const int N;\nformula atA = xa = N-1;"),
    ("const double slip=0.2;\nconst int N = 4;", "slip", "const double slip;\nconst int N = 4;"),
    ("  const N = 4 ;", "N", "  const N;"),
    ("const int NN = 4;", "N", None),  # another name: not the constant
    ("const int N;", "N", None),  # undefined already
]


@pytest.mark.parametrize("model, name, expected", UNDEFINE)
def test_zero_sum_gives_prism_games_the_model_with_n_undefined(model: str, name: str, expected: str | None) -> None:
    sys.path.insert(0, str(REPO / "benchmarks"))
    import csg_zero_sum

    if expected is None:
        with pytest.raises(ValueError, match=f"constant {name} 0 times"):
            csg_zero_sum.undefine_constant(model, name)
    else:
        assert csg_zero_sum.undefine_constant(model, name) == expected


def test_zero_sum_model_copy_differs_from_the_fixture_in_n_alone() -> None:
    sys.path.insert(0, str(REPO / "benchmarks"))
    import csg_zero_sum

    lines = csg_zero_sum.MODEL.read_text(encoding="utf-8").splitlines()
    copy = csg_zero_sum.undefine_constant("\n".join(lines), "N").splitlines()
    assert [(a, b) for a, b in zip(lines, copy) if a != b] == [("const int N = 4;", "const int N;")]
    assert len(copy) == len(lines)


def test_refine_benchmark_quick_run_refines_and_rechecks(tmp_path: Path) -> None:
    """benchmarks/refine.py --quick: the two-robot spec refines in two rounds (522 -> 862 -> 824
    states, 20 + 4 rules) and its refined spec, checked again, is safe with P1 kept."""
    out = tmp_path / "refine.json"
    run = subprocess.run([sys.executable, str(REPO / "benchmarks" / "refine.py"), "--quick", "--json", str(out)],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    (row,) = json.loads(out.read_text())
    assert row["ok"] and row["recheck_agrees"]
    assert [(it["states"], it["rules"]) for it in row["iterations"]] == [(522, 20), (862, 4), (824, 0)]
    assert {n: (v["value"], v["holds"]) for n, v in row["recheck"].items()} == {"P1": (1.0, True), "S1": (0.0, True)}
    assert "two-robots-5x3.scmg: ok" in run.stdout
