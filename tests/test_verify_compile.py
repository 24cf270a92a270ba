"""Compiled IR expressions follow PRISM's semantics, vectorised over a matrix of states."""

from __future__ import annotations

import numpy as np
import pytest

from scmgc.diagnostics import SpecError
from scmgc.ir import Binary, Call, Constant, Game, Ite, LabelRef, Lit, Ref, Unary
from scmgc.verify.compile import ExprCompiler, constant_values
from scmgc.verify.semantics.initial import reads
from scmgc.verify.shared_compile import SharedCompiler

x, y = Ref("x"), Ref("y")
STATES = np.array([[0, 1], [3, 0], [-2, 5], [7, 2]])  # columns x, y

CASES = [
    (Binary("/", x, Lit(2)), [0.0, 1.5, -1.0, 3.5]),  # real division
    (Binary("+", x, Binary("*", y, Lit(2))), [2, 3, 8, 11]),
    (Binary("=>", Binary(">", x, Lit(0)), Binary(">", y, Lit(0))), [True, False, True, True]),
    (Binary("<=>", Binary(">", x, Lit(0)), Binary("=", y, Lit(0))), [True, True, True, False]),
    (Unary("-", x), [0, -3, 2, -7]),
    (Unary("!", Binary("=", x, Lit(3))), [True, False, True, True]),
    (Ite(Binary("<", x, y), x, y), [0, 0, -2, 2]),
    (Call("min", (x, y, Lit(1))), [0, 0, -2, 1]),
    (Call("max", (x, y)), [1, 3, 5, 7]),
    (Call("floor", (Binary("/", x, Lit(2)),)), [0, 1, -1, 3]),
    (Call("ceil", (Binary("/", x, Lit(2)),)), [0, 2, -1, 4]),
    (Call("round", (Binary("/", x, Lit(2)),)), [0, 2, -1, 4]),
    (Call("mod", (x, Lit(3))), [0, 0, 1, 1]),  # non-negative, as PRISM
    (Call("mod", (x, Binary("+", y, Lit(3)))), [0, 0, 6, 2]),  # a divisor per state
    (Call("mod", (Lit(-7), Ref("k"))), [1] * 4),  # constants
    (Call("pow", (y, Lit(2))), [1, 0, 25, 4]),
    (Call("log", (Lit(8), Lit(2))), [3.0] * 4),
    (Binary("*", Ref("k"), x), [0, 6, -4, 14]),  # a constant, folded
    (Ref("double_x"), [0, 6, -4, 14]),  # a formula, inlined
]


@pytest.mark.parametrize("expr, expected", CASES, ids=[str(i) for i in range(len(CASES))])
def test_expression_values(expr, expected):
    compiler = ExprCompiler({"x": 0, "y": 1}, {"k": 2}, {"double_x": Binary("+", x, x)})
    value = np.broadcast_to(compiler.compile(expr)(STATES), (len(STATES),))
    assert value.tolist() == pytest.approx(expected)
    assert (value.dtype.kind == "f") == any(isinstance(v, float) for v in expected)


def test_integer_functions_return_integers():
    compiler = ExprCompiler({"x": 0})
    assert compiler.compile(Call("floor", (Binary("/", x, Lit(2)),)))(STATES).dtype.kind == "i"
    assert compiler.compile(Call("pow", (x, Lit(2))))(STATES).dtype.kind == "i"


@pytest.mark.parametrize("divisor", [Lit(0), Lit(-3), Binary("-", y, Lit(1))], ids=["zero", "negative", "per-state"])
def test_mod_by_a_non_positive_divisor_is_an_error(divisor):
    with pytest.raises(SpecError, match="modulo with a non-positive divisor"):
        ExprCompiler({"x": 0, "y": 1}).compile(Call("mod", (x, divisor)))(STATES)


def test_constants_defined_from_each_other_and_given():
    game = Game("g", "mdp", constants=(
        Constant("n", "int"), Constant("half", "double", Binary("/", Ref("n"), Lit(2))),
        Constant("big", "bool", Binary(">", Ref("half"), Lit(1))), Constant("unused", "int")))
    assert constant_values(game, {"n": 3}) == {"n": 3, "half": 1.5, "big": True}


def test_constant_errors_are_collected():
    game = Game("g", "mdp", constants=(Constant("a", "int", Binary("/", Lit(1), Lit(2))),))
    with pytest.raises(SpecError) as err:
        constant_values(game, {"b": 1})
    text = str(err.value)
    assert "constant `b` is given but the model does not declare it" in text
    assert "constant `a` is an int but its value is 0.5" in text


def test_unknown_names_and_self_reference_are_errors():
    with pytest.raises(SpecError, match="unknown name `z`"):
        ExprCompiler({"x": 0}).compile(Ref("z"))
    with pytest.raises(SpecError, match='unknown label "goal"'):
        ExprCompiler({"x": 0}).compile(LabelRef("goal"))
    with pytest.raises(SpecError, match="defined in terms of itself"):
        ExprCompiler({"x": 0}, formulas={"f": Binary("+", Ref("f"), Lit(1))}).compile(Ref("f"))
    with pytest.raises(SpecError, match="constant `k` has no value"):
        ExprCompiler({"x": 0}, undefined=frozenset({"k"})).compile(Ref("k"))



