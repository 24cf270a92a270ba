"""The PRISM-games importer, on PRISM-games' own test models and on fixture tables of mistakes."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from scmgc.backends.prism import emit_prism
from scmgc.diagnostics import SpecError
from scmgc.ir import props as P
from scmgc.ir.expr import LabelRef, Lit
from scmgc.ir.game import IntType
from scmgc.ir.printer import print_expr, print_property
from scmgc.prism_import import (
    load_model, load_properties, parse_model, parse_properties, parse_result_annotations, read_properties,
)

REFERENCE = Path(__file__).parents[1] / "../shared/reference/prism-games-tests"


def reference(relative: str) -> Path:
    path = REFERENCE / relative
    if not path.exists():
        pytest.fail(f"{path} not found: copy shared/ (PRISM-games reference data) beside the clone, "
                    "see docs/testing.md", pytrace=False)
    return path


# (model, type, players, commands per module, variable ranges): read off the files by hand
MODELS = [
    ("csgs/zerosum/rps2.prism", "csg", ("player1", "player2"), {"m1": 3, "m2": 3, "recorder": 9}, {"win": "-1..2"}),
    ("smgs/coins.prism", "smg", ("p1", "p2", "p3"), {"scheduler": 4, "player1": 2, "player2": 4},
     {"sched": "0..3", "coin": "0..2", "guess": "0..2"}),
    ("smgs/game.prism", "smg", ("p1", "p2"), {"m1": 12}, {"s": "0..5", "t": "0..2"}),
    ("smgs/nesting.prism", "smg", ("p1", "p2"), {"host": 3, "client": 4}, {"h": "0..2", "c": "0..2"}),
    ("smgs/nesting2.prism", "smg", ("p1", "p2", "p3"), {"M": 9}, {"s": "0..3", "p": "0..3"}),
    ("smgs/rewards/game.prism", "smg", ("p1", "p2"), {"m1": 12}, {"s": "0..5", "t": "0..2"}),
    ("smgs/rewards/investor.prism", "smg", ("investor", "env"),
     {"sched": 7, "investor": 4, "barred": 2, "value": 1, "probability": 3, "cap": 1},
     {"m": "0..2", "i": "0..2", "b": "0..1", "v": "0..vmax", "p": "0..pmax", "c": "0..cmax"}),
    ("smgs/rewards/mdp_rewards.nm", "smg", ("P1",), {"M": 7}, {"s": "0..3"}),
    ("smgs/rewards/prisoners_dilemma.prism", "smg", ("sched", "ag1", "ag2", "ag3"),
     {"scheduler": 8, "agent1": 2, "agent2": 2, "agent3": 2},
     {"turn": "0..3", "outcome": "0..3", "s1": "0..2", "s2": "0..2", "s3": "0..2"}),
    ("smgs/rewards/r0-bound.prism", "smg", ("p1",), {"player1": 3}, {"s": "0..2"}),
    ("smgs/rewards/r0test-nonterminal.prism", "smg", ("player1", "player2"), {"sched": 3}, {"m": "0..3"}),
    ("smgs/rewards/r0test.prism", "smg", ("player1", "player2"), {"sched": 2}, {"m": "0..2"}),
    ("smgs/rewards/rc-r0-test.prism", "smg", ("p1", "p2"), {"foo": 9}, {"s": "1..8"}),
    ("smgs/rewards/robot.prism", "smg", ("one",), {"M": 10}, {"s": "0..5"}),
    ("smgs/rewards/running-alias.prism", "smg", ("p1", "p2", "p3"), {"player1": 3, "player2": 2, "player3": 2},
     {"s": "0..3"}),
    ("smgs/rewards/running-target-nonterminal-noreward.prism", "smg", ("p1", "p2", "p3"),
     {"player1": 4, "player2": 2, "player3": 2}, {"s": "0..4"}),
    ("smgs/rewards/running-target-nonterminal.prism", "smg", ("p1", "p2", "p3"),
     {"player1": 4, "player2": 2, "player3": 2}, {"s": "0..4"}),
    ("smgs/rewards/running.prism", "smg", ("p1", "p2", "p3"), {"player1": 3, "player2": 2, "player3": 2},
     {"s": "0..3"}),
    ("smgs/rewards/transrewards-noname.prism", "smg", ("p1", "p2", "p3"), {"player1": 3, "player2": 2, "player3": 2},
     {"s": "0..3"}),
    ("smgs/rewards/transrewards.prism", "smg", ("p1", "p2", "p3"), {"player1": 7}, {"s": "0..3"}),
    ("smgs/smg_example.prism", "smg", ("p1", "p2"), {"host": 3, "client": 4}, {"h": "0..2", "c": "0..2"}),
    ("smgs/step-bounded.prism", "smg", ("p1", "p2"), {"player1": 2, "player2": 2}, {"s": "0..5", "t": "0..1"}),
]

# properties files: how many properties each holds (every one is supported)
PROPERTIES = {
    "csgs/zerosum/rps2.prism.props": 9, "smgs/coins.prism.props": 26, "smgs/game.prism.props": 8,
    "smgs/nesting.prism.props": 2, "smgs/nesting2.prism.props": 2, "smgs/rewards/game.prism.props": 1,
    "smgs/rewards/investor.prism.props": 1, "smgs/rewards/mdp_rewards.nm.props": 24,
    "smgs/rewards/prisoners_dilemma.prism.props": 11, "smgs/rewards/r0-bound.prism.props": 3,
    "smgs/rewards/r0test-nonterminal.prism.props": 2, "smgs/rewards/r0test.prism.props": 2,
    "smgs/rewards/rc-r0-test.prism.props": 13, "smgs/rewards/running-alias.prism.props": 10,
    "smgs/rewards/running-target-nonterminal-noreward.prism.props": 12,
    "smgs/rewards/running-target-nonterminal.prism.props": 12, "smgs/rewards/running.prism.props": 10,
    "smgs/rewards/transrewards-noname.prism.props": 10, "smgs/rewards/transrewards.prism.props": 10,
    "smgs/smg_example.prism.props": 14, "smgs/step-bounded.prism.props": 6,
}


def _ranges(game):
    return {v.name: f"{print_expr(v.type.lo)}..{print_expr(v.type.hi)}" if isinstance(v.type, IntType) else "bool"
            for v in game.all_variables()}


@pytest.mark.parametrize("relative, model_type, players, commands, ranges", MODELS, ids=[m[0] for m in MODELS])
def test_reference_model_imports(relative, model_type, players, commands, ranges):
    game = load_model(reference(relative))
    assert game.model_type == model_type
    assert tuple(p.name for p in game.players) == players
    assert {m.name: len(m.commands) for m in game.modules} == commands
    assert _ranges(game) == ranges


@pytest.mark.parametrize("relative, count", PROPERTIES.items(), ids=list(PROPERTIES))
def test_reference_properties_import(relative, count):
    path = reference(relative)
    game = load_model(str(path)[: -len(".props")])
    read = read_properties(path.read_text(), game, str(path))
    assert len(read.properties) == count and read.skipped == ()
    assert read.indices == tuple(range(count))


@pytest.mark.parametrize("relative", [m[0] for m in MODELS])
def test_round_trip_import_emit_import(relative):
    """import → emit → import gives the same game (spans and origins take no part in equality)."""
    path = reference(relative)
    game = load_model(path)
    if Path(f"{path}.props").exists():
        game = load_properties(f"{path}.props", game)
    model, props = emit_prism(game)
    again = parse_model(model, "again.prism")
    read = read_properties(props, again, "again.props")
    again = replace(again, name=game.name, constants=again.constants + read.constants, properties=read.properties)
    assert again == game


def test_module_renaming_renames_variables_actions_and_constants():
    game = load_model(reference("smgs/rewards/prisoners_dilemma.prism"))
    agent3 = game.module("agent3")
    assert [v.name for v in agent3.variables] == ["s3"]
    assert [(c.actions, print_expr(c.guard)) for c in agent3.commands] == [
        (("fin3",), "turn = turn3 & s3 = 0"), (("fin3",), "turn = turn3 & s3 = 0")]
    assert print_expr(agent3.commands[1].updates[0].assignments[0].value) == "2"


def test_rps2_joint_labels_and_joint_rewards():
    game = load_model(reference("csgs/zerosum/rps2.prism"))
    recorder = game.module("recorder")
    assert [c.actions for c in recorder.commands][:3] == [("r1", "r2"), ("r1", "p2"), ("r1", "s2")]
    utility = game.rewards[0]
    assert utility.name == "utility1" and utility.items[0].actions == ("r1", "p2")
    assert print_expr(utility.items[0].value) == "-1"


def test_unnamed_reward_structure_and_state_and_action_items():
    mdp = load_model(reference("smgs/rewards/mdp_rewards.nm"))
    assert [(r.name, len(r.items)) for r in mdp.rewards] == [("a", 5), ("b", 7)]
    assert [i.actions for i in mdp.rewards[1].items[:2]] == [None, ()]
    game = load_model(reference("smgs/game.prism"))
    assert game.rewards[0].name == ""


def test_constants_defined_from_outside():
    game = load_model(reference("smgs/rewards/investor.prism"), constants={"vmax": "5", "vinit": "2"})
    values = {c.name: print_expr(c.value) for c in game.constants}
    assert values == {"vmax": "5", "vinit": "2", "pmax": "10", "cmax": "vmax"}
    with pytest.raises(SpecError, match="no constant `vmx` to define"):
        load_model(reference("smgs/rewards/investor.prism"), constants={"vmx": "5"})


PROPERTY_TEXTS = [  # (model, property as written, as printed back)
    ("smgs/nesting.prism", "<<1>> Pmax=? [ F<=5 (<<2>> P>0 [ F<=0 c=2 ]) ]",
     "<<1>> Pmax=? [ F<=5 <<2>> P>0 [ F<=0 c = 2 ] ]"),
    ("smgs/rewards/running-alias.prism", 'filter(forall, <<p1,3>> R{"r"}<=2 [F "t"] <=> (s=2|s=3))',
     'filter(forall, <<p1, 3>> R{"r"}<=2 [ F "t" ] <=> s = 2 | s = 3)'),
    ("smgs/rewards/rc-r0-test.prism", '<<>> R{"r3"}max=? [Fc "T"]', '<<>> R{"r3"}max=? [ Fc "T" ]'),
    ("smgs/smg_example.prism", "<<*>> Pmax=? [ F (h=2 & c=0) ]", "<<*>> Pmax=? [ F (h = 2 & c = 0) ]"),
    ("smgs/smg_example.prism", "<<2>> Pmin=? [ G<=3 c!=2 ]", "<<2>> Pmin=? [ G<=3 c != 2 ]"),
    ("smgs/coins.prism", '<<1>> R{"correct_guess"}max=? [I=4]', '<<1>> R{"correct_guess"}max=? [ I=4 ]'),
    ("smgs/coins.prism", '<<2,3>> R{"correct_guess"}max=? [F0 "correct"]',
     '<<2, 3>> R{"correct_guess"}max=? [ F0 "correct" ]'),
    ("smgs/game.prism", "<<p1>> Rmax=? [ F t=1 ]", "<<p1>> Rmax=? [ F t = 1 ]"),
    ("csgs/zerosum/rps2.prism", '"win": <<player1>> Pmax=? [ win!=2 U<=4 win=1 ];',
     '"win": <<player1>> Pmax=? [ win != 2 U<=4 win = 1 ]'),
    ("csgs/zerosum/rps2.prism", 'R{"utility1"}min=? [ C ]', 'R{"utility1"}min=? [ C ]'),
]


@pytest.mark.parametrize("model, text, printed", PROPERTY_TEXTS, ids=[p[1] for p in PROPERTY_TEXTS])
def test_property_parses_to_the_ir(model, text, printed):
    game = load_model(reference(model))
    (prop,) = parse_properties(text, game)
    assert print_property(prop) == printed


def test_property_ast_nodes():
    game = load_model(reference("smgs/rewards/running-alias.prism"))
    (prop,) = parse_properties('<<p1,3>> R{"r"}<=2 [F "t"]', game)
    assert prop.formula == P.RewardOp(P.ReachReward(LabelRef("t")), "r", P.Coalition(("p1", 3)),
                                      bound=P.Bound("<=", Lit(2)))


UNSUPPORTED = [  # (property, message fragment, column)
    ("<<p1:p2>>max=? (R{\"r\"}[F \"t\"] + R{\"r\"}[F \"t\"])", "equilibria (Nash)", 1),
    ("multi(<<p1>> Pmax=? [F \"t\"], <<p1>> Pmax=? [F s=1])", "multi-objective", 1),
    ("<<p1>> Pmax=? [ F G s=1 ]", "LTL", 17),
    ("<<p1>> Pmax=? [ F s=1 & F s=2 ]", "LTL", 27),
    ("<<p1>> Pmax=? [ s=0 W s=1 ]", "weak until", 17),
    ("<<p1>> Pmax=? [ F>=2 s=1 ]", "step bounds other than", 18),
    ('R{"r"}max=? [ S ]', "long-run average", 15),
    ("S=? [ s=1 ]", "steady-state", 1),
    ("E [ F s=1 ]", "path quantifier `E`", 1),
]


@pytest.mark.parametrize("text, message, column", UNSUPPORTED, ids=[u[1] for u in UNSUPPORTED])
def test_unsupported_properties_are_reported_with_position(text, message, column):
    game = load_model(reference("smgs/rewards/running-alias.prism"))
    props = f'<<p1>> Pmax=? [ F "t" ]\n{text}\n<<p3>> Pmin=? [ F "t" ]\n'
    with pytest.raises(SpecError) as error:
        parse_properties(props, game, "x.props")
    (diagnostic,) = error.value.diagnostics
    assert message in diagnostic.message and diagnostic.code == "unsupported"
    assert (diagnostic.span.file, diagnostic.span.line, diagnostic.span.column) == ("x.props", 2, column)
    read = read_properties(props, game, "x.props", on_unsupported="collect")
    assert read.indices == (0, 2) and [s.index for s in read.skipped] == [1]
    assert message in read.skipped[0].reason


BAD_PROPERTIES = [  # errors that "collect" does not skip
    ('<<p9>> Pmax=? [ F "t" ]', "unknown player `p9`"),
    ("<<4>> Pmax=? [ F s=1 ]", "player index 4 out of range 1..3"),
    ('Pmax=? [ F "tt" ]', 'unknown label "tt"'),
    ('R{"q"}max=? [ C ]', 'unknown reward structure "q"'),
    ("Pmax=? [ F z=1 ]", "unknown name `z`"),
    ("Pmax=? F s=1", "expected `[ path formula ]`"),
    ("Pmax [ F s=1 ]", "expected `=?` or a bound"),
]


@pytest.mark.parametrize("text, message", BAD_PROPERTIES, ids=[b[1] for b in BAD_PROPERTIES])
def test_bad_properties_are_errors_even_when_collecting(text, message):
    game = load_model(reference("smgs/rewards/running-alias.prism"))
    with pytest.raises(SpecError, match=message.replace("[", r"\[").replace("?", r"\?")):
        read_properties(text, game, "x.props", on_unsupported="collect")


BAD_MODELS = [  # (model text, message, line, column)
    ("dtmc\nmodule m x : [0..1]; [] true -> (x'=1); endmodule", "unsupported: model type `dtmc`", 1, 1),
    ("mdp\nmodule m\n  x : int;\nendmodule", "unsupported: unbounded `int` variables", 3, 7),
    ("mdp\nmodule m x : [0..2]; [] x=0 (x'=1); endmodule", "expected `->` after the guard", 2, 29),
    ("mdp\nmodule m x : [0..2];\n [] x=0 -> (x'=1)\nendmodule", "expected `;` at the end of a command", 4, 1),
    ("mdp\nmodule m x : [0..2]; [] true -> (x'=1); endmodule\nmodule n = m [y=z] endmodule",
     "module `n` must rename variable `x`", 3, 1),
    ("mdp\nmodule m x : [0..2]; [] true -> (x'=1); endmodule\nmodule n = q [x=y] endmodule",
     "renames unknown module `q`", 3, 1),
    ("mdp\nmodule m x : [0..2]; [] true -> (x'=foo(1)); endmodule", "unknown function `foo`", 2, 37),
    ("mdp\nsystem m endsystem\nmodule m x : bool; endmodule", "unsupported: `system ... endsystem`", 2, 1),
]


@pytest.mark.parametrize("text, message, line, column", BAD_MODELS, ids=[b[1] for b in BAD_MODELS])
def test_bad_models_are_reported_with_position(text, message, line, column):
    with pytest.raises(SpecError) as error:
        parse_model(text, "bad.prism")
    diagnostic = error.value.diagnostics[0]
    assert message in diagnostic.message
    assert (diagnostic.span.line, diagnostic.span.column) == (line, column)


def test_validation_problems_are_collected_together():
    text = "smg\nplayer p m endplayer\nmodule m x : [0..2]; [a] y=0 -> (x'=1); [] true -> (z'=2); endmodule"
    with pytest.raises(SpecError) as error:
        parse_model(text, "bad.prism")
    messages = [d.message for d in error.value.diagnostics]
    assert any("unknown name `y`" in m for m in messages) and any("unknown variable `z`" in m for m in messages)


def test_result_annotations():
    rps = parse_result_annotations(reference("csgs/zerosum/rps2.prism.props").read_text())
    assert rps[2] == (2, {"k": "2"}, "5/9") and rps[4] == (4, {}, "1/3") and len(rps) == 9
    mdp = parse_result_annotations(reference("smgs/rewards/mdp_rewards.nm.props").read_text())
    # the commented-out `R{"a"}max=? [ C ]` and its RESULT lines are not property 4's
    assert mdp[4] == (4, {}, "2.0") and len(mdp) == 24
    step = parse_result_annotations(reference("smgs/step-bounded.prism.props").read_text())
    assert len(step) == 46 and step[11] == (1, {"k": "0"}, "0.0") and step[-1] == (5, {"k": "10"}, "0.9777689503124525")
    investor = parse_result_annotations(reference("smgs/rewards/investor.prism.props").read_text())
    assert investor == [(0, {"vmax": "5", "vinit": "2"}, "2.365893")]


def test_properties_file_constants():
    game = load_model(reference("csgs/zerosum/rps2.prism"))
    with_props = load_properties(reference("csgs/zerosum/rps2.prism.props"), game, constants={"k": "2"})
    assert [(c.name, print_expr(c.value)) for c in with_props.constants] == [("k", "2")]
    assert print_property(with_props.properties[2]) == "<<player1>> Pmax=? [ F<=k win = 1 ]"


# A renamed module whose guard uses a formula over its own variables: PRISM expands formulas
# before renaming, so m2's copy of `!done` reads x2. Hand-derived: each enabled command is a fair
# coin that advances its module's counter; only (2, 2) deadlocks, so under every scheduler both
# counters reach 2 (Pmin = 1); reading x1 instead would block m2 once x1 = 2 (Pmin = 0). The
# fastest way to (2, 2) is four successes in a row: Pmax [F<=4] = 1/16.
RENAMED_FORMULA_MODEL = """mdp
const int N = 2;
formula done = x1 = N;
module m1
  x1 : [0..N] init 0;
  [] !done -> 0.5 : (x1'=x1+1) + 0.5 : (x1'=x1);
