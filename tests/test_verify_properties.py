"""Property values of the embedded engine on PRISM-games' examples built directly in the IR.

Expected values are PRISM-games' own (the ``// RESULT`` lines of its test suite) or exact
fractions; one table, one loader."""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction

import pytest

from scmgc.diagnostics import SpecError
from scmgc.ir import (
    Binary, Bound, Coalition, CumulativeReward, Eventually, Filter, Globally, InstantReward, LabelRef, Lit, Next, ProbOp,
    Property, ReachReward, Ref, RewardItem, RewardOp, RewardStructure, Until, disj, eq, neg,
)
from scmgc.verify import Unsupported, check
from scmgc.verify.examples import mdp_rewards, r0_bound, rps2, smg_example

MODELS = {"smg_example": smg_example, "rps2": rps2, "r0_bound": r0_bound, "mdp_rewards": mdp_rewards}


def who(*players) -> Coalition:
    return Coalition(players)


c, h, win, s = Ref("c"), Ref("h"), Ref("win"), Ref("s")
EVERYONE = Coalition((), everyone=True)

CASES = [
    # smg_example (RESULTs of smg_example.prism.props)
    ("smg_example", {"k": 0}, ProbOp(Eventually(eq(c, 2), Ref("k")), who(1), "max"), 0.0),
    ("smg_example", {"k": 1}, ProbOp(Eventually(eq(c, 2), Ref("k")), who(1), "max"), 0.85),
    ("smg_example", {"k": 3}, ProbOp(Eventually(eq(c, 2), Ref("k")), who(1), "max"), 0.9775),
    ("smg_example", {"k": 5}, ProbOp(Eventually(eq(c, 2), Ref("k")), who(1), "max"), 0.996625),
    ("smg_example", {}, ProbOp(Eventually(eq(c, 2)), who(1), "max"), 1.0),
    ("smg_example", {}, ProbOp(Eventually(eq(c, 2)), who(1), "min"), 0.0),
    ("smg_example", {}, ProbOp(Eventually(eq(c, 2), Lit(3)), who(1), "min"), 0.0),
    ("smg_example", {}, ProbOp(Globally(Binary("!=", c, Lit(2)), Lit(3)), who(1), "max"), 1.0),
    ("smg_example", {}, ProbOp(Globally(Binary("!=", c, Lit(2)), Lit(3)), who(2), "min"), 1.0),
    ("smg_example", {}, ProbOp(Eventually(Binary("&", eq(h, 2), eq(c, 0))), who(1), "max"), 0.15),
    ("smg_example", {}, ProbOp(Eventually(Binary("&", eq(h, 2), eq(c, 0))), who(2), "min"), 0.15),
    ("smg_example", {}, ProbOp(Globally(neg(Binary("&", eq(h, 2), eq(c, 0)))), who(1), "min"), 0.85),
    ("smg_example", {}, ProbOp(Eventually(Binary("&", eq(h, 2), eq(c, 0))), who(1, 2), "max"), 1.0),
    ("smg_example", {}, ProbOp(Eventually(Binary("&", eq(h, 2), eq(c, 0))), EVERYONE, "max"), 1.0),
    ("smg_example", {}, ProbOp(Eventually(eq(c, 2), Lit(5)), who(1), bound=None, optimum="max"), 0.996625),
    # nesting.prism: an inner bounded query as a state formula
    ("smg_example", {}, ProbOp(Eventually(ProbOp(Eventually(eq(c, 2), Lit(0)), who(2),
                                                 bound=Bound(">", Lit(0))),
                                          Lit(5)), who(1), "max"), 0.996625),
    # rps2 (csg): matrix games per state
    ("rps2", {}, ProbOp(Eventually(eq(win, 1)), who("player1"), "max"), 1.0),
    ("rps2", {"k": 2}, ProbOp(Eventually(eq(win, 1), Ref("k")), who("player1"), "max"), 5 / 9),
    ("rps2", {"k": 2}, ProbOp(Eventually(eq(win, 2), Ref("k")), who("player2"), "max"), 5 / 9),
    ("rps2", {}, ProbOp(Next(neg(disj(eq(win, 1), eq(win, 2)))), who("player1"), "max"), 1 / 3),
    ("rps2", {}, ProbOp(Until(Binary("!=", win, Lit(2)), eq(win, 1)), who("player1"), "max"), 0.5),
    ("rps2", {"k": 2}, RewardOp(CumulativeReward(Ref("k")), "utility1", who("player1"), "max"), 0.0),
    ("rps2", {}, ProbOp(Eventually(LabelRef("p1wins"), Lit(1)), EVERYONE, "max"), 1.0),
    ("rps2", {}, ProbOp(Eventually(LabelRef("p1wins"), Lit(1)), who(), "max"), 0.0),
    # r0-bound: the three reachability reward variants
    ("r0_bound", {}, RewardOp(ReachReward(LabelRef("t"), "zero"), "r", who(1), "max"), 3.87420489),
    ("r0_bound", {}, RewardOp(ReachReward(LabelRef("t"), "cumul"), "r", who(1), "max"), 10.0),
    ("r0_bound", {}, RewardOp(ReachReward(LabelRef("t")), "r", who(1), "max"), math.inf),
    # mdp_rewards: state + action rewards, C<=k, I=k, F, C
    ("mdp_rewards", {}, RewardOp(CumulativeReward(Lit(3)), "a", None, "max"), 28.0),
    ("mdp_rewards", {}, RewardOp(CumulativeReward(Lit(3)), "a", None, "min"), 11.25),
    ("mdp_rewards", {}, RewardOp(InstantReward(Lit(3)), "a", None, "max"), 9.625),
    ("mdp_rewards", {}, RewardOp(InstantReward(Lit(2)), "a", None, "min"), 5.75),
    ("mdp_rewards", {}, RewardOp(ReachReward(Binary(">", s, Lit(2))), "a", None, "max"), 39.0),
    ("mdp_rewards", {}, RewardOp(ReachReward(Binary(">", s, Lit(2))), "a", None, "min"), 25.0),
    ("mdp_rewards", {}, RewardOp(CumulativeReward(), "a", None, "max"), 39.0),
    ("mdp_rewards", {}, RewardOp(CumulativeReward(), "a", None, "min"), 25.0),
    # filters and bounds
    ("smg_example", {}, Filter("forall", ProbOp(Eventually(eq(c, 2)), who(1), bound=Bound(">=", Lit(1))),
                               LabelRef("init")), True),
    # ... but not where the client (player 2) may wait forever, e.g. in h=1 & c=1
    ("smg_example", {}, Filter("forall", Binary("<=>", ProbOp(Eventually(eq(c, 2)), who(1), bound=Bound(">=", Lit(1))),
                                                Binary("!=", c, Lit(1)))), True),
    ("smg_example", {}, Filter("count", eq(c, 0)), 3.0),
    ("smg_example", {}, Filter("max", ProbOp(Eventually(eq(c, 2), Lit(1)), who(1), "max"), eq(c, 0)), 0.85),
]


