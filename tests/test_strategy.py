"""Memoryless strategy synthesis (scmgc.verify.strategy): every exported strategy is followed in
the Markov chain / MDP it induces, and the value that achieves is computed independently (dense
numpy linear solves, the opponents' memoryless strategies enumerated) and compared with the
engine's value."""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from scmgc.frontend import load_game
from scmgc.prism_import import load_model, parse_model, parse_properties
from scmgc.verify import Unsupported, explore
from scmgc.verify.strategy import Strategy, select_property, synthesize, write_strategy

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT.parent / "shared" / "reference" / "prism-games-tests"
needs_reference = pytest.mark.usefixtures("shared_reference")  # fails, naming the path, where it is absent

TRAP = """mdp
module trap
  s : [0..2] init 0;
  [stay] s=0 -> (s'=0);                        // keeps every value: the end-component trap
  [go]   s=0 -> 0.5 : (s'=1) + 0.5 : (s'=0);
  [done] s=1 -> (s'=2);
  [end]  s=2 -> true;
endmodule
rewards "steps"
  [go] true : 1;
endrewards
rewards "prize"
  [done] true : 5;
endrewards
"""


# --- independent evaluation -------------------------------------------------------------------


def reach_probability(T: np.ndarray, target: np.ndarray) -> np.ndarray:
    """P[F target] in the Markov chain T (dense, row-stochastic): graph search, then one solve."""
    can = target.copy()
    while True:
        new = can | ((T > 0) @ can)
        if (new == can).all():
            break
        can = new
    x = target.astype(float)
    m = can & ~target
    A = np.eye(m.sum()) - T[np.ix_(m, m)]
    x[m] = np.linalg.solve(A, T[np.ix_(m, target)].sum(axis=1))
    return x


def expected_total(T: np.ndarray, reward: np.ndarray, stop: np.ndarray, steps: int = 2000) -> np.ndarray:
    """Expected reward collected before ``stop`` (``reward`` per state, of the chosen choice)."""
    x = np.zeros(len(T))
    for _ in range(steps):
        x = np.where(stop, 0.0, reward + T @ x)
    return x


def chosen_choices(strategy: Strategy, explored, side: int) -> dict[int, int]:
    """Turn-based: each state's chosen choice (global index) of ``side``."""
    out = {}
    for r in range(len(strategy.row_state)):
        if strategy.row_side[r] == side:
            s = int(strategy.row_state[r])
            assert strategy.row_prob[r] == 1.0
            out[s] = int(explored.choice_offsets[s] + strategy.row_choice[r])
    return out


def follow(explored, choice_of_state: dict[int, int]) -> np.ndarray:
    P = explored.matrix.toarray()
    return np.array([P[choice_of_state[s]] for s in range(explored.n_states)])


def load_reference(relative: str, props: str):
    game = load_model(REFERENCE / relative)
    return explore(game), parse_properties(props, game)


# --- turn-based games and MDPs ------------------------------------------------------------------


@needs_reference
def test_smg_strategy_achieves_the_value_against_every_opponent():
    explored, (prop,) = load_reference("smgs/smg_example.prism", "<<1>> Pmax=? [ F c=2 ]")
    strategy = synthesize(explored, prop)
    target = explored.evaluate(parse_properties("c=2", explored.game)[0].formula).astype(bool)
    assert strategy.coalition == ("p1",) and strategy.opponents == ("p2",)
    assert strategy.decisions(0) == {"p1": {"send2": 1.0}}  # not the restart self-loop, also of value 1
    mine = chosen_choices(strategy, explored, 0)
    theirs = chosen_choices(strategy, explored, 1)
    counter = follow(explored, {**mine, **theirs})
    assert reach_probability(counter, target) == pytest.approx(strategy.values, abs=1e-6)
    others = sorted(set(range(explored.n_states)) - set(mine))
    options = [range(explored.choice_offsets[s], explored.choice_offsets[s + 1]) for s in others]
    worst = min(reach_probability(follow(explored, {**mine, **dict(zip(others, pick))}), target)[0]
                for pick in itertools.product(*options))
    assert worst == pytest.approx(1.0, abs=1e-6) and strategy.values[0] == pytest.approx(1.0)


TRAP_CASES = {  # property: (value in s=0, the choice in s=0, how to check it)
    "Pmax=? [ F s=1 ]": (1.0, "go", "reach"),
    "Pmin=? [ F s=1 ]": (0.0, "stay", "reach"),
    'R{"prize"}max=? [ C ]': (5.0, "go", "prize"),
    'R{"steps"}min=? [ F s=1 ]': (2.0, "go", "steps"),
    "Pmin=? [ G s!=1 ]": (0.0, "go", "globally"),
}


@pytest.mark.parametrize("text", TRAP_CASES)
def test_mdp_end_component_trap(text):
    value, action, check = TRAP_CASES[text]
    game = parse_model(TRAP)
    explored = explore(game)
    assert explored.action_names[explored.choice_action[0]] == "stay"  # a naive first optimal choice loops
    strategy = synthesize(explored, parse_properties(text, game)[0])
    assert strategy.values[0] == pytest.approx(value)
    assert strategy.decisions(0) == {"*": {action: 1.0}}
    T = follow(explored, chosen_choices(strategy, explored, 0))
    s = explored.states[:, 0]
    if check == "reach":
        assert reach_probability(T, s == 1)[0] == pytest.approx(value, abs=1e-9)
    elif check == "globally":
        assert 1.0 - reach_probability(T, s == 1)[0] == pytest.approx(value, abs=1e-9)
    elif check == "prize":
        assert expected_total(T, np.where(s == 1, 5.0, 0.0), np.zeros(3, bool))[0] == pytest.approx(5.0)
    else:
        assert reach_probability(T, s == 1)[0] == pytest.approx(1.0)
        assert expected_total(T, np.where(s == 0, 1.0, 0.0), s == 1)[0] == pytest.approx(2.0)


