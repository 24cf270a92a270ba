"""``--sound``: lower and upper bounds that contain the exact value and are at most 1e-8 apart,
on mdp, smg and csg models. Exact values come from hand derivations (the fixtures' comments),
PRISM-games' published results where they are exact (finite horizons, rational answers), and
an exact rational solver (``tests/exact_reference.py``) that shares none of the engine's
numerics; the test below checks that solver against the hand and published values too."""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from scmgc import models
from scmgc.cli import main
from scmgc.ir.expr import LabelRef
from scmgc.prism_import import parse_properties
from scmgc.verify import explore
from scmgc.verify.check import check_explored
from scmgc.verify.properties import Evaluator
from scmgc.verify.results import interval_verdict
from scmgc.verify.sound import Precision

FIXTURES = Path(__file__).parent / "fixtures"
CASE_STUDIES = FIXTURES / "prism_games_case_studies"
REFERENCE = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "prism-games-tests"
PRECISION = 1e-8


def _load_exact():
    """tests/exact_reference.py (the suite imports test modules by path, not as a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("exact_reference", Path(__file__).parent / "exact_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


exact = _load_exact()
#: Values known to 12 digits (PRISM-games' published ones) may be off by half a unit of the last.
DIGITS_12 = 5e-13
ROOT2 = math.sqrt(2)

# (model, constants, property, exact value)
CASES = [
    # mdp: an end component {0, 1}; iterating from 1 stays at 1 there
    ("mdp/end_component.prism", {}, 'Pmax=? [ F "win" ]', 3 / 5),
    ("mdp/end_component.prism", {}, 'Pmin=? [ F "win" ]', 0.0),
    ("mdp/end_component.prism", {}, 'Pmin=? [ G !"win" ]', 2 / 5),
    ("mdp/end_component.prism", {}, 'Pmax=? [ X "win" ]', 1 / 2),
    ("mdp/end_component.prism", {}, 'Pmax=? [ F<=3 "win" ]', 3 / 10 + 1 / 2 * 1 / 2),  # swap, try; or try, gamble
    # csg: the repeated game of value 2 - sqrt(2), with and without p1's stay action
    ("csg/stay_or_gamble.prism", {}, '<<p1>> Pmax=? [ F "won" ]', 2 - ROOT2),
    ("csg/stay_or_gamble.prism", {}, '<<p2>> Pmin=? [ F "won" ]', 2 - ROOT2),
    ("csg/stay_or_gamble.prism", {}, '<<p2>> Pmax=? [ G !"won" ]', ROOT2 - 1),
    ("csg/stay_or_gamble.prism", {"can_stay": "true"}, '<<p1>> Pmax=? [ F "won" ]', 2 - ROOT2),
    ("csg/stay_or_gamble.prism", {"can_stay": "true"}, '<<p2>> Pmin=? [ F "won" ]', 2 - ROOT2),
    ("csg/stay_or_gamble.prism", {"can_stay": "true"}, '<<p2>> Pmax=? [ G !"won" ]', ROOT2 - 1),
    ("csg/stay_or_gamble.prism", {"can_stay": "true"}, '<<p1>> Pmax=? [ F<=1 "won" ]', 1 / 2),
    # csg: the road (9/10) beats the icy hut (value 1/2, no optimal strategy, iteration closes
    # like 1/(2k)): only the initial state's bounds must meet, the hut's never do
    ("csg/icy_hide_or_run.prism", {}, '<<p1>> Pmax=? [ F "home" ]', 9 / 10),
    ("csg/icy_hide_or_run.prism", {}, '<<p2>> Pmin=? [ F "home" ]', 9 / 10),
    ("csg/icy_hide_or_run.prism", {}, '<<p2>> Pmax=? [ G !"home" ]', 1 / 10),
    # csg: hide-or-run, the value 1 is limit-sure only; F<=k is k/(k+1)
    ("csg/hide_or_run.prism", {}, '<<p1>> Pmax=? [ F "home" ]', 1.0),
    ("csg/hide_or_run.prism", {}, '<<p1>> Pmax=? [ F<=4 "home" ]', 4 / 5),
    ("csg/hide_or_run.prism", {}, '<<p1>> Pmax=? [ X "home" ]', 1 / 2),
    ("csg/hide_or_run.prism", {}, '<<p2>> Pmax=? [ G !"home" ]', 0.0),
    # rewards: a needs 3 forward moves that succeed with probability 0.8 each, whatever b does
    ("csg/grid_crossing.prism", {}, '<<a>> R{"timeA"}min=? [ F "goalA" ]', 3 / 0.8),
    ("csg/grid_crossing.prism", {}, '<<b>> R{"timeA"}max=? [ F "goalA" ]', 3 / 0.8),
    ("csg/grid_crossing.prism", {"N": "3", "slip": "0.1"}, '<<a>> R{"timeA"}min=? [ F "goalA" ]', 2 / 0.9),
    ("csg/grid_crossing.prism", {}, '<<a>> R{"timeA"}min=? [ F "goalB" ]', math.inf),  # b may steer for ever
    ("csg/hide_or_run.prism", {}, '<<p1>> R{"steps"}min=? [ F "home" ]', math.inf),  # home only limit-surely
    ("csg/hide_or_run.prism", {}, '<<p1>> R{"steps"}min=? [ C<=3 ]', 1.0),
    # R[C], R[Fc]: bounded as the R[F T] of the same value (T: the target and where nothing more can be earned)
    ("csg/grid_crossing.prism", {}, '<<a>> R{"timeA"}min=? [ C ]', 3 / 0.8),
    ("csg/grid_crossing.prism", {}, '<<b>> R{"timeA"}max=? [ C ]', 3 / 0.8),
    ("csg/grid_crossing.prism", {"N": "3", "slip": "0.1"}, '<<a>> R{"timeA"}min=? [ Fc "goalA" ]', 2 / 0.9),
    ("csg/grid_crossing.prism", {}, '<<a>> R{"timeA"}min=? [ Fc "goalB" ]', 3 / 0.8),  # b keeps off its goal
    ("csg/hide_or_run.prism", {}, '<<p1>> R{"steps"}max=? [ C ]', 1.0),  # p2 throws at once
    ("csg/hide_or_run.prism", {}, '<<p1>> R{"steps"}min=? [ Fc "home" ]', 1.0),
    ("mdp/total_reward.prism", {}, 'R{"cost"}min=? [ C ]', 12 / 5),
    ("mdp/total_reward.prism", {}, 'R{"cost"}max=? [ C ]', 5.0),
    ("mdp/total_reward.prism", {}, 'R{"cost"}min=? [ Fc "two" ]', 12 / 5),
    ("mdp/total_reward.prism", {}, 'R{"cost"}max=? [ Fc "two" ]', 4.0),
    # csg case study with a finite horizon: PRISM-games' result is exact to its 12 digits
    ("prism_games_case_studies/jamming4.prism", {"slots": "5"}, '<<user>> Pmax=? [ F sent>=slots/2 ]', 0.632270470262),
    ("prism_games_case_studies/jamming4.prism", {"slots": "5"}, '<<user>> Pmin=? [ G sent<slots/2 ]',
     1 - 0.632270470262),
]

# Turn-based games of PRISM-games' test suite (../shared/reference): published rational results.
REFERENCE_CASES = [
    ("smgs/smg_example.prism", '<<1>> Pmax=? [ F c=2 ]', 1.0),
    ("smgs/smg_example.prism", '<<1>> Pmin=? [ F c=2 ]', 0.0),
    ("smgs/smg_example.prism", '<<1>> Pmax=? [ F (h=2 & c=0) ]', 0.15),
    ("smgs/smg_example.prism", '<<2>> Pmin=? [ F (h=2 & c=0) ]', 0.15),
    ("smgs/smg_example.prism", '<<1>> Pmin=? [ G !(h=2 & c=0) ]', 0.85),
    ("smgs/smg_example.prism", '<<1,2>> Pmax=? [ F (h=2 & c=0) ]', 1.0),
    ("smgs/smg_example.prism", '<<1>> Pmax=? [ F<=3 c=2 ]', 0.9775),
    ("smgs/game.prism", '<<p1>> Pmax=? [ F t=1 ]', 0.2),
    ("smgs/coins.prism", '<<1,2>> Pmax=? [ F "correct" ]', 0.25),
    ("smgs/coins.prism", '<<2,3>> Pmax=? [ F "correct" ]', 0.75),
    ("smgs/coins.prism", '<<1>> Pmax=? [ F "correct" ]', 0.25),
    ("csgs/zerosum/rps2.prism", '<<player1>> Pmax=? [ win!=2 U win=1 ]', 0.5),
    ("csgs/zerosum/rps2.prism", '<<player1>> Pmax=? [ F<=2 win=1 ]', 5 / 9),
    ("csgs/zerosum/rps2.prism", '<<player1>> Pmax=? [ X !(win=1|win=2) ]', 1 / 3),
    ("smgs/rewards/mdp_rewards.nm", 'R{"a"}max=? [ F s=2 ]', 17.0),
    ("smgs/rewards/mdp_rewards.nm", 'R{"a"}max=? [ F s>2 ]', 39.0),
    ("smgs/rewards/mdp_rewards.nm", 'R{"a"}min=? [ F s=2 ]', 14.0),
    ("smgs/rewards/mdp_rewards.nm", 'R{"a"}min=? [ F s>2 ]', 25.0),
    ("smgs/rewards/mdp_rewards.nm", 'R{"a"}max=? [ C<=3 ]', 28.0),
    ("smgs/rewards/mdp_rewards.nm", 'R{"a"}min=? [ I=2 ]', 5.75),
    # R[C]: published in the props file (commented out there); R[Fc] of game.prism by hand: each
    # step costs 1 until t>0; p1 (s=0,2,4) may go on, p2 (s=1,3,5) may end: 2 / 1 / 6 steps
    ("smgs/rewards/mdp_rewards.nm", 'R{"a"}max=? [ C ]', 39.0),
    ("smgs/rewards/mdp_rewards.nm", 'R{"a"}min=? [ C ]', 25.0),
    ("smgs/rewards/mdp_rewards.nm", 'R{"b"}min=? [ C ]', math.inf),
    ("smgs/rewards/game.prism", '<<p1>> Rmax=? [ Fc t>0 ]', 2.0),
    ("smgs/rewards/game.prism", '<<p1>> Rmin=? [ Fc t>0 ]', 1.0),
    ("smgs/rewards/game.prism", '<<p1,p2>> Rmax=? [ Fc t>0 ]', 6.0),
    ("smgs/rewards/game.prism", '<<p1>> Rmax=? [ C ]', math.inf),  # t>0 costs 1 for ever
]
#: A test that reads PRISM-games' suite fails, naming the path, where ../shared is missing (never skips).
needs_reference = pytest.mark.usefixtures("shared_reference")


def sound_result(path: Path, constants: dict, prop: str, precision: float = PRECISION):
    game, _, _ = models.load_for_check(path, None, constants)
    result = check_explored(explore(game), parse_properties(prop, game), sound=Precision(precision))[0]
    assert result.unsupported is None, result.unsupported
    return result


def assert_contains(result, value: float, slack: float = 0.0):
    lo, hi = result.interval
    if math.isinf(value):
        assert lo == hi == result.value == value
        return
    assert hi - lo <= PRECISION
    assert lo - slack <= value <= hi + slack, (result.interval, value)
    assert result.value == pytest.approx(value, abs=PRECISION)


@pytest.mark.parametrize("model, constants, prop, value", CASES, ids=[f"{m}:{p}" for m, _, p, _ in CASES])
def test_interval_contains_the_exact_value(model, constants, prop, value):
    slack = DIGITS_12 if "case_studies" in model else 1e-15
    assert_contains(sound_result(FIXTURES / model, constants, prop), value, slack)


@needs_reference
@pytest.mark.parametrize("model, prop, value", REFERENCE_CASES, ids=[f"{m}:{p}" for m, p, _ in REFERENCE_CASES])
def test_interval_contains_prism_games_published_value(model, prop, value):
    assert_contains(sound_result(REFERENCE / model, {}, prop), value, 1e-15)


# --- the exact solver: checked against the published values, then the reference of the grid ---

def _exact_turn_based(path: Path, constants: dict, coalition: set[int], target, maximise: bool, avoid=None):
    """Exact ``<<coalition>> Pmax|Pmin [!avoid U target]`` of an smg/mdp (or a csg whose columns
    are single)."""
    game, _, _ = models.load_for_check(path, None, constants)
    g = explore(game)
    ev = Evaluator(g)
    hit = exact.states_where(g, ev.truth(target))
    in_c = np.isin(g.state_player, sorted(coalition)) if g.model_type == "smg" else np.ones(g.n_states, bool)
    reacher = in_c if maximise else ~in_c
    choices = exact.choices_of(g)
    allowed = set(range(g.n_states)) if avoid is None else exact.states_where(g, ~ev.truth(avoid))
    if reacher.all() or not reacher.any():
        values = exact.mdp_reach(choices, hit, allowed, maximise=bool(reacher.all()))
    else:
        values = exact.game_reach(choices, reacher.tolist(), hit, allowed)
    return values[int(g.initial[0])]


@needs_reference
@pytest.mark.parametrize("model, coalition, label, maximise, value", [
    ("smgs/coins.prism", {0, 1}, LabelRef("correct"), True, Fraction(1, 4)),
    ("smgs/coins.prism", {1, 2}, LabelRef("correct"), True, Fraction(3, 4)),
    ("smgs/game.prism", {0}, None, True, Fraction(1, 5)),
])
def test_exact_solver_reproduces_published_values(model, coalition, label, maximise, value):
    if label is None:  # game.prism's t=1
        from scmgc.ir.expr import Binary, Lit, Ref
        label = Binary("=", Ref("t"), Lit(1))
    assert _exact_turn_based(REFERENCE / model, {}, coalition, label, maximise) == value


def test_exact_solver_on_the_end_component():
    path = FIXTURES / "mdp" / "end_component.prism"
    assert _exact_turn_based(path, {}, set(), LabelRef("win"), True) == Fraction(3, 5)
    assert _exact_turn_based(path, {}, set(), LabelRef("win"), False) == 0


# the grid crossing with slips (benchmarks/csg_zero_sum.py's family), 3 x 3, b driving straight
# on (one action: the csg is a's MDP, solved exactly in rationals)
GRID = FIXTURES / "csg" / "grid_crossing.prism"
GRID_CONSTANTS = {"N": "3", "slip": "0.1", "b_steers": "false"}


@pytest.mark.parametrize("prop, target, maximise, avoid", [
    ('<<a>> Pmax=? [ !"crash" U "goalA" ]', "goalA", True, "crash"),
    ('<<b>> Pmax=? [ F "crash" ]', "crash", False, None),  # a keeps away from b: minimises the crash
])
def test_grid_crossing_interval_contains_the_exact_value(prop, target, maximise, avoid):
    value = _exact_turn_based(GRID, GRID_CONSTANTS, set(), LabelRef(target), maximise,
                              None if avoid is None else LabelRef(avoid))
    assert 0 < value < 1
    assert_contains(sound_result(GRID, GRID_CONSTANTS, prop), float(value), 1e-15)


@pytest.mark.slow
@pytest.mark.parametrize("slip", ["0.1", "0.2"])
def test_grid_crossing_both_steering_closes_to_1e9(slip):
    """The issue's game (4 x 4, both robots steering): the bounds meet to 1e-9, bracket the
    plain engine's tight value, and bracket the value of its dual (G with the sides swapped)."""
    until = sound_result(GRID, {"slip": slip}, '<<a>> Pmax=? [ !"crash" U "goalA" ]', 1e-9)
    crash = sound_result(GRID, {"slip": slip}, '<<b>> Pmax=? [ F "crash" ]', 1e-9)
    safe = sound_result(GRID, {"slip": slip}, '<<a>> Pmax=? [ G !"crash" ]', 1e-9)
    for r in (until, crash, safe):
        assert r.interval[1] - r.interval[0] <= 1e-9
    assert safe.interval[0] == pytest.approx(1 - crash.interval[1], abs=1e-9)
    assert 0 < until.interval[0] <= until.interval[1] < 1


