"""The PRISM-games language as PRISM-games reads csgs (``simulator/Updater.java``): unlabelled
commands of modules no player owns, joint labels overriding plain ones, successor values ``x'``
inside updates, ``[]`` transition rewards, and a state encoding that follows the reachable states.

Each model is small enough for its values to be derived by hand (in the comments)."""

from __future__ import annotations

import numpy as np
import pytest

from scmgc.verify.results import ValueRange

from scmgc.diagnostics import SpecError
from scmgc.prism_import import parse_model, parse_properties, read_properties
from scmgc.verify import check, explore

PLAYERS = """csg
player p1 m1 endplayer
player p2 m2 endplayer
"""

# From x=0 the independent module moves on every joint move (a fair coin to x=1 or x=2), except
# on [a1,a2], where its joint command overrides the unlabelled one (x=3). Everywhere the players
# can play both actions: 4 choices per state, 7 + 3*4 transitions.
INDEPENDENT = PLAYERS + """
module m1 [a1] true -> true; [b1] true -> true; endmodule
module m2 [a2] true -> true; [b2] true -> true; endmodule
module env
  x : [0..3];
  [] x=0 -> 0.5 : (x'=1) + 0.5 : (x'=2);
  [a1,a2] x=0 -> (x'=3);
endmodule
rewards "steps" [] true : 1; endrewards
rewards "joint" [a1,a2] true : 5; endrewards
"""

# p1's own module has [a1] and [a1,a2] both enabled at x=0: the joint one wins on [a1,a2]
# (what `forbid r.a when does(r', b)` emits; once "a csg module may have only one").
OVERRIDE = PLAYERS + """
module m1
  x : [0..2];
  [a1] x=0 -> (x'=1);
  [a1,a2] x=0 -> (x'=2);
  [a1] x>0 -> true;
  [b1] true -> true;
endmodule
module m2 [a2] true -> true; [b2] true -> true; endmodule
"""

# jamming's construct: `count` reads the coin's *new* value c'. Only p2 chooses (a2 or b2); at
# t=1 nothing can move (3 deadlock states). n=1 needs [a1,a2] and the coin landing on 1: 1/2.
PRIMED = PLAYERS + """
module m1 [a1] t=0 -> true; endmodule
module m2 [a2] t=0 -> true; [b2] t=0 -> true; endmodule
module coin c : [0..1]; [] t=0 -> 0.5 : (c'=0) + 0.5 : (c'=1); endmodule
module clock t : [0..1]; [] t=0 -> (t'=1); endmodule
module count n : [0..1]; [a1,a2] t=0 -> (n'=(c'=1) ? 1 : 0); endmodule
rewards "tick" [] true : 1; endrewards
"""

# Three variables of 31 bits each (the product of the ranges is 2^93): four reachable states.
WIDE = """mdp
const int BIG = 2147483647;
module m
  x : [0..BIG]; y : [0..BIG] init BIG; z : [0..BIG];
  [] x<3 -> 0.5 : (x'=x+1) & (y'=BIG-x) + 0.5 : (x'=x+1) & (z'=BIG);
endmodule
"""

# (name, model, properties, expected values, (states, choices, transitions, deadlocks))
CASES = [
    ("independent", INDEPENDENT,
     "<<p1>> Pmax=? [ F x=3 ]\n<<p1,p2>> Pmax=? [ F x=3 ]\n<<p1>> Pmax=? [ F x=1 ]\n"
     '<<p1,p2>> R{"steps"}min=? [ F x=3 ]\n<<p1,p2>> R{"steps"}max=? [ C<=3 ]\n'
     '<<p1,p2>> R{"joint"}max=? [ C<=1 ]\n<<p1>> R{"joint"}max=? [ C<=1 ]',
     # p2 avoids a2; both together take it; p1 plays b1 for 1/2 whatever p2 does; a [] reward
     # is earned on every joint move, a [a1,a2] one only on that move
     [0.0, 1.0, 0.5, 1.0, 3.0, 5.0, 0.0], (4, 16, 19, 0)),
    ("override", OVERRIDE,
     "<<p1>> Pmax=? [ F x=2 ]\n<<p1,p2>> Pmax=? [ F x=2 ]\n<<p1>> Pmax=? [ F x>0 ]\n<<p2>> Pmin=? [ F x=1 ]",
     # p2 decides between x=1 and x=2 whenever p1 plays a1; p1 may also stay with b1
     [0.0, 1.0, 1.0, 0.0], (3, 12, 12, 0)),
    ("primed", PRIMED,
     '<<p2>> Pmax=? [ F n=1 ]\n<<p1>> Pmax=? [ F n=1 ]\n<<p2>> Pmax=? [ F c=1 & n=0 ]\n'
     '<<p1,p2>> R{"tick"}max=? [ C<=5 ]',
     # n' = c' (1/2), not the old c (0); the deadlock self-loops at t=1 earn no reward
     [0.5, 0.0, 0.5, 1.0], (4, 5, 7, 3)),
    ("wide", WIDE, "Pmax=? [ F x=3 & y=BIG-2 ]\nPmin=? [ F z=BIG ]",
     # y=BIG-2 at x=3 needs the first branch last; z stays 0 only on three first branches.
     # States 1+2+3+4 (x=0..3), the four at x=3 deadlocks.
     [0.5, 0.875], (10, 10, 16, 4)),
]


