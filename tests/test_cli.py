"""The `scmgc` command line end to end: files written, exit codes, rendered diagnostics."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.cli import main

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"
REFERENCE = ROOT.parent / "shared" / "reference" / "prism-games-tests"

SMALL_SPEC = """\
scmg tiny_counter
targets csg
player p1 m1 endplayer
module m1
  x : [0..2] init 0;
  [inc] x < 2 -> 0.5 : (x' = x + 1) + 0.5 : true;
  [stay] true -> true;
endmodule
label "top" = x = 2;
functional reach: <<p1>> Pmax=? [F "top"] expect {expect}
"""


def run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, list(args))
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture
def small_spec(tmp_path):
    def make(expect: str = "1.0") -> Path:
        path = tmp_path / "tiny.scmg"
        path.write_text(SMALL_SPEC.format(expect=expect))
        return path
    return make


def test_compile_writes_model_and_properties(tmp_path):
    code, out, err = run("compile", str(SPECS / "paper-warehouse.scmg"), "-o", str(tmp_path))
    assert code == 0, err
    # The spec declares `targets csg, mdp, smg`: the first into the folder, the others below it.
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.prop*")) == [
        "mdp/paper_warehouse.props", "paper_warehouse.props", "smg/paper_warehouse.props"]
    assert "\ncsg\n" in (tmp_path / "paper_warehouse.prism").read_text()
    assert "\nmdp\n" in (tmp_path / "mdp" / "paper_warehouse.prism").read_text()
    assert "\nsmg\n" in (tmp_path / "smg" / "paper_warehouse.prism").read_text()


def test_compile_bad_spec_renders_diagnostics_and_exits_2(tmp_path):
    bad = tmp_path / "bad.scmg"
    bad.write_text("scmg bad\nmodule m\n  x : [0..2] init 0;\n  [a] x < 2 (x' = x + 1);\nendmodule\n")
    code, out, err = run("compile", str(bad), "-o", str(tmp_path / "out"))
    assert code == 2
    first = err.splitlines()[0]
    assert first.startswith(f"{bad}:4:") and "error:" in first
    assert "^" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_compile_missing_file_exits_2(tmp_path):
    code, _, err = run("compile", str(tmp_path / "nope.scmg"))
    assert code == 2 and "does not exist" in err


def test_target_all_writes_every_target(tmp_path):
    code, out, _ = run("compile", str(SPECS / "paper-listing.scmg"), "--target", "all", "-o", str(tmp_path))
    assert code == 0
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == ["paper_listing.prism", "paper_listing.props", "paper_listing.train.yaml", "paper_listing_env.py"]
    assert all(f"wrote {tmp_path / name}" in out for name in written)


def test_bad_define_exits_2():
    code, _, err = run("compile", str(SPECS / "paper-listing.scmg"), "-D", "max_shelf")
    assert code == 2 and "expected NAME=VALUE" in err


def test_define_overrides_constant():
    code, out, _ = run("compile", str(SPECS / "paper-listing.scmg"), "--emit", "ir", "-D", "max_shelf=3")
    assert code == 0
    assert "const int max_shelf = 3" in out


def test_emit_ir_and_ast():
    code, out, _ = run("compile", str(SPECS / "paper-listing.scmg"), "--emit", "ir")
    assert code == 0 and out.startswith("game paper_listing : csg\n")
    code, out, _ = run("compile", str(SPECS / "paper-listing.scmg"), "--emit", "ast")
    assert code == 0 and "paper_listing" in out


def test_check_json_and_exit_status(small_spec):
    code, out, err = run("check", str(small_spec("1.0")), "--json")
    assert code == 0, err
    report = json.loads(out)
    assert report["model"] == {"states": 3, "transitions": 7, "choices": 5, "type": "csg"}
    [prop] = report["properties"]
    assert (prop["name"], prop["value"], prop["satisfied"], prop["expected"]) == ("reach", 1.0, True, 1.0)


def test_check_fails_with_exit_1_when_expect_is_wrong(small_spec):
    code, out, _ = run("check", str(small_spec("0.5")))
    assert code == 1
    assert "NO" in out


@pytest.mark.usefixtures("shared_reference")
def test_check_prism_model_with_props_constants():
    model = REFERENCE / "smgs" / "smg_example.prism"
    code, out, err = run("check", str(model), "-D", "k=3", "--json")
    assert code == 0, err
    values = [p["value"] for p in json.loads(out)["properties"]]
    assert values[2] == pytest.approx(0.9775, rel=1e-6)


def test_snapshot_and_horizon(small_spec, tmp_path):
    snap = tmp_path / "snap.json"
    snap.write_text(json.dumps({"variables": {"x": 1}}))
    code, out, err = run("check", str(small_spec("1.0")), "--init", str(snap), "--horizon", "1", "--json")
    assert code == 1, err  # within one step from x=1 the top is reached with probability 0.5 only
    [prop] = json.loads(out)["properties"]
    assert prop["text"] == '<<p1>> Pmax=? [ F<=1 "top" ]'
    assert prop["value"] == pytest.approx(0.5)


def test_refine_then_shield(tmp_path):
    spec = tmp_path / "small_listing.scmg"
    spec.write_text((ROOT / "examples" / "refinement" / "small_listing.scmg").read_text())
    code, out, err = run("refine", str(spec), "--report", str(tmp_path / "report.json"))
    assert code == 0, err + out
    refined = tmp_path / "small_listing.refined.scmg"
    assert refined.read_text().startswith(spec.read_text())
    assert "forbid " in refined.read_text()[len(spec.read_text()):]
    assert json.loads((tmp_path / "report.json").read_text())["ok"] is True
    code, out, err = run("shield", str(refined), "-o", str(tmp_path / "shield.npz"))
    assert code == 0, err
    assert (tmp_path / "shield.npz").exists() and "safe states" in out


def test_refine_reports_a_conflict_with_exit_1(tmp_path):
    spec = tmp_path / "start.scmg"
    spec.write_text(SMALL_SPEC.format(expect="1.0").replace(
        'label "top" = x = 2;', 'label "top" = x = 2;\nlabel "bad" = x = 0;\nsafety S: <<p1>> Pmax=? [F "bad"]'))
    code, out, _ = run("refine", str(spec))
    assert code == 1
    assert out.startswith("refinement failed: ")


def test_failed_safety_property_comes_with_a_witness(tmp_path):
    spec = tmp_path / "small_listing.scmg"
    text = (ROOT / "examples" / "refinement" / "small_listing.scmg").read_text()
    spec.write_text(text.replace("Pmax=? [F collision]", "Pmax=? [F collision] expect 0.0"))
    code, out, _ = run("check", str(spec), "--json")
    assert code == 1
    s1 = next(p for p in json.loads(out)["properties"] if p["name"] == "S1")
    steps = s1["witness"]["steps"]
    assert s1["witness"]["length"] == 2  # corners of a 3 x 3 grid: both reach the centre in two moves
    first, last = steps[0]["state"], steps[-1]["state"]
    assert (first["r1_x"], first["r1_y"], first["r2_x"], first["r2_y"]) == (0, 0, 2, 2)
    assert (last["r1_x"], last["r1_y"]) == (last["r2_x"], last["r2_y"])
    assert last["r1_x"] + last["r1_y"] == 2  # a cell two moves from both corners
    assert all(len(s["action"]) == 2 for s in steps[:-1]) and steps[-1]["action"] is None


def test_export_strategy(tmp_path):
    path = tmp_path / "strategy.json"
    code, _, err = run("check", str(ROOT / "examples" / "refinement" / "small_listing.scmg"),
                       "--export-strategy", str(path), "--strategy-property", "P1")
    assert code == 1, err  # S1, a safety query, fails in this unrefined example; the strategy is still written
    exported = json.loads(path.read_text())
    assert exported["format"] == "scmgc-strategy/1" and len(exported["states"]) == 81


def test_export_strategy_refuses_bounded_objectives(small_spec, tmp_path):
    code, _, err = run("check", str(small_spec("1.0")), "--horizon", "2", "--export-strategy", str(tmp_path / "s.json"))
    assert code == 2 and "bounded objectives need a step counter" in err


def test_check_epsilon_and_max_iters():
    model = ROOT / "tests" / "fixtures" / "csg" / "grid_crossing.prism"
    props = ROOT / "tests" / "fixtures" / "csg" / "grid_crossing.props"
    code, out, _ = run("check", str(model), str(props), "--max-iters", "4", "--json")
    rows = json.loads(out)["properties"]
    assert code == 0
    assert "did not converge in 4 iterations" in rows[0]["unsupported"]
    assert rows[3]["value"] is not None  # a bounded U<=6 needs no convergence
    code, out, _ = run("check", str(model), str(props), "--epsilon", "1e-6", "--json")
    assert code == 0 and json.loads(out)["properties"][0]["value"] == pytest.approx(0.5459094681, abs=1e-5)
    code, _, err = run("check", str(model), str(props), "--epsilon", "2")
    assert code == 2 and "epsilon must lie strictly between 0 and 1, not 2.0" in err
    code, _, err = run("check", str(model), str(props), "--engine", "storm", "--epsilon", "1e-6")
    assert code == 2 and "--epsilon and --max-iters set the embedded engine" in err