@pytest.mark.parametrize("model, constants, prop, published", [
    ("aloha_backoff2.prism", {"bcmax": "2", "D": "8", "q": "0.9"}, '<<usr1>>Pmax=?[F (s1=3 & t<=D)]',
     0.9809446788718071),
    ("robot_coordination2.prism", {"l": "5", "q": "0.1"}, '<<robot1>>Pmax=? [ !"crash" U "goal1" ]', 0.957776305552086),
])
def test_case_studies_agree_with_prism_games_to_its_own_precision(model, constants, prop, published):
    """PRISM-games stops at a relative change of 1e-6: its published values lie within 1e-6 of
    the certified interval (here 1e-8 wide), not necessarily inside it."""
    r = sound_result(CASE_STUDIES / model, constants, prop)
    assert r.interval[1] - r.interval[0] <= PRECISION
    assert r.interval[0] - 1e-6 <= published <= r.interval[1] + 1e-6


# --- expectations, bounds and the command line ---

def test_straddling_expect_is_undecided_and_a_clear_one_is_met_or_failed():
    """An expect's tolerance band (1e-6 relative) whose edge falls inside the interval: undecided,
    never met; clear of the interval: failed; around it: met."""
    path = FIXTURES / "csg" / "stay_or_gamble.prism"
    game, _, _ = models.load_for_check(path, None, {})
    prop = parse_properties('<<p1>> Pmax=? [ F "won" ]', game)[0]
    g = explore(game)
    v = 2 - ROOT2
    results = check_explored(g, [replace(prop, expect=e) for e in (v - 1e-6, v - 1e-5, v)], sound=Precision(1e-9))
    edge, clear, exact_value = results
    assert edge.interval[0] < v < edge.interval[1]
    assert edge.undecided and edge.satisfied is None
    assert not clear.undecided and clear.satisfied is False
    assert not exact_value.undecided and exact_value.satisfied is True