@pytest.mark.parametrize("name, model, props, expected, sizes", CASES, ids=[c[0] for c in CASES])
def test_values_and_sizes(name, model, props, expected, sizes):
    game = parse_model(model, f"{name}.prism")
    properties = parse_properties(props, game, f"{name}.props")
    result = check(game, properties)
    values = [r.value for r in result.results]
    assert [r.unsupported for r in result.results] == [None] * len(expected)
    assert values == pytest.approx(expected, abs=1e-9)
    g = explore(game)
    assert (g.n_states, g.n_choices, g.n_transitions, int(g.deadlock.sum())) == sizes


def test_primed_value_reads_the_joint_update():
    g = explore(parse_model(PRIMED, "primed.prism"))
    assert g.variables == ("c", "t", "n")
    # lexicographic order; n=1 only together with the coin's new value c=1
    assert g.states.tolist() == [[0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 1, 1]]


def test_wide_states_decode_in_order():
    g = explore(parse_model(WIDE, "wide.prism"))
    big = 2147483647
    assert g.states[g.initial[0]].tolist() == [0, big, 0]
    assert g.states.tolist() == sorted(g.states.tolist())
    assert g.states[g.states[:, 0] == 3].tolist() == [[3, big - 2, 0], [3, big - 2, big], [3, big - 1, big],
                                                       [3, big, big]]


# (name, model text, message fragment): csgs PRISM-games rejects, rejected with a reason
ERRORS = [
    ("unlabelled-in-player-module", PLAYERS + "module m1 x : [0..1]; [] true -> (x'=1); endmodule\n"
     "module m2 [a2] true -> true; endmodule", "has no action label"),
    ("two-commands-one-move", PLAYERS + "module m1 [a1] true -> true; endmodule\nmodule m2 [a2] true -> true; endmodule\n"
     "module env x : [0..2]; [a1] true -> (x'=1); [a2] true -> (x'=2); endmodule", "both"),
    # [a1,b2] has no command carrying out a1: dropped, leaving 3 of the 4 combinations
    ("not-a-full-product", PLAYERS + "module m1 [a1,a2] true -> true; [b1] true -> true; endmodule\n"
     "module m2 [a2] true -> true; [b2] true -> true; endmodule", "missing specification for action product"),
    ("cyclic-primes", PLAYERS + "module m1 [a1] true -> true; endmodule\nmodule m2 [a2] true -> true; endmodule\n"
     "module e x : [0..1]; y : [0..1]; [a1] x=0 -> (x'=y') & (y'=x'); endmodule", "cyclic updates"),
]


@pytest.mark.parametrize("name, model, message", ERRORS, ids=[e[0] for e in ERRORS])
def test_rejected_with_reason(name, model, message):
    with pytest.raises(SpecError) as err:
        explore(parse_model(model, f"{name}.prism"))
    assert message in str(err.value)


def test_prime_outside_an_update_is_an_error():
    with pytest.raises(SpecError) as err:
        parse_model("mdp\nmodule m x : [0..1]; [] x'=0 -> (x'=1); endmodule", "p.prism")
    assert "allowed only inside an update" in str(err.value)
    assert "p.prism:2:" in str(err.value.diagnostics[0].span)


# filter(...): X x=3 has probability 0, 0, 1/2, 1 in x=0..3 (each step: up or back to 0)
FILTER_MODEL = """mdp
module m
  x : [0..3];
  [] x<3 -> 0.5 : (x'=x+1) + 0.5 : (x'=0);
  [] x=3 -> true;
endmodule
"""
NEXT = "Pmax=? [ X x=3 ]"
FILTERS = [
    (f"filter(range, {NEXT})", ValueRange(0.0, 1.0)),
    (f"filter(range, {NEXT}, x<3)", ValueRange(0.0, 0.5)),
    (f"filter(max, {NEXT}, x<3)", 0.5),
    (f"filter(min, {NEXT}, x>=2)", 0.5),
    (f"filter(sum, {NEXT})", 1.5),
    (f"filter(avg, {NEXT})", 0.375),
    ("filter(count, x>=2)", 2),
    ("filter(forall, x<=3)", True),
    ("filter(exists, x=3, x<3)", False),
    (f"filter(first, {NEXT}, x>=1)", 0.0),
    (f"filter(state, {NEXT}, x=2)", 0.5),
    (f"filter(count, filter(argmax, {NEXT}, x<3))", 1),
    (f"filter(count, filter(argmin, {NEXT}))", 2),
    (f"filter(print, {NEXT})", 0.0),  # the values stay; the property's value is the initial state's
    (f"filter(max, filter(printall, {NEXT}))", 1.0),
]


