"""Lowering facts on small specs: ranges, commands, renaming, forbid rules, -D, includes,
quantifiers, and the paper's Table 1 on the lowered listing."""

from __future__ import annotations

from pathlib import Path

import pytest

from scmgc.diagnostics import SpecError
from scmgc.frontend import check, load_game
from scmgc.ir.expr import Lit, Ref
from scmgc.ir.game import BoolType, IntType
from scmgc.ir.printer import print_expr

ROOT = Path(__file__).resolve().parent.parent
LISTING = ROOT / "specs/paper-listing.scmg"

COUNTER = """scmg counter
const int top = 5;
global done : bool init false;
module c
  x : [0..top] init 0;
  [inc] x < top -> 0.75 : (x'=x+1) + 0.25 : true;
  [stop] x = top -> (done'=true);
endmodule
module c2 = c [x=y, inc=inc2, stop=stop2] endmodule
player p1 c, [inc], [stop] endplayer
player p2 c2, [inc2], [stop2] endplayer
forbid c.inc when x = 2   // counterexample 1, step 3
rewards "steps"
  [inc] true : 1;
  done : 2;
endrewards
property: <<p1>> Pmax=? [F done]
"""


def _write(tmp_path: Path, text: str, name: str = "spec.scmg") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_listing_variable_ranges_and_commands() -> None:
    game = load_game(LISTING)
    r1 = game.module("robot1")
    assert [(v.name, v.type, v.init) for v in r1.variables] == [
        ("r1_x", IntType(Lit(0), Lit(10)), Ref("r1_init_x")),
        ("r1_y", IntType(Lit(0), Lit(9)), Ref("r1_init_y")),
        ("r1_shelf", IntType(Lit(0), Ref("max_shelf")), Lit(0)),
    ]
    assert [len(m.commands) for m in game.modules] == [6, 6]
    up2 = game.module("robot2").commands[0]
    assert up2.actions == ("up2",)
    assert print_expr(up2.guard) == "r2_y < 9 & !(r2_x = r1_x & r2_y + 1 = r1_y)"
    assert up2.origin == "%s:36 module robot2 (robot1 renamed), action up2" % LISTING
    assert [p.actions for p in game.players][1] == ("up2", "down2", "left2", "right2", "pickup2", "putdown2")


def test_generic_layer_updates_rewards_and_forbid(tmp_path: Path) -> None:
    game = load_game(_write(tmp_path, COUNTER))
    c, c2 = game.module("c"), game.module("c2")
    inc = c.commands[0]
    assert print_expr(inc.guard) == "x < top & !(x = 2)"          # the forbid rule strengthened it
    assert "forbid c.inc (counterexample 1, step 3)" in inc.origin
    assert [(print_expr(u.probability), u.assignments) for u in inc.updates][1] == ("0.25", ())
    assert print_expr(c2.commands[0].guard) == "y < top"            # the renamed copy is not forbidden
    assert game.globals[0].type == BoolType() and game.globals[0].init == Lit(False)
    steps = game.rewards[0]
    assert [(i.actions, print_expr(i.guard), print_expr(i.value)) for i in steps.items] == [
        (("inc",), "true", "1"), (None, "done", "2")]
    assert game.properties[0].name is None and game.properties[0].tag is None


def test_define_overrides_a_constant() -> None:
    game = load_game(LISTING, {"max_shelf": "1"})
    assert game.constant("max_shelf").value == Lit(1)
    assert check(LISTING, {"r2_init_x": "7"}).values["r2_init_x"] == 7


def test_undefined_constant_needs_a_define(tmp_path: Path) -> None:
    path = _write(tmp_path, COUNTER.replace("const int top = 5;", "const int top;"))
    with pytest.raises(SpecError, match="constant `top` has no value"):
        load_game(path)
    game = load_game(path, {"top": "3"})
    assert game.constant("top").value == Lit(3)


def test_include_splices_declarations(tmp_path: Path) -> None:
    _write(tmp_path, "const int top = 4;\nlabel full = x = top\n", "common.scmg")
    main = _write(tmp_path, COUNTER.replace("const int top = 5;", 'include "common.scmg"'))
    game = load_game(main)
    assert game.constant("top").value == Lit(4)
    assert [(lab.name, print_expr(lab.expr)) for lab in game.labels] == [("full", "x = top")]


def test_quantifiers_and_predicates_expand() -> None:
    game = load_game(ROOT / "examples/forbid-zones.scmg")
    label = next(lab for lab in game.labels if lab.name == "any_at_goal")
    assert print_expr(label.expr) == "r1_x = 2 & r1_y = 2 | r2_x = 2 & r2_y = 2"
    down = next(c for c in game.module("robot_r1").commands if c.actions == ("r1_down",))
    assert "forbid" in down.origin
    assert "!(r1_x = r2_x & r1_y + 1 = r2_y)" in print_expr(down.guard)
    assert {r.name for r in game.rewards} >= {"collision", "collision_r1", "collision_r2"}