@pytest.mark.parametrize("interval, expect, verdict", [
    ((0.5, 0.5), 0.5, True),
    ((0.4999999, 0.5000001), 0.5, True),  # within the 1e-6 tolerance band
    ((0.49, 0.51), 0.5, None),  # straddles the band
    ((0.6, 0.7), 0.5, False),
    ((0.4999, 0.5), 0.5001, False),  # clear of the band
    ((0.4999, 0.5000005), 0.5, None),  # one end inside, one outside
    ((0.1, 0.2), None, None),  # nothing expected
])
def test_interval_verdicts(interval, expect, verdict):
    assert interval_verdict(interval, expect) is verdict


@pytest.mark.parametrize("bound, decided", [
    (">=0.5857864376269049", None),  # 2 - sqrt(2) in floats: inside the (1e-13 wide) interval
    (">=0.5858", False),
    (">0.5857", True),
])
def test_bounded_operator_undecided_while_the_interval_straddles_the_bound(bound, decided):
    result = sound_result(FIXTURES / "csg" / "stay_or_gamble.prism", {}, f'<<p1>> P{bound} [ F "won" ]')
    assert result.value is decided
    assert result.undecided is (decided is None)


def _cli(*args):
    return CliRunner().invoke(main, ["check", *map(str, args)])


