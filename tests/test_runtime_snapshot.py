"""Runtime models: a snapshot replaces initial values; a horizon bounds the properties."""

from __future__ import annotations

import json

import pytest

from scmgc.diagnostics import SpecError
from scmgc.ir import (
    Coalition, Command, CumulativeReward, Eventually, Game, Globally, IntType, LabelRef, Lit, Module,
    ProbOp, Property, Ref, RewardOp, Until, Update, Variable,
)
from scmgc.ir.printer import print_expr
from scmgc.passes.runtime_snapshot import bound_horizon, instantiate, load_snapshot

GAME = Game(
    "g", "csg",
    modules=(Module("robot_r1", (
        Variable("r1_x", IntType(Lit(0), Lit(9)), Lit(0)),
        Variable("r1_y", IntType(Lit(0), Lit(9)), Lit(0)),
        Variable("r1_dir", IntType(Lit(0), Lit(3)), Lit(0)),
    ), (Command(("r1_up",), Lit(True), (Update(Lit(1)),)),)),),
    properties=(
        Property(ProbOp(Eventually(LabelRef("collision")), Coalition(("p",)), "max")),
        Property(ProbOp(Until(Lit(True), Ref("r1_x")), optimum="min")),
        Property(ProbOp(Globally(Ref("r1_x"), Lit(3)), optimum="min")),
        Property(RewardOp(CumulativeReward(), "c", optimum="min")),
    ),
)


def test_snapshot_sets_initial_values(tmp_path):
    path = tmp_path / "snap.json"
    path.write_text(json.dumps({"robots": {"r1": {"x": 4, "heading": "right"}}}))
    game = instantiate(GAME, load_snapshot(path))
    inits = {v.name: v.init for v in game.all_variables()}
    assert inits == {"r1_x": Lit(4), "r1_y": Lit(0), "r1_dir": Lit(3)}


@pytest.mark.parametrize(("snapshot", "message"), [
    ({"robots": {"r1": {"z": 1}}}, "robot `r1` has no attribute `z`"),
    ({"robots": {"r1": {"heading": "north"}}}, "unknown heading `north` of robot `r1`"),
    ({"robots": {"r2": {"x": 1}}}, "snapshot sets `robots.r2.x`, but `r2_x` is not a variable of the model"),
    ({"robots": {"r1": {"x": 10}}}, "snapshot key `robots.r1.x`: 10 is outside the range [0..9] of `r1_x`"),
    ({"robots": {"r1": {"x": True}}}, "snapshot key `robots.r1.x`: `r1_x` is an integer variable in [0..9], not true"),
    ({"variables": {"r1_y": "3"}}, 'snapshot key `variables.r1_y`: `r1_y` is an integer variable in [0..9], not "3"'),
    ({"positions": {}}, 'a snapshot is an object with keys "robots" and/or "variables"'),
])
def test_bad_snapshots_are_diagnosed(tmp_path, snapshot, message):
    path = tmp_path / "snap.json"
    path.write_text(json.dumps(snapshot))
    with pytest.raises(SpecError) as err:
        instantiate(GAME, load_snapshot(path))
    assert message in str(err.value)


def test_snapshot_that_is_not_json(tmp_path):
    path = tmp_path / "snap.json"
    path.write_text('{"robots": ')
    with pytest.raises(SpecError, match=r"snap.json:1:\d+: snapshot is not valid JSON"):
        load_snapshot(path)


def test_horizon_bounds_only_unbounded_operators():
    texts = [print_expr(p.formula) for p in bound_horizon(GAME, 5).properties]
    assert texts == [
        '<<p>> Pmax=? [ F<=5 "collision" ]',
        "Pmin=? [ true U<=5 r1_x ]",
        "Pmin=? [ G<=3 r1_x ]",
        'R{"c"}min=? [ C<=5 ]',
    ]


@pytest.mark.parametrize("horizon", [0, 1, 3, 6])
def test_horizon_explores_only_k_steps_and_keeps_every_value(horizon):
    from pathlib import Path

    from scmgc.models import load
    from scmgc.pipeline import _check_embedded, check_model
    from scmgc.passes.runtime_snapshot import at_runtime

    root = Path(__file__).resolve().parents[1]
    spec, snapshot = root / "specs" / "paper-warehouse.scmg", root / "examples" / "snapshot.json"
    shallow = check_model(spec, snapshot=snapshot, horizon=horizon)
    full = _check_embedded(at_runtime(load(spec), snapshot, horizon))
    assert [r.value for r in shallow.rows] == pytest.approx([r.value for r in full.rows])
    assert shallow.states < full.states


def test_every_snapshot_error_is_reported_at_once_naming_its_key(tmp_path):
    # a robot on a wall, an integer load given as a boolean, a boolean monitor given 3: three
    # mistakes, three errors (the first one alone used to be reported, the others accepted)
    from click.testing import CliRunner

    from scmgc.cli import main

    spec = tmp_path / "walls.scmg"
    spec.write_text('''scmg walls
layout w = """
  .....
  .x#x.
  ..g..
"""
robot r1 at (0, 0)
robot r2 at (4, 0)
safety S1: <<r1, r2>> Pmax=? [F collision]
''')
    snap = tmp_path / "snap.json"
    snap.write_text(json.dumps({"robots": {"r1": {"x": 2, "y": 1, "load": True}, "r2": {"x": 4, "y": 2}},
                                "variables": {"swap_r1_r2": 3}}))
    result = CliRunner().invoke(main, ["check", str(spec), "--init", str(snap), "--horizon", "2"])
    assert result.exit_code == 2
    out = result.output
    assert "robots.r1.load`: `r1_load` is an integer variable in [0..1], not true" in out
    assert "variables.swap_r1_r2`: `swap_r1_r2` is a boolean variable, not 3" in out
    assert "snapshot keys `robots.r1.x`, `robots.r1.y`: robot `r1` stands on the wall cell (2, 1)" in out
    assert "3 errors" in out and "Traceback" not in out