def test_paper_warehouse_grid_is_rware_tiny() -> None:
    from scmgc.warehouse.layout import parametric

    layout = check(ROOT / "specs/paper-warehouse.scmg").warehouse.layout
    tiny = parametric(3, 8, 1)
    assert (layout.width, layout.height, layout.shelves, layout.goals) == (tiny.width, tiny.height, tiny.shelves, tiny.goals)


def test_generic_forbid_in_a_warehouse_spec_expands_predicates(tmp_path: Path) -> None:
    text = (ROOT / "examples/forbid-zones.scmg").read_text(encoding="utf-8").replace(
        'include "parts/forbid-zones-common.scmg"', 'include "%s"' % (ROOT / "examples/parts/forbid-zones-common.scmg"))
    text += "module door\n  open : bool init false;\n  [toggle] true -> (open'=!open);\nendmodule\n"
    text += "player doorman door, [toggle] endplayer\nforbid door.toggle when at(r1, goal)\n"
    game = load_game(_write(tmp_path, text))
    toggle = game.module("door").commands[0]
    assert print_expr(toggle.guard) == "!(r1_x = 2 & r1_y = 2)"


def test_train_section_becomes_plain_settings() -> None:
    checked = check(ROOT / "specs/paper-warehouse.scmg")
    assert checked.train.settings("scpo")[0] == {"steps": 2e6, "seeds": [0, 1, 2], "cost_limit": {"collision": 0}}
    assert checked.train.settings("seac")[0] == {} and checked.train.algorithms == ("scpo",)
    assert checked.warehouse.layout.width == 10 and checked.warehouse.layout.height == 11
    assert checked.warehouse.layout.goals == ((4, 10), (5, 10))
    assert checked.warehouse.requests.size == 2 and checked.warehouse.requests.shelves == 2


@pytest.mark.parametrize("spec, task", [("rware-tiny-2ag", "rware-tiny-2ag-v2"), ("rware-small-4ag", "rware-small-4ag-v2")])
def test_rware_tasks_match_rware_registration(spec: str, task: str) -> None:
    import gymnasium as gym
    import rware  # noqa: F401 - registers the tasks

    env = gym.make(task).unwrapped
    env.reset(seed=0)
    wh = check(ROOT / f"specs/{spec}.scmg").warehouse
    assert (wh.layout.height, wh.layout.width) == env.grid_size
    assert sorted(wh.layout.goals) == sorted(env.goals)
    assert sorted(wh.layout.shelves) == sorted((s.x, s.y) for s in env.shelfs)
    assert (len(wh.robots), wh.requests.size, wh.kinematics) == (env.n_agents, env.request_queue_size, "heading")


@pytest.mark.slow
def test_listing_reproduces_table_1(case_studies) -> None:
    result = case_studies.checked("paper-listing")  # check(load_game(LISTING)), shared with test_table1
    assert result.stats.states == 54450
    values = {r.property.name: r.value for r in result.results}
    assert values["P1"] == pytest.approx(1.0) and values["P2"] == pytest.approx(0.0)
    assert values["P3"] == pytest.approx(1.0) and values["S1"] == pytest.approx(1.0)


# As in PRISM, formulas are expanded before renaming: `c2`'s copy of `!done` reads `y`, not `x`.
# Hand-derived: both counters move at once, each a fair coin until it reaches 2, so y reaches 2
# surely (reading x would block c2 once x = 2: Pmin < 1), and within 3 steps each counter needs
# two of three successes (1/2), both: 1/4.
RENAMED_FORMULA = """scmg renamed_formula
const int N = 2;
formula done = x = N;
formula not_done = !done;
module c
  x : [0..N] init 0;
  [a] not_done -> 0.5 : (x'=x+1) + 0.5 : true;
endmodule
module c2 = c [x=y, a=b] endmodule
player p1 c, [a] endplayer
player p2 c2, [b] endplayer
property A: <<p1, p2>> Pmin=? [F y = 2]  expect 1.0
property B: <<p1, p2>> Pmax=? [F<=3 x = 2 & y = 2]  expect 0.25
"""


def test_formulas_are_expanded_before_module_renaming(tmp_path: Path) -> None:
    from scmgc.verify.check import check as verify

    game = load_game(_write(tmp_path, RENAMED_FORMULA))
    assert print_expr(game.module("c").commands[0].guard) == "not_done"
    assert print_expr(game.module("c2").commands[0].guard) == "!(y = N)"
    result = verify(game)
    assert result.stats.states == 9
    assert [r.value for r in result.results] == [pytest.approx(1.0), pytest.approx(0.25)]