endmodule
module m2 = m1 [x1=x2] endmodule
"""
RENAMED_FORMULA_PROPERTIES = [
    ("Pmin=? [ F x2=2 ]", 1.0),
    ("Pmin=? [ F x1=2 & x2=2 ]", 1.0),
    ("Pmax=? [ F<=4 x1=2 & x2=2 ]", 1 / 16),
    ("Pmin=? [ X x2=1 ]", 0.0),
    ("Pmax=? [ X x2=1 ]", 0.5),
]


@pytest.mark.parametrize("text, expected", RENAMED_FORMULA_PROPERTIES, ids=[p[0] for p in RENAMED_FORMULA_PROPERTIES])
def test_formulas_are_expanded_before_module_renaming(text, expected):
    from scmgc.verify.check import check

    game = parse_model(RENAMED_FORMULA_MODEL, "renamed.prism")
    assert print_expr(game.module("m2").commands[0].guard) == "!(x2 = N)"
    result = check(game, parse_properties(text, game))
    assert result.stats.states == 9
    assert result.results[0].value == pytest.approx(expected, abs=1e-9)


def test_a_cyclic_formula_is_reported():
    with pytest.raises(SpecError, match="formula `a` is defined in terms of itself"):
        parse_model("mdp\nformula a = b;\nformula b = a;\nmodule m x : bool; [] a -> true; endmodule\n", "c.prism")
