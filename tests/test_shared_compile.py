"""SharedCompiler computes what ExprCompiler computes, inside a batch scope and out, and remembers
values by the batch's content (a batch changed in place is evaluated again)."""

import numpy as np
import pytest

from scmgc.ir.expr import Binary, Call, Ite, Lit, Ref, Unary
from scmgc.verify.compile import ExprCompiler
from scmgc.verify.shared_compile import SharedCompiler

X, Y, B = Ref("x"), Ref("y"), Ref("b")
NEAR = Binary("&", Binary("=", X, Y), Binary("<", Binary("-", Y, Lit(1)), X))
COLUMNS, BOOLEANS = {"x": 0, "y": 1, "b": 2}, frozenset({"b"})

#: name -> expression (each repeats a subexpression, as a refined guard repeats its forbid conditions)
EXPRESSIONS = {
    "guard with a repeated forbid condition": Binary("&", Binary("&", B, Unary("!", NEAR)), Unary("!", NEAR)),
    "arithmetic sharing a term": Binary("+", Binary("*", Binary("-", Y, Lit(1)), X), Binary("-", Y, Lit(1))),
    "division (floating point)": Binary("/", Binary("+", X, Lit(1)), Binary("-", Y, Lit(2))),
    "ite and calls": Ite(NEAR, Call("max", (X, Y)), Call("min", (X, Binary("-", Y, Lit(1))))),
    "formula": Binary("|", Ref("near"), Unary("!", Ref("near"))),
}


def _compilers():
    kw = {"formulas": {"near": NEAR}, "booleans": BOOLEANS}
    return ExprCompiler(COLUMNS, **kw), SharedCompiler(COLUMNS, **kw)


def _states(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.stack([rng.integers(0, 4, 50), rng.integers(0, 4, 50), rng.integers(0, 2, 50)], axis=1)


@pytest.mark.parametrize("name", EXPRESSIONS)
def test_shared_values_equal_the_plain_compilers(name):
    plain, shared = _compilers()
    f, g = plain.compile(EXPRESSIONS[name]), shared.compile(EXPRESSIONS[name])
    S = _states(0)
    expected = np.broadcast_to(f(S), (len(S),))
    with np.errstate(divide="ignore", invalid="ignore"):
        assert np.array_equal(np.broadcast_to(g(S), (len(S),)), expected, equal_nan=True)  # outside a scope
        with shared.batch(S):
            assert np.array_equal(np.broadcast_to(g(S), (len(S),)), expected, equal_nan=True)
            assert np.array_equal(np.broadcast_to(g(S[:7]), (7,)), expected[:7], equal_nan=True)  # a subset: computed
            assert np.array_equal(np.broadcast_to(g(S), (len(S),)), expected, equal_nan=True)  # read back


def _counting(base):
    class Counting(base):
        """Counts the variable reads its compiled functions make."""
        reads = 0

        def _ref(self, e):
            read = super()._ref(e)

            def counted(S):
                type(self).reads += 1
                return read(S)
            return counted
    return Counting(COLUMNS, booleans=BOOLEANS)


def test_an_equal_subexpression_is_evaluated_once_per_batch():
    guard = EXPRESSIONS["guard with a repeated forbid condition"]  # b once, x and y twice in each NEAR
    plain, shared = _counting(ExprCompiler), _counting(SharedCompiler)
    S = _states(1)
    plain.compile(guard)(S)
    with shared.batch(S):
        shared.compile(guard)(S)
        shared.compile(NEAR)(S)  # another guard with the condition: read back
    assert (type(plain).reads, type(shared).reads) == (9, 3)
    again = S.copy()
    with shared.batch(again):  # the same states in another array (a step after their masks): read back
        shared.compile(guard)(again)
    assert type(shared).reads == 3
    with shared.batch(again):
        shared.compile(guard)(S)  # not the batch's array (a subset, say): computed as the plain compiler does
    assert type(shared).reads == 3 + 9


def test_values_are_remembered_by_content_not_by_array():
    _, shared = _compilers()
    f = shared.compile(EXPRESSIONS["guard with a repeated forbid condition"])
    S = _states(2)
    with shared.batch(S):
        first = np.array(f(S))
    S[:, 2] = 1 - S[:, 2]  # the same array, other states
    plain = ExprCompiler(COLUMNS, booleans=BOOLEANS).compile(EXPRESSIONS["guard with a repeated forbid condition"])
    with shared.batch(S):
        assert np.array_equal(f(S), plain(S))
    assert not np.array_equal(first, plain(S))


def test_shared_values_are_read_only():
    _, shared = _compilers()
    f = shared.compile(NEAR)
    S = _states(3)
    with shared.batch(S):
        with pytest.raises(ValueError):
            f(S)[0] = True


def test_a_formula_compiled_first_keeps_its_own_value_beside_its_bodys_parts():
    """A formula's body compiles inside the formula's name (not among its children): the name's
    value is not confused with a part of the body evaluated before it in a batch."""
    plain, shared = _compilers()
    shared.compile(Ref("near"))  # one guard uses the formula; a later one reads its body's parts
    later = Binary("|", Binary("=", Binary("-", X, Y), Lit(2)), Ref("near"))
    S = _states(4)
    with shared.batch(S):
        assert np.array_equal(shared.compile(later)(S), plain.compile(later)(S))


def test_the_shared_parts_of_one_function_are_evaluated_once_outside_a_batch():
    """evaluate_once: a function tabulated over its variables' values, its repeated subexpression
    evaluated once, the values forgotten after."""
    guard = EXPRESSIONS["guard with a repeated forbid condition"]
    shared = _counting(SharedCompiler)
    S = _states(5)
    f = shared.compile(guard)
    expected = ExprCompiler(COLUMNS, booleans=BOOLEANS).compile(guard)(S)
    assert np.array_equal(shared.evaluate_once(f, S), expected)
    assert type(shared).reads == 3
    assert np.array_equal(shared.evaluate_once(f, S), expected)
    assert type(shared).reads == 6  # not remembered: evaluated again
