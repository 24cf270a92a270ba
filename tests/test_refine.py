"""Counterexample-guided refinement (scmgc.refine): the loop on small specs (a fixture table),
the counterexample, the weakest precondition, the write-back, the passes, and the paper's two
case-study specs (test_paper_*: ~40 s together)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from scmgc.analysis.counterexample import shortest_witness
from scmgc.analysis.semantics import CsgSemantics
from scmgc.diagnostics import SpecError
from scmgc.ir.printer import print_expr
from scmgc.passes import run_passes
from scmgc.prism_import import load_model, load_properties, parse_model
from scmgc.refine import refine
from scmgc.commands.refine import run_refine
from scmgc.refine.examples import SMALL_GENERIC_SPEC, SMALL_SPEC, write_example
from scmgc.refine.report import to_dict, to_markdown
from scmgc.refine.writeback import MARKER
from scmgc.syntax.parser import parse_expression
from scmgc.verify import check, explore

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "tests" / "fixtures" / "refine"
EXAMPLES = ROOT / "examples" / "refinement"
SPECS = ROOT / "specs"
MEET_SPEC = SMALL_GENERIC_SPEC.replace(
    "functional P1", "functional MEET: <<player1, player2>> Pmax=? [F r1_x = r2_x & r1_y = r2_y]   expect 1.0\nfunctional P1")


@dataclass(frozen=True)
class Case:
    """A spec, how refinement ends, and what it must report."""

    text: str | Path
    ok: bool
    checks: int  # model checks (iterations in the report)
    rules: int
    states: tuple[int, int]  # before, after (the last model checked)
    values: dict[str, float]  # of the last model checked
    message: str  # a fragment of the message
    defines: dict[str, str] | None = None
    passes: tuple[str, ...] = ("guard-strengthening", "action-elimination")
    conflict: tuple[tuple[str, ...], tuple[str, ...]] | None = None


CASES = {
    "listing-3x3": Case(SMALL_GENERIC_SPEC, True, 2, 12, (81, 72), {"P1": 1.0, "S1": 0.0}, "after 1 refinement (12 forbid rules)"),
    "warehouse-4x3": Case(SMALL_SPEC, True, 3, 27, (348, 512), {"P1": 1.0, "S1": 0.0}, "after 2 refinements (27 forbid rules)"),
    "eliminate-only": Case(FIXTURES / "elimination.scmg", True, 2, 1, (16, 8), {"P1": 1.0, "S1": 0.0}, "after 1 refinement",
                           passes=("action-elimination",)),
    "collision-at-start": Case(SMALL_GENERIC_SPEC, False, 1, 0, (81, 81), {"P1": 1.0, "S1": 1.0},
                               "S1 is violated in the initial state {'r1_x': 0, 'r1_y': 0, 'r2_x': 0, 'r2_y': 0}; "
                               "no forbid rule can remove it", defines={"r2_x0": "0", "r2_y0": "0"}, conflict=(("S1",), ())),
    "robots-must-meet": Case(MEET_SPEC, False, 1, 0, (81, 81), {"MEET": 1.0, "P1": 1.0, "S1": 1.0},
                             "S1 cannot be met together with functional MEET: every refinement that removes the "
                             "counterexample changes it", conflict=(("S1",), ("MEET",))),
    "corridor": Case(FIXTURES / "corridor.scmg", False, 2, 2, (42, 74), {"P1": 1.0, "S1": 1.0},
                     "S1 cannot be met together with functional P1", conflict=(("S1",), ("P1",))),
}


def _spec(case: Case, tmp_path: Path) -> Path:
    return case.text if isinstance(case.text, Path) else write_example(tmp_path, case.text)


@pytest.mark.parametrize("name", sorted(CASES))
def test_refinement_table(name: str, tmp_path: Path) -> None:
    case = CASES[name]
    result = refine(_spec(case, tmp_path), case.defines, passes=case.passes)
    assert (result.ok, result.exit_code) == (case.ok, 0 if case.ok else 1), result.message
    assert case.message in result.message
    assert len(result.iterations) == case.checks
    assert sum(len(it.rules) for it in result.iterations) == case.rules
    assert (result.iterations[0].model.states, result.iterations[-1].model.states) == case.states
    assert result.iterations[-1].values == pytest.approx(case.values)
    assert result.conflict == case.conflict
    assert result.refined_text.startswith(result.original_text)


def test_a_failed_refinement_writes_no_spec(tmp_path: Path) -> None:
    run = run_refine(write_example(tmp_path, MEET_SPEC), output=tmp_path / "out.scmg", report=tmp_path / "r.md")
    assert run.exit_code == 1 and run.written == (tmp_path / "r.md",)
    assert run.output.splitlines()[0].startswith("refinement failed: S1 cannot be met together with functional MEET")
    assert "Relax the safety constraint or the functional requirement" in (tmp_path / "r.md").read_text()


def test_refined_text_keeps_the_original_and_matches_the_example(tmp_path: Path) -> None:
    spec = EXAMPLES / "small_listing.scmg"
    assert spec.read_text() == SMALL_GENERIC_SPEC
    result = refine(spec)
    assert result.refined_text.startswith(result.original_text)
    assert result.refined_text.count(MARKER) == 1
    assert result.refined_text == (EXAMPLES / "small_listing.refined.scmg").read_text()
    added = result.refined_text[len(result.original_text):].splitlines()
    assert added[2] == ("forbid robot2.down2 when r1_x = r2_x & r1_y + 1 = r2_y - 1  "
                        "// refine: S1, iteration 1, joint action (up1, down2)")
    assert added[3] == ("forbid robot2.left2 when r1_x = r2_x - 1 & r1_y + 1 = r2_y  "
                        "// refine: S1, counterexample 1, step 1 (up1, left2)")
    # permissiveness: joint actions per state, before and after
    first = result.iterations[0]
    assert (round(first.model.joint_mean, 3), first.model.joint_min) == (11.469, 6)
    assert (round(first.after.joint_mean, 3), first.after.joint_min) == (8.833, 5)


def test_warehouse_rules_use_robot_attributes() -> None:
    result = refine(EXAMPLES / "small_warehouse.scmg")
    assert result.refined_text == (EXAMPLES / "small_warehouse.refined.scmg").read_text()
    lines = [it for it in result.iterations[0].lines]
    assert ("forbid r2.left when (r1.load = 0 | !(r1.x = 0 & r1.y = 1)) & (r1.x + 1 = r2.x - 1 & r1.y = r2.y | "
            "r1.y = r2.y & r1.x + 1 = r2.x)  // refine: S1, counterexample 1, step 1 (r1 right, r2 left)") in lines
    # a robot standing still (loading) is run into: the mover yields, not the loader
    assert any(line.startswith("forbid r1.right when r2.x = 1 & r2.y = 1 & r2.load < 1 & r1.x + 1 = r2.x & r1.y = r2.y")
               for line in lines)


def test_refining_a_refined_spec_is_a_no_op(tmp_path: Path) -> None:
    refined = tmp_path / "refined.scmg"
    refined.write_text((EXAMPLES / "small_listing.refined.scmg").read_text())
    run = run_refine(refined, output=tmp_path / "again.scmg")
    assert run.exit_code == 0 and not run.result.changed
    assert run.result.message == "every safety property holds; the spec is unchanged"
    assert (tmp_path / "again.scmg").read_bytes() == refined.read_bytes()


def test_refined_prism_file_gives_the_same_values(tmp_path: Path) -> None:
    run = run_refine(write_example(tmp_path, SMALL_SPEC), output=tmp_path / "out" / "w.scmg",
                     report=tmp_path / "report.json")
    assert [p.name for p in run.written] == ["w.scmg", "w.prism", "w.props", "report.json"]
    game = load_properties(tmp_path / "out" / "w.props", load_model(tmp_path / "out" / "w.prism"))
    result = check(game)
    assert result.stats.states == 512
    assert [(r.property.name, r.value) for r in result.results] == [("P1", 1.0), ("S1", 0.0)]
    report = json.loads((tmp_path / "report.json").read_text())
    assert [it["values"]["S1"] for it in report["iterations"]] == [1.0, 1.0, 0.0]
    assert report["iterations"][0]["counterexamples"][0]["length"] == 2


def test_counterexample_is_a_shortest_path_with_its_commands(tmp_path: Path) -> None:
    from scmgc.frontend import load_game

    ex = explore(load_game(write_example(tmp_path, SMALL_GENERIC_SPEC)))
    w = shortest_witness(ex, ex.evaluate(parse_expression("r1_x = r2_x & r1_y = r2_y")))
    assert w.length == 2  # corner to corner on a 3x3 grid: one step each, twice
    assert w.steps[0].state == {"r1_x": 0, "r1_y": 0, "r2_x": 2, "r2_y": 2}
    assert w.steps[-1].action is None and w.steps[-1].state["r1_x"] == w.steps[-1].state["r2_x"]
    assert w.steps[0].commands[0].endswith("small.scmg:23 module robot1, action up1")
    table = w.to_table().splitlines()
    assert table[0] == "| step | r1_x | r1_y | r2_x | r2_y | action | commands |"
    assert json.loads(w.to_json())["length"] == 2
    assert shortest_witness(ex, np.zeros(ex.n_states, bool)) is None


def test_weakest_precondition_of_a_probabilistic_step() -> None:
    game = parse_model("""csg