def test_cli_sound_json_has_value_and_interval():
    out = _cli(FIXTURES / "csg" / "stay_or_gamble.prism", "--pf", '<<p1>> Pmax=? [ F "won" ]', "--sound",
               "--precision", "1e-9", "--json")
    assert out.exit_code == 0, out.output
    prop = json.loads(out.output)["properties"][0]
    lo, hi = prop["interval"]
    assert lo <= 2 - ROOT2 <= hi and hi - lo <= 1e-9 and lo <= prop["value"] <= hi
    assert prop["undecided"] is False


def test_cli_sound_table_and_unsupported_reward():
    out = _cli(FIXTURES / "csg" / "hide_or_run.prism", "--pf", '<<p1>> Pmax=? [ F<=4 "home" ]', "--pf",
               '<<p1>> R{"steps"}min=? [ F0 "home" ]', "--sound")
    assert out.exit_code == 0, out.output
    assert "[0.8, 0.8]" in out.output
    assert "unbounded reward" in out.output and "no sound upper bound" in out.output


@pytest.mark.parametrize("model, constants, prop, states", [
    ("mdp/total_reward.prism", {"can_wait": "true"}, 'R{"cost"}min=? [ C ]', "1 such state"),  # the free wait at 0
    ("mdp/total_reward.prism", {"can_wait": "true"}, 'R{"cost"}max=? [ Fc "two" ]', "1 such state"),
    ("csg/grid_crossing.prism", {}, '<<a>> R{"crashes"}max=? [ C ]', "105 such states"),  # driving apart earns nothing
])
def test_total_reward_with_an_idle_cycle_is_unsupported_with_the_reason(model, constants, prop, states):
    """A zero-reward cycle among states that could still earn: R[F T] would count staying there
    as infinite, R[C] as what was earned, so the reduction does not hold and --sound says why
    (the plain engine answers)."""
    game, _, _ = models.load_for_check(FIXTURES / model, None, constants)
    explored = explore(game)
    props = parse_properties(prop, game)
    sound, = check_explored(explored, props, sound=Precision(1e-9))
    assert sound.value is None
    assert f"idle for ever in zero-reward states that could still earn ({states})" in sound.unsupported
    plain, = check_explored(explored, props)
    assert plain.unsupported is None and plain.value is not None


