"""Runtime checks at scale (scmgc/runtime_check.py, docs/verification.md "Runtime verification at
scale"): the robot-pair reduction gives the plain product's value on runtime models small enough
for the product, refuses with its reason where a condition fails (the plain product answers), and
the k-step model (scmgc/passes/step_counter.py) is what PRISM-games is given."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from scmgc.frontend import load_game
from scmgc.passes.runtime_snapshot import at_runtime
from scmgc.passes.step_counter import with_step_counter
from scmgc.pipeline import check_model
from scmgc.property_selection import properties_from_text
from scmgc.runtime_check import PAIRS, SINGLES, Reduced, Refused, reduce_property
from scmgc.verify import check_explored, explore

ROOT = Path(__file__).resolve().parent.parent

SPEC = '''scmg runtime_{n}
targets csg
layout tiny = """
  ......
  .x..x.
  ..gg..
"""
kinematics heading
{robots}
{forbid}
cost collision limit 0
label loaded_at_goal = any r: at(r, goal) and carrying(r)
safety S1: <<*>> Pmax=? [F collision]
model {{ keep position, heading, load; drop requests, shelves }}
'''


def write_case(tmp_path: Path, robots: list[tuple[int, int, str]], forbid: str = "",
               variables=None) -> tuple[Path, Path]:
    """A heading spec with len(robots) robots starting at random, and a snapshot placing them."""
    spec = tmp_path / "spec.scmg"
    spec.write_text(SPEC.format(n=len(robots), forbid=forbid,
                                robots="\n".join(f"robot r{i + 1} at random" for i in range(len(robots)))))
    snapshot = tmp_path / "snapshot.json"
    data = {"robots": {f"r{i + 1}": {"x": x, "y": y, "heading": h, "load": 0} for i, (x, y, h) in enumerate(robots)}}
    if variables:
        data["variables"] = variables
    snapshot.write_text(json.dumps(data))
    return spec, snapshot


def plain_value(game, k: int) -> float:
    """The property's value on the product explored k steps deep (the unreduced path)."""
    return check_explored(explore(game, depth=k))[0].value


# (robots (x, y, heading), k, swap flags in the snapshot, value, what decides it)
REDUCED = [
    ([(0, 0, "right"), (1, 0, "left")], 1, None, 1.0, "r1 and r2 can be in one cell at step 1"),
    ([(0, 0, "up"), (5, 0, "up")], 2, None, 0.0, "no pair of the 2 robots can collide within 2 steps"),
    ([(0, 0, "up"), (5, 0, "up")], 4, None, 1.0, "r1 and r2 can be in one cell at step 4"),
    # 4 cells apart (within 2k), facing away: each must turn twice before closing in
    ([(1, 0, "left"), (5, 0, "right")], 3, None, 0.0, "no pair of the 2 robots can collide within 3 steps"),
    ([(1, 0, "right"), (5, 0, "left")], 2, None, 1.0, "r1 and r2 can be in one cell at step 2"),
    ([(0, 0, "left"), (5, 0, "right"), (0, 2, "down")], 2, None, 0.0,
     "no pair of the 3 robots can collide within 2 steps"),
    ([(0, 0, "left"), (5, 0, "right"), (0, 2, "up")], 2, None, 1.0, "r1 and r3 can be in one cell at step 2"),
    ([(0, 0, "down"), (5, 2, "up"), (2, 0, "left")], 2, None, 1.0, "r1 and r3 can be in one cell at step 2"),
    ([(0, 0, "up"), (5, 0, "up")], 0, None, 0.0, "no pair of the 2 robots can collide within 0 steps"),
    ([(0, 0, "up"), (5, 0, "up")], 0, {"swap_r1_r2": True}, 1.0, "a swap flag is set in the snapshot"),
]


@pytest.mark.parametrize("robots, k, swaps, value, detail", REDUCED)
def test_the_pair_reduction_gives_the_products_value(tmp_path, robots, k, swaps, value, detail):
    spec, snapshot = write_case(tmp_path, robots, variables=swaps)
    game = at_runtime(load_game(spec), snapshot, k)
    answer = reduce_property(game, game.properties[0])
    assert isinstance(answer, Reduced), answer
    assert (answer.value, answer.reduction, answer.detail) == (value, PAIRS, detail)
    assert plain_value(game, k) == value