@pytest.mark.parametrize("model, constants, formula, expected", CASES,
                         ids=[f"{m}-{i}" for i, (m, *_rest) in enumerate(CASES)])
def test_value(model, constants, formula, expected):
    result = check(MODELS[model](), [formula], constants).results[0]
    assert result.unsupported is None, result.unsupported
    if isinstance(expected, bool):
        assert result.value is expected
    elif math.isinf(expected):
        assert result.value == expected
    else:
        assert result.value == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_exact_fraction_after_polishing():
    # 44/45 in PRISM-games' step-bounded.prism comes from a slowly converging loop; here the
    # r0-bound Fc value 10 must come out exact (the linear solve), not 9.99999...
    value = check(r0_bound(), [RewardOp(ReachReward(LabelRef("t"), "cumul"), "r", who(1), "max")]).results[0].value
    assert Fraction(value).limit_denominator(1000) == 10 and abs(value - 10) < 1e-12


@pytest.mark.parametrize("optimum", ["max", "min"])
def test_infinite_total_reward_is_detected_not_iterated(optimum):
    # structure b rewards the absorbing s=3 forever (the commented-out RESULTs: Infinity)
    result = check(mdp_rewards(), [RewardOp(CumulativeReward(), "b", None, optimum)]).results[0]
    assert result.value == math.inf


def test_zero_reward_cycle_of_a_minimiser_counts_as_never_reaching():
    # s=0 may idle forever at reward 0 or pay 5 to reach s=1; R[F] counts idling as infinite, so the
    # value is 5, where plain value iteration from 0 would say 0
    from scmgc.ir import Assignment, Command, Game, IntType, Module, RewardItem, RewardStructure, Update, Variable
    m = Module("m", (Variable("s", IntType(Lit(0), Lit(1))),), (
        Command((), eq(s, 0), (Update(Lit(1.0)),)),
        Command(("pay",), eq(s, 0), (Update(Lit(1.0), (Assignment("s", Lit(1)),)),)),
        Command((), eq(s, 1), (Update(Lit(1.0)),)),
    ))
    game = Game("idle", "mdp", modules=(m,), rewards=(RewardStructure("r", (RewardItem(Lit(True), Lit(5), ("pay",)),)),))
    assert check(game, [RewardOp(ReachReward(eq(s, 1)), "r", None, "min")]).results[0].value == 5.0
    assert check(game, [RewardOp(ReachReward(eq(s, 1), "cumul"), "r", None, "min")]).results[0].value == 0.0


def test_expect_sets_satisfied():
    prop = Property(ProbOp(Eventually(eq(c, 2), Lit(3)), who(1), "max"), expect=0.9775)
    assert check(smg_example(), [prop]).results[0].satisfied is True
    prop = Property(ProbOp(Eventually(eq(c, 2), Lit(3)), who(1), "max"), expect=0.9)
    assert check(smg_example(), [prop]).results[0].satisfied is False


def test_unknown_player_is_a_spec_error_with_hint():
    with pytest.raises(SpecError) as err:
        check(rps2(), [ProbOp(Eventually(eq(win, 1)), who("player3"), "max")])
    assert "unknown player `player3`" in str(err.value) and "player1" in str(err.value)


