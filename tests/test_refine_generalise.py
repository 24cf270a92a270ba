"""Refinement that generalises (issue 17, item 5): on a three-robot spec the loop writes a few
forbid rules quantified over robots instead of ~200 per-state ones; the refined spec, as
written, is safe with the functional values of the unrefined one, allows more joint actions
than the per-state refinement, and every consumer of forbid rules reads the quantified ones.
The fast lane runs the one three-robot refinement (a few seconds); re-checks are `slow`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scmgc.backends.prism import emit_prism
from scmgc.frontend import load_game, parse_spec
from scmgc.prism_import import load_model, load_properties
from scmgc.refine import refine
from scmgc.refine.examples import THREE_ROBOT_SPEC
from scmgc.refine.generalise import candidates, contested, occupied
from scmgc.refine.writeback import MARKER
from scmgc.syntax.convert import to_dsl
from scmgc.syntax.format import format_text
from scmgc.verify import check, check_explored, explore

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "refinement"
#: joint actions over the reachable states of THREE_ROBOT_SPEC refined with per-state rules
#: (194 rules, 400 states), pinned by tests/test_refine_scale.py, which runs that refinement
PER_STATE_JOINT_ACTIONS = 759


@pytest.fixture(scope="module")
def refined(tmp_path_factory):
    spec = tmp_path_factory.mktemp("three") / "three_robots.scmg"
    spec.write_text(THREE_ROBOT_SPEC, encoding="utf-8")
    return refine(spec)


def test_three_robots_get_eight_quantified_rules(refined) -> None:
    assert refined.ok, refined.message
    assert refined.message == ("every safety property holds after 1 refinement (8 forbid rules); "
                               "functional properties unchanged")
    assert [it.model.states for it in refined.iterations] == [888, 534]
    assert [r.kind for r in refined.rules] == ["generalisation"] * 8
    lines = refined.iterations[0].lines
    assert max(len(line) for line in lines) <= 200
    assert lines[0] == ("forbid all r: r.up when any s != r: s.x = r.x & s.y = r.y - 1  "
                        "// refine: S1, generalised: never into an occupied cell")
    assert lines[4] == ("forbid all r: r.up when any s < r: s.x = r.x & s.y = r.y - 2 | s.x = r.x - 1 & s.y = r.y - 1 "
                        "| s.x = r.x + 1 & s.y = r.y - 1  // refine: S1, generalised: the later robot yields a "
                        "contested cell")
    assert refined.refined_text == (EXAMPLES / "three_robots.refined.scmg").read_text(encoding="utf-8")


@pytest.mark.slow  # explores or refines again: seconds
def test_the_refined_spec_as_written_is_safe_with_the_functional_values_kept(refined, tmp_path: Path) -> None:
    unrefined = {r.property.name: r.value for r in check(load_game(tmp_path / "u.scmg", text=THREE_ROBOT_SPEC)).results}
    explored = explore(load_game(tmp_path / "r.scmg", text=refined.refined_text))
    after = {r.property.name: r.value for r in check_explored(explored)}
    assert unrefined == {"P1": 1.0, "S1": 1.0}
    assert after == {"P1": unrefined["P1"], "S1": 0.0}
    assert (explored.n_states, explored.n_choices) == (534, 1171)


def test_the_quantified_rules_allow_more_joint_actions_than_the_per_state_ones(refined) -> None:
    model = refined.iterations[-1].model
    # 1,171 against 759: the per-state rules include the relaxed rules for steps with an idling
    # robot, which forbid more than they must (docs/refinement.md)
    assert model.choices == 1171 > PER_STATE_JOINT_ACTIONS


def test_the_rules_round_trip_through_the_parser_and_the_formatter(refined, tmp_path: Path) -> None:
    lines = refined.iterations[0].lines
    spec = parse_spec(tmp_path / "r.scmg", refined.refined_text)
    printed = to_dsl(spec)
    assert all(line in printed for line in lines)
    rules = "\n".join([MARKER, *lines]) + "\n"
    assert format_text(rules) == rules
    assert [f.for_all for f in spec.items if type(f).__name__ == "ForbidDecl"] == [True] * 8


@pytest.mark.slow  # explores or refines again: seconds
def test_the_prism_printer_writes_the_rules_per_robot(refined, tmp_path: Path) -> None:
    """The refined model as PRISM-games text, read back by the importer: the same values."""
    model, props = emit_prism(load_game(tmp_path / "r.scmg", text=refined.refined_text))
    (tmp_path / "r.prism").write_text(model, encoding="utf-8")
    (tmp_path / "r.props").write_text(props, encoding="utf-8")
    imported = load_properties(tmp_path / "r.props", load_model(tmp_path / "r.prism"))
    assert [r.value for r in check(imported).results] == [1.0, 0.0]


@pytest.mark.parametrize("make, direction, text", [
    (occupied, "left", "any s != r: s.x = r.x - 1 & s.y = r.y"),
    (lambda d, g: contested(d, "<", g), "down",
     "any s < r: s.x = r.x & s.y = r.y + 2 | s.x = r.x - 1 & s.y = r.y + 1 | s.x = r.x + 1 & s.y = r.y + 1"),
    (lambda d, g: contested(d, ">", g), "right",
     "any s > r: s.x = r.x + 1 & s.y = r.y - 1 | s.x = r.x + 1 & s.y = r.y + 1 | s.x = r.x + 2 & s.y = r.y"),
])
def test_rule_shapes(make, direction: str, text: str) -> None:
    assert make(direction, "S1").condition == text


@pytest.mark.parametrize("make, direction, text", [
    (occupied, "up", "r.heading = 0 & (any s != r: s.x = r.x & s.y = r.y - 1)"),
    # only a robot facing the contested cell can enter it: beyond it facing back, beside it facing across
    (lambda d, g, h: contested(d, "<", g, h), "right",
     "r.heading = 3 & (any s < r: s.x = r.x + 1 & s.y = r.y - 1 & s.heading = 1 | s.x = r.x + 1 & s.y = r.y + 1 "
     "& s.heading = 0 | s.x = r.x + 2 & s.y = r.y & s.heading = 2)"),
])
def test_rule_shapes_under_heading_kinematics(make, direction: str, text: str) -> None:
    rule = make(direction, "S1", True)
    assert (rule.action, rule.condition) == ("forward", text)
    assert rule.note.endswith(f"(heading {direction})")


@pytest.mark.slow  # refines: seconds
def test_heading_kinematics_get_one_rule_per_heading_and_shape(tmp_path: Path) -> None:
    """rware's kinematics: robots change cells only by `forward` along their heading, so the
    rules are the absolute ones per heading; safe, functional values kept, and the example."""
    spec = tmp_path / "heading_robots.scmg"
    spec.write_text((EXAMPLES / "heading_robots.scmg").read_text(encoding="utf-8"), encoding="utf-8")
    unrefined = {r.property.name: r.value for r in check(load_game(spec)).results}
    result = refine(spec, generalise=True)
    assert result.ok, result.message
    assert [(r.kind, r.action) for r in result.rules] == [("generalisation", "forward")] * 8
    assert unrefined == {"P1": 1.0, "S1": 1.0}
    assert {r.property.name: r.value for r in result.results} == {"P1": 1.0, "S1": 0.0}
    assert result.refined_text == (EXAMPLES / "heading_robots.refined.scmg").read_text(encoding="utf-8")


def test_candidates_cover_the_directions_used_later_robot_yielding_first() -> None:
    first, second = candidates(["up", "left"], "S1")
    assert [(r.shape, r.action) for r in first] == [("occupied", "up"), ("occupied", "left"),
                                                    ("contested", "up"), ("contested", "left")]
    assert "any s < r" in first[-1].condition and "any s > r" in second[-1].condition


@pytest.mark.slow  # explores or refines again: seconds
def test_two_robots_keep_per_state_rules_unless_asked(tmp_path: Path) -> None:
    from scmgc.refine.examples import SMALL_SPEC, write_example

    spec = write_example(tmp_path)
    assert SMALL_SPEC in spec.read_text()
    assert all(r.kind != "generalisation" for r in refine(spec, max_iters=1).rules)
    asked = refine(spec, generalise=True)
    assert asked.ok and [r.kind for r in asked.rules] == ["generalisation"] * 8
    assert {r.property.name: r.value for r in asked.results} == {"P1": 1.0, "S1": 0.0}


@pytest.mark.slow  # 2,000 env steps
@pytest.mark.parametrize("name, collide", [("three_robots.scmg", True), ("three_robots.refined.scmg", False)])
def test_the_warehouse_env_applies_the_quantified_rules(name: str, collide: bool) -> None:
    """Random play under the env's action masks (envs/warehouse/forbids.py): the unrefined
    spec's robots collide, the refined spec's never do."""
    from scmgc.envs.warehouse import make_warehouse_env

    env = make_warehouse_env(EXAMPLES / name)
    rng = np.random.default_rng(0)
    collisions = 0
    for episode in range(20):
        env.reset(seed=episode)
        mask = env.sim.action_mask()[0]
        for _ in range(50):
            joint = tuple(int(rng.choice(np.flatnonzero(m))) if m.any() else 0 for m in mask)
            _, _, _, _, info = env.step(joint)
            collisions += sum(info["cost"]["collision"]) > 0
            mask = info["action_mask"]
    assert (collisions > 0) == collide


def test_quantified_rules_that_break_a_functional_property_fall_back_to_per_state_rules() -> None:
    """The corridor (tests/fixtures/refine): r1 must pass r2, so no yielding order keeps P1; the
    rejection is reported and the per-state rules take over (and fail as before)."""
    result = refine(Path(__file__).resolve().parent / "fixtures" / "refine" / "corridor.scmg", generalise=True)
    assert not result.ok and "S1 cannot be met together with functional P1" in result.message
    assert result.iterations[0].rejected == (
        "4 quantified rules (the later declared robot yields) break functional P1 (P1: 1 → 0)",
        "4 quantified rules (the earlier declared robot yields) break functional P1 (P1: 1 → 0)")
    assert [r.kind for r in result.iterations[0].rules] == ["guard-strengthening"] * 2