@pytest.mark.parametrize("args, message", [
    (["--precision", "1e-6"], "--precision and --relative set the bounds of --sound"),
    (["--sound", "--precision", "2"], "--precision must lie strictly between 0 and 1"),
])
def test_cli_sound_bad_options_exit_2(args, message):
    out = _cli(FIXTURES / "csg" / "hide_or_run.prism", "--pf", '<<p1>> Pmax=? [ F "home" ]', *args)
    assert out.exit_code == 2, out.output
    assert message in out.output and "Traceback" not in out.output


def test_relative_precision():
    r = sound_result(FIXTURES / "mdp" / "end_component.prism", {}, 'Pmax=? [ F "win" ]')
    game, _, _ = models.load_for_check(FIXTURES / "csg" / "stay_or_gamble.prism", None, {})
    rel = check_explored(explore(game), parse_properties('<<p1>> Pmax=? [ F "won" ]', game),
                         sound=Precision(1e-6, relative=True))[0]
    lo, hi = rel.interval
    assert hi - lo <= 1e-6 * lo and lo <= 2 - ROOT2 <= hi
    assert r.interval[0] <= 0.6 <= r.interval[1]


@pytest.mark.slow
def test_plain_check_warns_when_its_digits_are_not_guaranteed():
    """Without --sound the grid crossing stops on PRISM-games' relative 1e-6: the warning gives
    the bounds a cheap certificate round found, and they contain the sound interval. The MDP's
    polished 3/5 gets no warning."""
    grid = _cli(GRID, FIXTURES / "csg" / "grid_crossing.props", "-D", "slip=0.1", "--json")
    assert grid.exit_code == 0, grid.output
    until = json.loads(grid.output)["properties"][0]
    assert "not all guaranteed" in until["warning"]
    lo, hi = (float(v) for v in until["warning"].split("[")[1].split("]")[0].split(", "))
    sound = sound_result(GRID, {"slip": "0.1"}, '<<a>> Pmax=? [ !"crash" U "goalA" ]', 1e-9)
    assert lo <= sound.interval[0] <= sound.interval[1] <= hi
    assert not (lo <= until["value"] <= hi) or max(until["value"] - lo, hi - until["value"]) > 5e-10
    mdp = _cli(FIXTURES / "mdp" / "end_component.prism", "--pf", 'Pmax=? [ F "win" ]', "--json")
    assert mdp.exit_code == 0, mdp.output
    assert "warning" not in json.loads(mdp.output)["properties"][0]