def test_undefined_constant_in_property_names_it():
    with pytest.raises(SpecError, match="constant `k` has no value"):
        check(smg_example(), [ProbOp(Eventually(eq(c, 2), Ref("k")), who(1), "max")])


def test_csg_reward_until_a_sure_target():
    # from win=-1 every joint action reaches win>=0 in one step, paying player 1 the
    # rock-paper-scissors payoff (negative rewards are fine when every profile stops): value 0
    first_round = ReachReward(Binary(">=", win, Lit(0)))
    value = check(rps2(), [RewardOp(first_round, "utility1", who(1), "max")]).results[0].value
    assert value == pytest.approx(0.0, abs=1e-12)
    # 1 for a win of player 1: the best it can ensure is winning w.p. 1/3 (the uniform mix)
    wins = RewardStructure("wins", tuple(RewardItem(Lit(True), Lit(1), (a, b))
                                         for a, b in (("r1", "s2"), ("p1", "r2"), ("s1", "p2"))))
    game = replace(rps2(), rewards=(wins,))
    assert check(game, [RewardOp(first_round, "wins", who(1), "max")]).results[0].value == pytest.approx(1 / 3)
    assert check(game, [RewardOp(first_round, "wins", who(2), "max")]).results[0].value == pytest.approx(1 / 3)


def test_csg_unbounded_reward_with_split_coalition_is_unsupported():
    result = check(rps2(), [RewardOp(CumulativeReward(), "utility1", who(1), "max")]).results[0]
    assert result.value is None and isinstance(result.unsupported, str) and "csg" in result.unsupported
    assert issubclass(Unsupported, SpecError)


def test_state_values_for_shields():
    from scmgc.verify import explore, state_values
    explored = explore(smg_example())
    values = state_values(explored, ProbOp(Eventually(eq(c, 2), Lit(1)), who(1), "max"))
    # states (h,c): (0,0) can send 2 now; (2,2) is there; from (1,0), (1,1), (2,0) one step is too few
    assert values.tolist() == pytest.approx([0.85, 0.0, 0.0, 0.0, 1.0])


def test_query_without_min_or_max_needs_a_model_without_choices():
    with pytest.raises(SpecError, match="write min=\\? or max=\\?"):
        check(smg_example(), [ProbOp(Eventually(eq(c, 2)))])


def test_boolean_variables_are_conditions_in_properties():
    from scmgc.prism_import import parse_model, parse_properties

    game = parse_model("mdp\nmodule m b : bool init false; c : bool init true; "
                       "[] true -> (b'=!b) & (c'=b); endmodule")
    props = parse_properties("Pmax=? [F b]; Pmin=? [G (c | b)]; Pmax=? [X !c]", game)
    assert [r.value for r in check(game, props).results] == [1.0, 1.0, 1.0]  # next: b, !c


#: A turn-based game whose R[F] value iteration converges slowly (rate 0.999 per step), with a
#: reward in the target state too (as PRISM models write `true : 1`): the minimiser in s=0 pays 1
#: a step for a 0.001 chance of moving to s=1, or 10,000 for a fair coin to the target s=2; the
#: maximiser in s=1 may go straight on (1) or loop on a fair coin (2 expected). By hand:
#: v1 = 2, v0 = 1 + 0.999 v0 + 0.001 v1, so v0 = 1000 + 2 = 1002; the minimiser with its 10,000
#: option keeps the game out of the maximiser-only case, where polishing needs no closeness.
SLOW_SMG = """smg
player p1 [a], [b] endplayer
player p2 [c], [d], [e] endplayer
module m
  s : [0..2] init 0;
  [a] s=0 -> 0.999 : true + 0.001 : (s'=1);
  [b] s=0 -> 0.5 : true + 0.5 : (s'=2);
  [c] s=1 -> (s'=2);
  [d] s=1 -> 0.5 : true + 0.5 : (s'=2);
  [e] s=2 -> true;
endmodule
rewards "cost"
  true : 1;
  [b] true : 9999;
endrewards
"""
SLOW_PROPERTIES = [('<<p1>> R{"cost"}min=? [ F s=2 ]', 1002.0), ('<<p2>> R{"cost"}max=? [ F s=2 ]', 1002.0)]


@pytest.mark.parametrize("text, expected", SLOW_PROPERTIES, ids=[t for t, _ in SLOW_PROPERTIES])
def test_slow_game_reward_comes_out_exact(text, expected):
    # Value iteration stops at a relative 1e-10 (about 1e-7 short of 1002 here); the polish solves
    # the chain of the optimal choices, which needs a choice only in the maybe states (the target's
    # [e] earns 1, never matching its value 0), and must land on 1002 itself.
    from scmgc.prism_import import parse_model, parse_properties

    game = parse_model(SLOW_SMG, "slow.prism")
    result = check(game, parse_properties(text, game, "slow.props")).results[0]
    assert result.unsupported is None
    assert abs(result.value - expected) < 1e-12 * expected