def test_bounded_objectives_are_refused():
    game = parse_model(TRAP)
    for text in ("Pmax=? [ F<=3 s=1 ]", 'R{"steps"}min=? [ C<=2 ]', 'R{"prize"}max=? [ I=2 ]'):
        with pytest.raises(Unsupported, match="step counter"):
            synthesize(explore(game), parse_properties(text, game)[0])


# --- concurrent games ---------------------------------------------------------------------------


def mixed_against_every_column(strategy: Strategy, explored, target: np.ndarray, avoid: np.ndarray) -> float:
    """The least P[!avoid U target] from the initial state over the opponents' memoryless pure
    strategies, the coalition playing its exported mixed strategy (two-player csg)."""
    acts = explored.player_actions
    joint = {(s, tuple(explored.choice_joint[c])): c for s in range(explored.n_states)
             for c in range(explored.choice_offsets[s], explored.choice_offsets[s + 1])}
    P = explored.matrix.toarray()
    mine = [{acts[0].index(a): p for a, p in strategy.decisions(s)["player1"].items()}
            for s in range(explored.n_states)]
    worst = 1.0
    for columns in itertools.product(range(len(acts[1])), repeat=explored.n_states):
        T = np.array([sum(p * P[joint[s, (a, columns[s])]] for a, p in mine[s].items())
                      for s in range(explored.n_states)])
        T[avoid] = np.eye(explored.n_states)[avoid]  # leaving the until's left side ends the play
        worst = min(worst, reach_probability(T, target)[explored.initial[0]])
    return worst


RPS_CASES = {  # property: (value, target, avoid) of the independent check; None: X (one step)
    "<<player1>> Pmax=? [ win!=2 U win=1 ]": (0.5, "win=1", "win=2"),
    "<<player1>> Pmax=? [ X !(win=1|win=2) ]": (1 / 3, None, None),
    "<<player1>> Pmax=? [ F win=1 ]": (1.0, "win=1", "false"),  # all rows tie: a fixed one would loop
}


@needs_reference
@pytest.mark.parametrize("text", RPS_CASES)
def test_rock_paper_scissors_mixed_strategies(text):
    value, target, avoid = RPS_CASES[text]
    explored, (prop,) = load_reference("csgs/zerosum/rps2.prism", text)
    strategy = synthesize(explored, prop)
    s0 = int(explored.initial[0])
    assert strategy.values[s0] == pytest.approx(value, abs=1e-6)
    assert strategy.guaranteed[s0] == pytest.approx(value, abs=1e-6) and not strategy.notes
    decisions = strategy.decisions(s0)
    assert decisions["player1"] == pytest.approx({"r1": 1 / 3, "p1": 1 / 3, "s1": 1 / 3}, abs=1e-6)
    assert decisions["player2"] == pytest.approx({"r2": 1 / 3, "p2": 1 / 3, "s2": 1 / 3}, abs=1e-6)
    assert strategy.randomised
    if target is not None:
        def states(text: str) -> np.ndarray:
            return explored.evaluate(parse_properties(text, explored.game)[0].formula).astype(bool)
        worst = mixed_against_every_column(strategy, explored, states(target), states(avoid))
        assert worst == pytest.approx(value, abs=1e-6)


# --- a two-robot spec, both players in the coalition ---------------------------------------------


@pytest.fixture(scope="module")
def listing():
    game = load_game(ROOT / "examples" / "refinement" / "small_listing.scmg")
    return explore(game), select_property(game.properties, "P1")


def test_joint_strategy_of_both_robots_reaches_the_goal(listing):
    explored, prop = listing
    strategy = synthesize(explored, prop)
    assert strategy.coalition == ("player1", "player2") and strategy.opponents == ()
    assert not strategy.randomised and (strategy.row_prob == 1.0).all()
    assert len(strategy.row_state) == explored.n_states == 81
    s0 = int(explored.initial[0])
    [(decider, dist)] = strategy.decisions(s0).items()
    assert decider == "*" and len(dist) == 1 and next(iter(dist)).endswith("2") and "," in next(iter(dist))
    goal = explored.evaluate(prop.formula.path.operand).astype(bool)
    T = follow(explored, chosen_choices(strategy, explored, 0))
    assert reach_probability(T, goal)[s0] == pytest.approx(1.0)


def test_json_and_csv_export(listing, tmp_path):
    explored, prop = listing
    strategy = synthesize(explored, prop)
    write_strategy(strategy, tmp_path / "s.json")
    write_strategy(strategy, tmp_path / "s.csv")
    data = json.loads((tmp_path / "s.json").read_text())
    assert data["format"] == "scmgc-strategy/1" and data["memoryless"] and data["objective"] == "max"
    assert data["variables"] == ["r1_x", "r1_y", "r2_x", "r2_y"] and len(data["states"]) == 81
    first = data["states"][data["initial"][0]]
    assert first["state"] == {"r1_x": 0, "r1_y": 0, "r2_x": 2, "r2_y": 2} and first["value"] == 1.0
    assert [a["probability"] for a in first["actions"]] == [1.0]
    rows = list(csv.reader((tmp_path / "s.csv").open()))
    assert rows[0] == ["state", "r1_x", "r1_y", "r2_x", "r2_y", "value", "settled", "player", "side", "action",
                       "choice", "probability"]
    assert len(rows) == 82 and rows[1][7:9] == ["*", "coalition"]
    with pytest.raises(Exception, match=r"\*\.json or \*\.csv"):
        write_strategy(strategy, tmp_path / "s.txt")