# (robots, k, property, value, what decides it): targets made of one-robot conditions
SINGLE = [
    # down onto the shelf (1), lift it (2), down (3), turn east (4), onto the goal (2, 2) (5)
    ([(1, 0, "down"), (5, 0, "up")], 4, "<<*>> Pmax=? [F loaded_at_goal]", 0.0,
     "no robot of the 2 can reach the target within 4 steps"),
    ([(1, 0, "down"), (5, 0, "up")], 5, "<<*>> Pmax=? [F loaded_at_goal]", 1.0, "r1 can reach the target at step 5"),
    ([(0, 0, "up"), (5, 0, "left"), (5, 2, "up")], 2, "<<*>> Pmax=? [F r1.x = 3 | r3.y = 0]", 1.0,
     "r3 can reach the target at step 2"),
    ([(0, 0, "up"), (5, 0, "left"), (5, 2, "up")], 1, "<<*>> Pmax=? [F r1.x = 3 | r3.y = 0]", 0.0,
     "no robot of the 3 can reach the target within 1 step"),
    ([(3, 0, "up"), (5, 0, "left")], 1, "<<*>> Pmax=? [F r1.x = 3]", 1.0, "r1 is in the target in the snapshot"),
    ([(3, 0, "up"), (5, 0, "left")], 1, "<<1, 2>> Pmax=? [F r2.x = 3]", 0.0,  # players by index
     "no robot of the 2 can reach the target within 1 step"),
]


@pytest.mark.parametrize("robots, k, text, value, detail", SINGLE)
def test_the_single_robot_reduction_gives_the_products_value(tmp_path, robots, k, text, value, detail):
    spec, snapshot = write_case(tmp_path, robots)
    game = at_runtime(properties_from_text(spec, load_game(spec), (text,), {}), snapshot, k)
    answer = reduce_property(game, game.properties[0])
    assert isinstance(answer, Reduced), answer
    assert (answer.value, answer.reduction, answer.detail) == (value, SINGLES, detail)
    assert plain_value(game, k) == value


TWO = [(0, 0, "right"), (5, 2, "left")]
# (snapshot robots, forbid rule, property, why the reduction refuses)
REFUSED = [
    (TWO, "", "<<r1>> Pmax=? [F collision]", "the coalition is not every player"),
    (TWO, "", "<<*>> Pmin=? [F collision]", "not a Pmax=? query"),
    (TWO, "", "<<*>> Pmax=? [F r1.x = r2.x]", "does not read exactly one robot's variables"),
    (TWO, "", "<<*>> Pmax=? [G !collision]", "not a probability of F<=k"),
    (TWO, "", "<<1>> Pmax=? [F collision]", "the coalition is not every player"),
    (TWO, "", "<<*>> Pmax=? [F r1.x = 0 | P>0.5 [X r2.x = 0]]", "not a condition on the state's variables"),
    (TWO, "forbid r1.forward when r2.x = 4", "<<*>> Pmax=? [F collision]", "reads r2_x, not only its own variables"),
    (None, "", "<<*>> Pmax=? [F collision]", "several initial states"),  # --horizon without --init
]


@pytest.mark.parametrize("robots, forbid, text, reason", REFUSED)
def test_outside_its_conditions_the_plain_product_answers(tmp_path, robots, forbid, text, reason):
    spec, snapshot = write_case(tmp_path, TWO, forbid)
    snapshot = snapshot if robots else None
    row = check_model(spec, snapshot=snapshot, horizon=2, texts=(text,)).rows[0]
    assert row.reduction == "none" and reason in row.reduction_note, row.reduction_note
    assert row.value is not None and row.unsupported is None
    game = at_runtime(properties_from_text(spec, load_game(spec), (text,), {}), snapshot, 2)
    refused = reduce_property(game, game.properties[0])
    assert isinstance(refused, Refused) and f"plain product: {refused.reason}" == row.reduction_note


def states_within(tmp_path: Path, robot: tuple[int, int, str], t: int) -> int:
    """How many states one robot alone reaches in at most t steps (the explorer, on a one-robot spec)."""
    folder = tmp_path / f"alone-{robot[0]}-{robot[1]}-{robot[2]}-{t}"
    folder.mkdir()
    spec, snapshot = write_case(folder, [robot])
    spec.write_text(spec.read_text().replace("safety S1: <<*>> Pmax=? [F collision]\n", ""))
    return explore(at_runtime(load_game(spec), snapshot, None), depth=t).n_states