def test_bounds_hold_outside_the_initial_states_where_they_need_not_meet():
    """The icy hut (value 1/2) is not read by the property asked at the start: its bounds stay
    apart, and still contain its value."""
    game, _, _ = models.load_for_check(FIXTURES / "csg" / "icy_hide_or_run.prism", None, {})
    g = explore(game)
    formula = parse_properties('<<p1>> Pmax=? [ F "home" ]', game)[0].formula
    evaluator = Evaluator(g, sound=Precision(PRECISION))
    assert evaluator.value(formula) == pytest.approx(0.9, abs=PRECISION)
    lo, hi = evaluator._intervals[formula]
    hut = int(np.flatnonzero(g.states[:, list(g.variables).index("s")] == 1)[0])
    assert lo[hut] <= 0.5 <= hi[hut]
    assert hi[hut] - lo[hut] > 1e-3


def _hut(precision: float):
    """``<<p1>> Pmax [F "home"]`` from the icy hut, at most 1,000 sweeps (value iteration's own
    lower bound is then 1/2 - 1/2000: what closes is the optimistic lower certificate)."""
    from scmgc.verify.solve_mdp import Convergence

    game, _, _ = models.load_for_check(FIXTURES / "csg" / "icy_hide_or_run.prism", None, {"start": "1"})
    prop = parse_properties('<<p1>> Pmax=? [ F "home" ]', game)
    return check_explored(explore(game), prop, Convergence(max_iters=1000), sound=Precision(precision))[0]


