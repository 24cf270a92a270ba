"""`scmgc check --horizon K` explores exactly as deep as the properties look, so every operator
shape gives the value the same (K-bounded) property has on the full model.

The model is a walk on 0..10 with a fast, unreliable move and a slow, sure one; 10 deadlocks.
With K = 3 the explored model is cut off well before most bounds below, which is exactly where
an exploration only K steps deep answered wrongly (e.g. ``Pmax=? [F<=6 x>=6]`` gave 0).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from scmgc.passes.runtime_snapshot import bound_horizon
from scmgc.pipeline import _exploration_depth, check_model
from scmgc.prism_import import parse_model, parse_properties
from scmgc.verify.check import check

WALK = """mdp
module walk
  x : [0..10] init 0;
  [fast] x < 10 -> 0.8 : (x'=min(x+2, 10)) + 0.2 : (x'=x);
  [slow] x < 10 -> (x'=x+1);
endmodule
label "goal" = x >= 6;
rewards "step" x < 10 : 1; endrewards
rewards "trans" [fast] true : 2; [slow] true : 1; endrewards
"""
K = 3

# (property, exploration depth needed with --horizon 3, value by hand where it is short to derive)
SHAPES = [
    ('Pmax=? [ F<=6 "goal" ]', 6, 1.0),                     # three slow moves... six, or fast ones
    ('Pmin=? [ F<=2 x>=2 ]', 2, None),
    ('Pmax=? [ X x=2 ]', 1, 0.8),
    ('Pmin=? [ G<=4 x<5 ]', 4, None),
    ('Pmax=? [ x<3 U<=5 x>=4 ]', 5, None),
    ('Pmax=? [ F "goal" ]', 3, 0.8 ** 3),                    # bounded to F<=3: three fast moves
    ('Pmax=? [ G x<4 ]', 3, 1.0),                            # G<=3 x<4: slow moves reach 3 only
    ('R{"step"}max=? [ C<=8 ]', 8, 8.0),
    ('R{"trans"}max=? [ C<=7 ]', 7, None),
    ('R{"trans"}max=? [ C ]', 3, 6.0),                       # bounded to C<=3
    ('R{"step"}min=? [ I=5 ]', 5, 1 - 0.8 ** 5),             # x=10 (no reward) after five fast moves
    ('R{"step"}min=? [ F "goal" ]', None, 3.75),             # unbounded reward reachability: the whole model
    ('Pmax=? [ F<=5 "deadlock" ]', 6, 0.8 ** 5),             # x=10 in five fast moves
    ('Pmax=? [ F<=2 Pmax>=0.8 [ X x>=4 ] ]', 3, 1.0),        # nested: 2 + 1
    ('Pmin=? [ F<=6 Pmin>0 [ F<=2 x=9 ] ]', 8, None),
]


def _game(tmp_path: Path, prop: str):
    model = tmp_path / "walk.prism"
    model.write_text(WALK, encoding="utf-8")
    props = tmp_path / "walk.props"
    props.write_text(prop + "\n", encoding="utf-8")
    return model, props


@pytest.mark.parametrize("prop, depth, by_hand", SHAPES, ids=[s[0] for s in SHAPES])
def test_horizon_value_equals_the_full_models(tmp_path, prop, depth, by_hand):
    model, props = _game(tmp_path, prop)
    report = check_model(model, props, horizon=K)
    (row,) = report.rows
    assert row.unsupported is None

    game = parse_model(WALK, "walk.prism")
    bounded = bound_horizon(replace(game, properties=parse_properties(prop, game)), K)
    assert _exploration_depth(bounded, K) == depth
    full = check(bounded)  # the same K-bounded property on the whole model
    assert full.stats.states == 11
    assert row.value == pytest.approx(full.results[0].value, abs=1e-9)
    if by_hand is not None:
        assert row.value == pytest.approx(by_hand, abs=1e-9)
    if depth is not None and depth < 5:
        assert report.states < 11  # the runtime model really is cut off


def test_an_unrelated_property_does_not_change_the_answers(tmp_path):
    # Adding a nested property used to flip the exploration to the full model and the values
    # back; now each value is the full model's whatever else is checked alongside.
    model, props = _game(tmp_path, 'Pmax=? [ F<=6 "goal" ]\nPmax=? [ X Pmax>=0.5 [ X x=2 ] ]')
    values = [r.value for r in check_model(model, props, horizon=K).rows]
    alone = [check_model(model, _game(tmp_path, 'Pmax=? [ F<=6 "goal" ]')[1], horizon=K).rows[0].value]
    assert values[0] == alone[0] == pytest.approx(1.0)