player p1 m1 endplayer
player p2 m2 endplayer
module m1 x : [0..2]; [a1] x < 2 -> 0.5 : (x'=x+1) + 0.5 : true; endmodule
module m2 y : [0..2]; [b2] true -> (y'=x); endmodule
formula bad = x = y;""")
    sem = CsgSemantics(game, (("a1",), ("b2",)))
    fired = tuple(f for options in sem.candidates((0, 0)) for f in options)
    wp = sem.weakest_precondition((0, 0), fired, parse_expression("bad"))
    assert print_expr(wp) == "x < 2 & (x + 1 = x | x = x)"


def test_passes_are_registered_and_validated(tmp_path: Path) -> None:
    from scmgc.frontend import load_game

    game = load_game(write_example(tmp_path, SMALL_GENERIC_SPEC))
    refined = run_passes(game, ["guard-strengthening"])
    assert [r.value for r in check(refined).results] == [1.0, 0.0]
    assert run_passes(refined, ["guard-strengthening", "action-elimination"]) == refined


def test_bad_requests_are_spec_errors(tmp_path: Path) -> None:
    spec = write_example(tmp_path, SMALL_GENERIC_SPEC)
    with pytest.raises(SpecError, match="unknown refinement pass `guard-strenghtening`"):
        refine(spec, passes=("guard-strenghtening",))
    with pytest.raises(SpecError, match="YAML"):
        refine(ROOT / "examples" / "paper-warehouse.yaml")


def test_report_markdown_lists_every_iteration(tmp_path: Path) -> None:
    result = refine(write_example(tmp_path, SMALL_GENERIC_SPEC))
    text = to_markdown(result)
    assert "## Iteration 1" in text and "## Iteration 2" in text
    assert "### Counterexample 1 (S1, 2 steps)" in text
    assert "### Rewrite: 12 forbid rule(s)" in text
    assert to_dict(result)["iterations"][1]["model"]["states"] == 72


# --- the paper's case study -----------------------------------------------------------------------


@pytest.mark.parametrize(("spec", "rules", "states"), [
    ("paper-listing.scmg", 12, (54450, 54010)),
    ("paper-warehouse.scmg", 28, (24828, 47872)),
])
@pytest.mark.slow
def test_paper_refinement(spec: str, rules: int, states: tuple[int, int], tmp_path: Path) -> None:
    run = run_refine(SPECS / spec, output=tmp_path / spec)
    result = run.result
    assert result.ok, result.message
    first, last = result.iterations[0], result.iterations[-1]
    assert first.values["S1"] == 1.0 and last.values["S1"] == 0.0
    assert {k: last.values[k] for k in ("P1", "P2", "P3")} == {"P1": 1.0, "P2": 0.0, "P3": 1.0}
    assert len(result.rules) == rules
    assert (first.model.states, last.model.states) == states
    if spec == "paper-listing.scmg":  # the refined PRISM file is plain PRISM-games input
        game = load_properties(tmp_path / "paper-listing.props", load_model(tmp_path / "paper-listing.prism"))
        values = {r.property.name: r.value for r in check(game).results}
        assert values == {"P1": 1.0, "P2": 0.0, "P3": 1.0, "S1": 0.0}