@pytest.mark.parametrize("precision", [1e-4, 1e-6, 1e-7])
def test_a_state_without_an_optimal_strategy_closes_by_the_optimistic_lower_bound(precision):
    """The value 1/2 is a double root: value iteration gains like 1/(2k), the locally optimal
    strategy at 1/2 hides for ever; the one at 1/2 - precision/2 runs with probability ~precision
    and is verified to ensure that much (sound.optimistic_lower)."""
    result = _hut(precision)
    assert result.unsupported is None, result.unsupported
    lo, hi = result.interval
    assert lo <= 0.5 <= hi and hi - lo <= precision
    assert lo == pytest.approx(0.5 - precision / 2, rel=1e-9)


def test_the_optimistic_lower_bound_is_limited_by_rounding():
    """Verifying 1/2 - d needs a margin of 2 d^2 per step against rounding amplified by the 1/d
    steps spent hiding: below about 3e-8 the margin drowns, the optimistic bound does not close
    (and is not kept), and the property is unsupported with value iteration's interval after its
    1,000 sweeps (about 1/2000), never a wrong answer."""
    result = _hut(1e-8)
    found = re.search(r"did not close .*widest interval ([0-9.e-]+)", result.unsupported or "")
    assert result.value is None and found, result.unsupported
    assert float(found[1]) > 1e-4


def test_an_operator_answered_at_the_start_is_bounded_everywhere_when_a_filter_reads_it_later():
    """The first property needs the precision at the start only, so the icy hut's bounds stay
    apart; the filter that reads the same operator in the hut afterwards must get bounds that meet
    there too, not the first property's (value 1/2, within the precision, or unsupported)."""
    from scmgc.verify.solve_mdp import Convergence

    game, _, _ = models.load_for_check(FIXTURES / "csg" / "icy_hide_or_run.prism", None, {})
    props = parse_properties('<<p1>> Pmax=? [ F "home" ]\nfilter(max, <<p1>> Pmax=? [ F "home" ], s=1)', game)
    start, hut = check_explored(explore(game), props, Convergence(max_iters=1000), sound=Precision(1e-6))
    assert start.interval[0] <= 0.9 <= start.interval[1]
    assert hut.unsupported is None, hut.unsupported
    lo, hi = hut.interval
    assert lo <= 0.5 <= hi and hi - lo <= 1e-6, (lo, hi)