def test_check_reports_the_reduction_and_the_states_it_explored(tmp_path):
    robots = [(0, 0, "right"), (5, 0, "left"), (0, 2, "down")]
    spec, snapshot = write_case(tmp_path, robots)
    report = check_model(spec, snapshot=snapshot, horizon=3)
    row = report.to_json()["properties"][0]
    assert row["value"] == 1.0 and row["satisfied"] is False
    # each robot's states at steps 0..3 (it has a stay action: those reached within t steps)
    states = sum(states_within(tmp_path, r, t) for r in robots for t in range(4))
    assert row["reduction"] == {"name": PAIRS, "states": states, "note": "r1 and r2 can be in one cell at step 3"}
    assert report.states is None  # no product was explored
    line = f"reduction (S1): {PAIRS}, {states} states explored; r1 and r2 can be in one cell at step 3"
    assert line in report.table()


@pytest.mark.parametrize("robots, k", [([(0, 0, "right"), (5, 0, "left")], 2),
                                       ([(0, 0, "up"), (5, 0, "up")], 3),
                                       ([(0, 0, "left"), (5, 0, "right"), (0, 2, "up")], 2)])
def test_the_step_counter_model_is_the_k_step_model(tmp_path, robots, k):
    spec, snapshot = write_case(tmp_path, robots)
    game = at_runtime(load_game(spec), snapshot, k)
    counted = explore(with_step_counter(game, k))  # every reachable state: the counter stops it
    assert set(counted.states[:, -1].tolist()) == set(range(k + 1))
    assert check_explored(counted)[0].value == plain_value(game, k) == reduce_property(game, game.properties[0]).value


@pytest.mark.external
def test_prism_games_gets_the_k_step_model_and_gives_the_reduced_value(tmp_path):
    from scmgc.engines.prism_games import find_prism_games

    if find_prism_games() is None:
        pytest.skip("prism-games is not installed")
    for k, value in ((2, 0.0), (3, 1.0)):
        spec, snapshot = write_case(tmp_path, [(0, 0, "right"), (5, 0, "left")])
        report = check_model(spec, snapshot=snapshot, horizon=k, engine="prism-games")
        game = at_runtime(load_game(spec), snapshot, k)
        assert report.rows[0].value == reduce_property(game, game.properties[0]).value == value
        assert report.states == explore(with_step_counter(game, k)).n_states  # not the whole reachable model


# benchmarks/runtime_verification.py on rware-small-4ag: (snapshot, k) -> (S1@k, F1@k). Worked out by
# hand: "spread" has r1 and r2 nine cells apart facing each other on the top row (they meet at
# step 5); "spread-facing-out" the same corners facing the walls; "loaded-near-goal" a loaded r1
# two cells above a goal, facing it, 12 cells from the nearest robot, the others 9 or more apart.
SMALL_4AG = {("aisle-bunched", 3): (1, 0), ("aisle-bunched", 10): (1, 0), ("aisle-row-up", 3): (1, 0),
             ("aisle-row-up", 10): (1, 0), ("loaded-near-goal", 3): (0, 1), ("loaded-near-goal", 10): (1, 1),
             ("spread-facing-out", 3): (0, 0), ("spread-facing-out", 10): (1, 0), ("spread", 3): (0, 0),
             ("spread", 10): (1, 0)}


@pytest.mark.benchmark
def test_the_benchmark_answers_every_small_4ag_snapshot():
    import subprocess
    import sys

    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "runtime_verification.py"), "--no-prism",
                          "--specs", "rware-small-4ag", "--horizons", "3", "10", "--repeats", "1"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert "Traceback" not in run.stderr, run.stderr
    rows = [line.split(" | ") for line in run.stdout.splitlines() if line.startswith("| rware-small-4ag")]
    got = {(r[1], int(r[3])): (int(r[4].split()[0]), int(r[5].split()[0])) for r in rows}
    assert got == SMALL_4AG
    assert all("robot pairs" in r[4] and "single robots" in r[5] for r in rows)