def _doubling(levels: int) -> Binary:
    """``levels`` + 3 node objects that, read as a tree, hold 2**levels comparisons: a forbid
    condition in the guard of every command, many times over. The connectives alternate, so that
    no level is a run of one connective (those compile in a loop: the chain test below)."""
    e = Binary(">", x, y)
    for level in range(levels):
        e = Binary("&" if level % 2 else "|", e, e)
    return e


def _counting(base: type[ExprCompiler]) -> type[ExprCompiler]:
    class Counting(base):
        compiled = 0

        def _compile(self, e):
            type(self).compiled += 1
            return super()._compile(e)
    return Counting


#: compiler kind -> (levels, compilations): one per node object, or one per tree node with an
#: ``extra`` that may compute its operators anew (the evaluator's), unless it says it does not
COMPILATIONS = {
    "plain": (ExprCompiler, {}, 12, 12 + 3),
    "shared": (SharedCompiler, {}, 12, 12 + 3),
    "with extra": (ExprCompiler, {"extra": lambda e: None}, 3, 7 + 8 * 3),
    "with a fixed extra": (ExprCompiler, {"extra": lambda e: None, "memoize": True}, 3, 3 + 3),
}


@pytest.mark.parametrize("kind", COMPILATIONS)
def test_a_node_object_met_again_is_compiled_once(kind):
    base, options, levels, compilations = COMPILATIONS[kind]
    compiler = _counting(base)({"x": 0, "y": 1}, **options)
    f = compiler.compile(_doubling(levels))
    assert type(compiler).compiled == compilations
    assert f(STATES).tolist() == [False, True, False, True]
    if base is SharedCompiler:  # a batch evaluates each of the 15 subexpressions once
        with compiler.batch(STATES):
            assert f(STATES).tolist() == [False, True, False, True]


@pytest.mark.parametrize("options", [{}, {"extra": lambda e: None}], ids=["plain", "with extra"])
def test_a_long_run_of_one_connective_compiles_without_recursing_and_keeps_its_values(options):
    """A 19-robot init predicate is a left-deep `&` of hundreds of pair conditions: compiled three
    frames per node, it passed Python's recursion limit (the kernel's ExprCompiler; the
    SharedCompiler keys every node, so its depth stays bounded by the limit, as before). 3,000
    conjuncts here, a `|` among them, and a prefix met again as its own node object."""
    rows = np.array([[x_, y_] for x_ in range(-3, 4) for y_ in range(-3, 4)])
    special = {500: Binary(">", x, Lit(-2)), 1500: Binary("<", y, Lit(2)), 2000: Binary("=", x, Lit(3)),
               2500: Binary(">", y, Lit(-3))}  # the rest hold on every row, each its own node
    atoms = [special.get(k, Binary(">=", x, Lit(-3 - k % 2)) if k % 2 else Binary("<=", y, Lit(3 + k % 3)))
             for k in range(3000)]
    prefix = atoms[0]
    for atom in atoms[1:1000]:
        prefix = Binary("&", prefix, atom)
    e = prefix
    for atom in atoms[1000:]:
        e = Binary("|", e, atom) if atom is atoms[2000] else Binary("&", e, atom)
    compiler = ExprCompiler({"x": 0, "y": 1}, **options)
    f, g = compiler.compile(Binary("<=>", e, prefix)), compiler.compile(prefix)
    ref = lambda S, terms: np.logical_and.reduce([np.broadcast_to(t(S), (len(S),)) for t in terms])
    atom_values = [ExprCompiler({"x": 0, "y": 1}).compile(a) for a in atoms]
    expected_prefix = ref(rows, atom_values[:1000])
    expected = np.logical_and(np.logical_or(np.logical_and(expected_prefix, ref(rows, atom_values[1000:2000])),
                                            atom_values[2000](rows)), ref(rows, atom_values[2001:]))
    assert np.array_equal(f(rows), np.equal(expected, expected_prefix))
    assert np.array_equal(g(rows), expected_prefix) and expected_prefix.any() and not expected_prefix.all()
    assert (compiler.compile(prefix) is g) == ("extra" not in options)  # remembered, unless extra may change


def test_reads_walks_each_node_object_once_through_formulas_and_labels():
    compiler = ExprCompiler({"x": 0, "y": 1, "z": 2}, formulas={"f": Binary("+", Ref("z"), Lit(1))},
                            labels={"l": _doubling(12)})
    memo: dict = {}
    assert reads(compiler, Binary("&", LabelRef("l"), Binary(">", Ref("f"), Ref("k"))), memo) == {"x", "y", "z"}
    # the 15 node objects of the label, the formula's 3, and the 5 of the expression itself
    assert len(memo) == 15 + 3 + 5
    assert reads(compiler, LabelRef("l")) == {"x", "y"}  # without a memo kept between calls
