"""One definition of each thing several stages use (issue 10): the pass names, the front-end
driver, the expression evaluator, the probability tolerance. Each table row is a case where two
copies used to disagree."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from scmgc.backends.prism import emit_prism
from scmgc.diagnostics import SpecError
from scmgc.frontend import load_game
from scmgc.models import compile_game
from scmgc.passes import DERIVING_PASSES, REFINEMENT_PASSES, get_pass
from scmgc.pipeline import check_model
from scmgc.prism_import import parse_model
from scmgc.property_selection import properties_from_text
from scmgc.refine import refine
from scmgc.refine.spec_text import load_spec_text
from scmgc.sema.evaluate import evaluate
from scmgc.syntax.parser import parse_expression
from scmgc.verify import explore
from scmgc.verify.compile import ExprCompiler

FIXTURES = Path(__file__).resolve().parent / "fixtures"

# --- pass names ---------------------------------------------------------------------------------


def test_every_pass_the_table_names_is_registered():
    names = [name for name, _ in DERIVING_PASSES.values()] + list(REFINEMENT_PASSES)
    assert [get_pass(n).name for n in names] == ["to-mdp", "to-smg", "guard-strengthening", "action-elimination"]


#: (model file, model type asked for, the model type compiled, or the error). `compile` and the
#: backend derive through one table: an smg's mdp was the backend's but not `compile`'s.
DERIVATIONS = [
    ("engines/turns.smg", "mdp", "mdp"),
    ("engines/turns.smg", "smg", "smg"),
    ("engines/turns.smg", "csg", "cannot derive a csg from a smg"),
    ("engines/robot_choice.nm", "smg", "cannot derive a smg from a mdp"),
    ("engines/matching_pennies.csg", "smg", "smg"),
]


@pytest.mark.parametrize("model, asked, expected", DERIVATIONS)
def test_compile_and_the_backend_derive_alike(model, asked, expected):
    path = FIXTURES / model
    results = []
    for derive in (lambda: compile_game(path, {}, asked).model_type,
                   lambda: parse_model(emit_prism(compile_game(path, {}, None), asked)[0]).model_type):
        try:
            results.append(derive())
        except SpecError as err:
            results.append(err.diagnostics[0].message)
    assert results == [expected, expected]


def test_compile_derives_an_mdp_from_an_smg():
    # the fixture's counts, derived by hand in its header: to-mdp keeps every state and choice
    game = explore(compile_game(FIXTURES / "engines" / "turns.smg", {}, "mdp"))
    assert (game.model_type, game.n_states, game.n_choices, game.n_transitions) == ("mdp", 6, 9, 11)


def test_refine_names_an_unknown_pass_from_the_table():
    with pytest.raises(SpecError) as err:
        refine(FIXTURES / "engines" / "turns.smg", passes=("to-mdp",))
    assert err.value.diagnostics[0].hint == "refinement passes: guard-strengthening, action-elimination"


# --- one front-end driver -----------------------------------------------------------------------


@pytest.fixture
def include_cycle(tmp_path) -> Path:
    (tmp_path / "root.scmg").write_text('scmg rooted\ninclude "part.scmg"\n', encoding="utf-8")
    (tmp_path / "part.scmg").write_text('include "root.scmg"\n', encoding="utf-8")
    return tmp_path / "root.scmg"


#: Every way a spec's text is loaded: from disk, as refinement reloads it, with `--pf` properties.
LOADERS = {
    "load_game": lambda p: load_game(p),
    "refinement's reload": lambda p: load_spec_text(p, p.read_text(encoding="utf-8")),
    "--pf": lambda p: properties_from_text(p, None, ("Pmax=? [F true]",), {}),
    "check --pf": lambda p: check_model(p, texts=("Pmax=? [F true]",)),
}


@pytest.mark.parametrize("loader", LOADERS.values(), ids=LOADERS.keys())
def test_every_loader_reports_the_include_chain_from_its_root(include_cycle, loader):
    with pytest.raises(SpecError) as err:
        loader(include_cycle)
    assert [(d.message, d.hint) for d in err.value.diagnostics] == [
        ("include cycle: `root.scmg` includes itself",
         "the chain is root.scmg -> part.scmg -> root.scmg; remove one of the includes")]


# --- one expression evaluator -------------------------------------------------------------------

#: (expression, PRISM-games' value or the error it raises). The values follow PRISM's own code
#: (prism/src/parser/ast/ExpressionFunc.java applyPow/applyMod, ExpressionBinaryOp.java DIVIDE):
#: an integer pow must fit a 32-bit int and have a non-negative exponent; mod is the non-negative
#: modulus (Java's % corrected) and refuses a divisor <= 0; `/` is double division.
PRISM_VALUES = [
    ("pow(2, 30)", 1073741824),
    ("pow(2, 31)", "integer overflow"),
    ("pow(-2, 31)", -2147483648),
    ("pow(3, 40)", "integer overflow"),
    ("pow(2, -1)", "negative exponent"),
    ("pow(2.0, -1)", 0.5),
    ("pow(2.0, 1024)", math.inf),
    ("mod(7, 3)", 1),
    ("mod(-7, 3)", 2),
    ("mod(-3, 3)", 0),
    ("mod(7, -3)", "non-positive divisor"),
    ("mod(7, 0)", "non-positive divisor"),
    ("7 / 2", 3.5),
    ("1 / 0", math.inf),
    ("-1 / 0", -math.inf),
    ("floor(-3.5)", -4),
    ("round(-2.5)", -2),
]


def _engine(text: str):
    return ExprCompiler({}, {}).evaluate(parse_expression(text))


def _front_end(text: str):
    return evaluate(parse_expression(text), {})


@pytest.mark.parametrize("text, expected", PRISM_VALUES, ids=[t for t, _ in PRISM_VALUES])
def test_the_engine_and_the_front_end_compute_as_prism(text, expected):
    for evaluator in (_engine, _front_end):
        if isinstance(expected, str) or (evaluator is _front_end and math.isinf(expected)):
            # an error either way; the front end also refuses a constant that is no finite number
            with pytest.raises(SpecError) as err:
                evaluator(text)
            message = err.value.diagnostics[0].message
            assert expected in message if isinstance(expected, str) else (
                "division by zero" in message or "not a finite number" in message)
        else:
            value = evaluator(text)
            assert value == expected and type(value) is type(expected), (evaluator.__name__, value)


def test_vectorised_mod_and_pow_over_states_are_prisms():
    compiler = ExprCompiler({"x": 0})
    states = np.array([[-7], [-1], [0], [4]])
    assert compiler.compile(parse_expression("mod(x, 3)"))(states).tolist() == [2, 2, 0, 1]
    with pytest.raises(SpecError, match="integer overflow"):
        compiler.compile(parse_expression("pow(x, 12)"))(states)  # (-7)^12 > 2^31


# --- one probability tolerance ------------------------------------------------------------------

#: (the last of three probabilities after 0.333333 and 0.333333, whether it is one distribution).
#: PRISM-games accepts sums within 1e-5 of 1 (-sumroundoff); the spec's own check refused 5e-6.
SUMS = [("0.333334", True), ("0.333329", True), ("0.3333", False), ("0.33335", False)]

SPEC = "scmg rounded\nmodule m\n  x : [0..3] init 0;\n  [] x = 0 -> 0.333333 : (x' = 1) + 0.333333 : (x' = 2) + {} : (x' = 3);\nendmodule\n"
PRISM = "mdp\n{}module m x : [0..3]; [] x=0 -> 0.333333 : (x'=1) + 0.333333 : (x'=2) + {} : (x'=3); endmodule\n"


def _accepted(load) -> bool:
    try:
        explore(load())
    except SpecError as err:
        assert "sum to" in str(err)
        return False
    return True


@pytest.mark.parametrize("last, accepted", SUMS)
def test_every_stage_accepts_the_same_probability_sums(tmp_path, last, accepted):
    spec = tmp_path / "rounded.scmg"
    spec.write_text(SPEC.format(last), encoding="utf-8")
    # a spec (front end), a PRISM model's literals (IR validation), a constant (the explorer)
    loads = (lambda: load_game(spec), lambda: parse_model(PRISM.format("", last)),
             lambda: parse_model(PRISM.format(f"const double p = {last};\n", "p")))
    assert [_accepted(load) for load in loads] == [accepted] * 3
