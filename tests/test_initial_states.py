"""Several initial states are reported as PRISM-games reports them: a numeric property's range
over them (its default ``filter(range, prop, "init")``), a boolean one's conjunction
(``filter(forall, ...)``), ``filter(...)`` to pick one value, and the JSON carrying each state's
value.

Hand values on a reset walk: from x < 3 a step goes up or back to 0 with probability 1/2 each;
the initial states are x = 0, 1, 2. ``P [X x=3]`` is 0, 0, 1/2. Expected steps to x = 3:
E2 = 1 + E0/2, E1 = 1 + (E2 + E0)/2, E0 = 1 + (E1 + E0)/2, so (E0, E1, E2) = (14, 12, 8).
"""

from __future__ import annotations

import json

import pytest

from scmgc.analysis.goals import SafetyGoal
from scmgc.ir.props import Property
from scmgc.pipeline import check_model
from scmgc.prism_import import parse_model, parse_properties
from scmgc.verify.check import check
from scmgc.verify.results import ValueRange

RESET_WALK = """mdp
module m
  x : [0..3];
  [] x < 3 -> 0.5 : (x'=x+1) + 0.5 : (x'=0);
endmodule
init x <= 2 endinit
rewards "steps" true : 1; endrewards
"""

CASES = [
    ("Pmax=? [ X x=3 ]", ValueRange(0.0, 0.5), (0.0, 0.0, 0.5)),
    ("Pmin=? [ F x=3 ]", ValueRange(1.0, 1.0), (1.0, 1.0, 1.0)),
    ('R{"steps"}min=? [ F x=3 ]', ValueRange(8.0, 14.0), (14.0, 12.0, 8.0)),
    ("P>=0.5 [ X x=3 ]", False, (False, False, True)),
    ("P>=0 [ X x=3 ]", True, (True, True, True)),
    ('filter(max, Pmax=? [ X x=3 ], "init")', 0.5, None),
    ('filter(min, R{"steps"}min=? [ F x=3 ], "init")', 8.0, None),
    ('filter(first, R{"steps"}min=? [ F x=3 ], "init")', 14.0, None),
    ('filter(forall, P>=0.5 [ X x=3 ], x=2)', True, None),
]


@pytest.mark.parametrize("text, value, per_state", CASES, ids=[c[0] for c in CASES])
def test_values_over_several_initial_states(text, value, per_state):
    game = parse_model(RESET_WALK, "walk.prism")
    result = check(game, parse_properties(text, game))
    assert result.stats.initial_states == 3
    assert [s["x"] for s in result.initial_states] == [0, 1, 2]
    (r,) = result.results
    if isinstance(value, ValueRange):
        assert isinstance(r.value, ValueRange)
        assert (r.value.lo, r.value.hi) == (pytest.approx(value.lo), pytest.approx(value.hi))
    else:
        assert r.value == pytest.approx(value) and type(r.value) is type(value)
    if per_state is None:
        assert r.initial_values is None
    else:
        assert r.initial_values == pytest.approx(per_state)


def test_report_prints_the_range_and_the_json_lists_every_initial_state(tmp_path):
    model, props = tmp_path / "walk.prism", tmp_path / "walk.props"
    model.write_text(RESET_WALK, encoding="utf-8")
    props.write_text('Pmax=? [ X x=3 ]\nR{"steps"}min=? [ F x=3 ]\n', encoding="utf-8")
    report = check_model(model, props)
    table = report.table()
    assert "3 initial states" in table and "[0, 0.5]" in table and "the range over the 3 initial states" in table
    data = json.loads(json.dumps(report.to_json()))
    assert data["model"]["initial_states"] == [{"x": 0}, {"x": 1}, {"x": 2}]
    first, second = data["properties"]
    assert first["value"] == {"min": 0.0, "max": 0.5} and first["initial_values"] == [0.0, 0.0, 0.5]
    assert second["initial_values"] == pytest.approx([14.0, 12.0, 8.0])


@pytest.mark.parametrize("expect, met", [(0.5, False), (0.0, False), (None, None)])
def test_expect_holds_only_in_every_initial_state(tmp_path, expect, met):
    game = parse_model(RESET_WALK, "walk.prism")
    (prop,) = parse_properties("Pmax=? [ X x=3 ]", game)
    result = check(game, [Property(prop.formula, expect=expect)])
    assert result.results[0].satisfied is met


def test_a_safety_goal_is_violated_when_one_initial_state_violates_it():
    # Only the first initial state used to be looked at: x = 0 is safe for one step, x = 2 is not.
    game = parse_model(RESET_WALK + 'label "bad" = x = 3;\n', "walk.prism")
    (prop,) = parse_properties('Pmax=? [ F<=1 "bad" ]', game)
    goal = SafetyGoal.of(Property(prop.formula, tag="safety", expect=0.0), game)
    value = check(game, [goal.property]).results[0].value
    assert value == ValueRange(0.0, 0.5)
    assert goal.violated(value)