@pytest.mark.parametrize("text, expected", FILTERS, ids=[t for t, _ in FILTERS])
def test_filter(text, expected):
    game = parse_model(FILTER_MODEL, "f.prism")
    value = check(game, parse_properties(text, game, "f.props")).results[0].value
    if isinstance(expected, ValueRange):
        assert isinstance(value, ValueRange) and (value.lo, value.hi) == pytest.approx((expected.lo, expected.hi))
    else:
        assert value == pytest.approx(expected) if not isinstance(expected, bool) else value is expected


def test_filter_state_needs_one_state():
    game = parse_model(FILTER_MODEL, "f.prism")
    with pytest.raises(SpecError) as err:
        check(game, parse_properties(f"filter(state, {NEXT}, x<2)", game, "f.props"))
    assert "exactly one state, not 2" in str(err.value)


def test_one_property_per_verdict():
    """Nash and multi-objective properties are skipped one by one, with their reason; the rest of
    the file is read (PRISM-games' adt, uav and car case studies mix them)."""
    game = parse_model(INDEPENDENT, "independent.prism")
    read = read_properties('<<p1>> Pmax=? [ F x=3 ]\n<<p1:p2>>max=? (P[ F x=1 ] + P[ F x=2 ])\n'
                           '<<p1>> (R{"steps"}<=5 [ C ] & R{"joint"}>=1 [ C ])\n<<p1,p2>> Pmax=? [ F x=3 ]',
                           game, "mixed.props", on_unsupported="collect")
    assert read.indices == (0, 3)
    assert [(s.index, s.reason.split("`")[0]) for s in read.skipped] == [
        (1, "unsupported: equilibria (Nash) queries "), (2, "unsupported: multi-objective queries ")]
    assert [r.value for r in check(game, read.properties).results] == [0.0, 1.0]


# PRISM accepts a distribution within 1e-5 of 1 (its -sumroundoff)
ROUNDED = "mdp\nmodule m x : [0..3]; [] x=0 -> 0.333333 : (x'=1) + 0.333333 : (x'=2) + {} : (x'=3); endmodule"


def test_probability_sums_round_off_like_prism():
    g = explore(parse_model(ROUNDED.format("0.333333"), "r.prism"))
    assert g.n_states == 4
    with pytest.raises(SpecError) as err:
        explore(parse_model(ROUNDED.format("0.3333"), "r.prism"))
    assert "do not sum to 1" in str(err.value)


def test_skipped_properties_survive_given_constants():
    # with -D k=... the Nash property used to fail the whole file (its diagnostic re-raised)
    game = parse_model(INDEPENDENT, "independent.prism")
    read = read_properties("const int k;\n<<p1:p2>>max=? (P[ F<=k x=1 ] + P[ F<=k x=2 ])\n<<p1,p2>> Pmax=? [ F<=k x=3 ]",
                           game, "k.props", constants={"k": "1"}, on_unsupported="collect")
    assert [s.index for s in read.skipped] == [0] and read.indices == (1,)
    assert read.constants[0].value.value == 1


def test_primed_value_with_a_deterministic_update():
    # one update per command (no coin): y reads x's new value
    model = PLAYERS + ("module m1 [a1] x=0 -> true; endmodule\nmodule m2 [a2] x=0 -> true; endmodule\n"
                       "module e x : [0..2]; y : [0..2]; [a1,a2] x=0 -> (x'=2) & (y'=x'); endmodule")
    g = explore(parse_model(model, "d.prism"))
    assert g.states.tolist() == [[0, 0], [2, 2]]


def test_renaming_renames_primed_variables():
    # the copy's y reads its own x' (x2'), not the original module's
    model = PLAYERS + ("module m1 [a1] true -> true; endmodule\nmodule m2 [a2] true -> true; endmodule\n"
                       "module e1 x1 : [0..1]; y1 : [0..1]; [a1] x1=0 -> (x1'=1) & (y1'=x1'); endmodule\n"
                       "module e2 = e1 [x1=x2, y1=y2] endmodule")
    g = explore(parse_model(model, "r.prism"))
    assert g.variables == ("x1", "y1", "x2", "y2")
    assert g.states.tolist() == [[0, 0, 0, 0], [1, 1, 1, 1]]


def test_joint_move_without_command_is_dropped_as_prism_games_does():
    # p1's a1 is carried out only together with a2: [a1,b2] is dropped (PRISM-games warns), and
    # the one move left, [a1,a2], is a full product of the actions it uses, so b2 is never played
    model = PLAYERS + ("module m1 x : [0..1]; [a1,a2] x=0 -> (x'=1); [a1] x=1 -> true; endmodule\n"
                       "module m2 [a2] true -> true; [b2] true -> true; endmodule")
    g = explore(parse_model(model, "drop.prism"))
    first = g.choice_offsets[0], g.choice_offsets[1]
    assert g.n_states == 2 and first[1] - first[0] == 1
    assert g.choice_joint[first[0]].tolist() == [0, 0]  # (a1, a2)
    assert np.diff(g.choice_offsets).tolist() == [1, 2]  # at x=1, [a1] with a2 or b2
