"""Tabulated state functions give what evaluating them gives, and decline where that is not sure."""

from __future__ import annotations

import numpy as np
import pytest

from scmgc.ir import Binary, Call, Ite, Lit, Ref
from scmgc.verify.compile import ExprCompiler
from scmgc.verify.semantics.tabulated import TABLE_LIMIT, tabulated

t, x, y = Ref("t"), Ref("x"), Ref("y")
COLUMNS = {"t": 0, "x": 1, "y": 2}
LOWS, HIGHS = np.array([0, -3, 1]), np.array([9, 4, 6])
RNG = np.random.default_rng(0)
STATES = np.stack([RNG.integers(lo, hi + 1, 200) for lo, hi in zip(LOWS, HIGHS)], axis=1)

# mdsm's shape: a chain of conditions on mod(time, K)
CHAIN = Ite(Binary("=", Call("mod", (t, Lit(3))), Lit(1)), Lit(0.25),
            Ite(Binary("=", Call("mod", (t, Lit(3))), Lit(2)), Binary("/", x, Lit(8)), Lit(0.5)))

SAME = [
    ("one column", Call("mod", (t, Lit(4))), ["t"]),
    ("a chain of conditions", CHAIN, ["t", "x"]),
    ("two columns", Binary("+", Binary("*", t, Lit(10)), x), ["t", "x"]),
    ("negative lows", Call("max", (x, Binary("-", y, Lit(4)))), ["x", "y"]),
    ("boolean", Binary(">", x, y), ["x", "y"]),
    ("division by zero is a value", Binary("/", Lit(1), x), ["x"]),
]


@pytest.mark.parametrize("expr, reads", [case[1:] for case in SAME], ids=[case[0] for case in SAME])
def test_a_table_gives_what_evaluating_gives(expr, reads):
    f = ExprCompiler(COLUMNS).compile(expr)
    table = tabulated(f, [COLUMNS[n] for n in reads], LOWS, HIGHS)
    assert table is not None
    expected, got = np.asarray(f(STATES)), np.asarray(table(STATES))
    assert got.dtype == expected.dtype
    assert np.array_equal(got, expected, equal_nan=True)


DECLINED = [
    ("reads nothing", Binary("+", Lit(1), Lit(2)), []),
    ("a column left out", Binary("+", t, x), ["t"]),
    ("an error in a combination", Call("mod", (t, Binary("-", y, Lit(1)))), ["t", "y"]),
]


@pytest.mark.parametrize("expr, reads", [case[1:] for case in DECLINED], ids=[case[0] for case in DECLINED])
def test_a_table_is_declined_where_it_would_not_be_exact(expr, reads):
    f = ExprCompiler(COLUMNS).compile(expr)
    assert tabulated(f, [COLUMNS[n] for n in reads], LOWS, HIGHS) is None


def test_a_table_past_the_limit_is_declined():
    highs = np.array([TABLE_LIMIT, 4, 6])  # t alone has TABLE_LIMIT + 1 values
    f = ExprCompiler(COLUMNS).compile(t)
    assert tabulated(f, [0], LOWS, highs) is None
    assert tabulated(f, [0], LOWS, np.array([TABLE_LIMIT - 1, 4, 6])) is not None
    # three variables of PRISM's int range: their product would wrap around in int64
    wide = np.array([2**31 - 1] * 3)
    assert tabulated(ExprCompiler(COLUMNS).compile(Binary("+", t, Binary("+", x, y))), [0, 1, 2], -wide - 1, wide) is None
