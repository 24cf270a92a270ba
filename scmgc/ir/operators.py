"""PRISM's meaning of each expression operator, defined once for every evaluator: the engine's
vectorised compiler (:mod:`scmgc.verify.compile`), the front end's constant evaluator
(:mod:`scmgc.sema.evaluate`) and the generated envs' runtime. Every function takes numpy arrays
or scalars. Where PRISM-games refuses to compute a value (``prism/src/parser/ast/
ExpressionFunc.java``), the function raises :class:`OperatorError` with the reason:

- ``pow`` of two integers is an integer, as PRISM's 32-bit ``int``: a negative exponent, or a
  result outside ``[-2**31, 2**31 - 1]``, is an error (``pow(2, 31)``; ``pow(2.0, 31)`` is a
  real power);
- ``mod(a, b)`` is the non-negative modulus for a positive divisor (``mod(-7, 3)`` is 2, not
  Java's remainder -1); a divisor of 0 or below is an error;
- ``/`` is real division: ``1/0`` is infinity and ``0/0`` NaN, as Java's doubles (the front end
  refuses such a constant itself).

>>> pow_(2, 10), float(pow_(2.0, -1)), mod(-7, 3), mod(np.array([-1, 4]), 3).tolist()
(1024, 0.5, 2, [2, 1])
>>> pow_(2, 31)
Traceback (most recent call last):
scmgc.ir.operators.OperatorError: integer overflow: the result exceeds PRISM's int range (2147483647)
>>> mod(7, -3)
Traceback (most recent call last):
scmgc.ir.operators.OperatorError: modulo with a non-positive divisor (-3)
"""

from __future__ import annotations

from typing import Callable

import numpy as np

#: PRISM's int is Java's 32-bit int.
INT_MAX = 2**31 - 1


class OperatorError(ArithmeticError):
    """A value PRISM-games refuses to compute (its message says why)."""


def _implies(a, b):
    return np.logical_or(np.logical_not(a), b)


BINARY_OPS: dict[str, Callable] = {
    "+": np.add, "-": np.subtract, "*": np.multiply, "/": np.true_divide,
    "=": np.equal, "!=": np.not_equal, "<": np.less, "<=": np.less_equal,
    ">": np.greater, ">=": np.greater_equal,
    "&": np.logical_and, "|": np.logical_or, "=>": _implies, "<=>": np.equal,
}
UNARY_OPS: dict[str, Callable] = {"!": np.logical_not, "-": np.negative}
ARITHMETIC = frozenset("+-*/")


def _is_int(x) -> bool:
    return isinstance(x, (int, np.integer)) or np.asarray(x).dtype.kind in "iub"


def _as_int(x):
    return np.asarray(x).astype(np.int64) if np.ndim(x) else int(x)


def pow_(a, b):
    if not (_is_int(a) and _is_int(b)):
        with np.errstate(over="ignore"):
            return np.power(np.asarray(a, dtype=float), b)
    if np.any(np.asarray(b) < 0):
        raise OperatorError("negative exponent in an integer power (PRISM refuses it; write pow(2.0, -1) "
                            "for a real power)")
    with np.errstate(over="ignore"):
        real = np.power(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    if np.any((real > INT_MAX) | (real < -INT_MAX - 1)):
        raise OperatorError(f"integer overflow: the result exceeds PRISM's int range ({INT_MAX})")
    # exact below 2**31, where the float power may round
    return _as_int(np.power(np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)))


def mod(a, b):
    if isinstance(b, (int, np.integer)) and isinstance(a, np.ndarray) and a.ndim and a.dtype == np.int64:
        # the common case (a variable's column mod a constant), without the conversions below
        if b <= 0:
            raise OperatorError(f"modulo with a non-positive divisor ({b})")
        return np.mod(a, int(b))
    if np.any(np.asarray(b) <= 0):
        divisor = np.asarray(b).min()
        raise OperatorError(f"modulo with a non-positive divisor ({divisor})")
    return _as_int(np.mod(_as_int(a), _as_int(b)))


def _reduce(fn):
    def apply(*args):
        out = args[0]
        for a in args[1:]:
            out = fn(out, a)
        return out
    return apply


CALLS: dict[str, Callable] = {
    "min": _reduce(np.minimum),
    "max": _reduce(np.maximum),
    "floor": lambda a: _as_int(np.floor(a)),
    "ceil": lambda a: _as_int(np.ceil(a)),
    "round": lambda a: _as_int(np.floor(np.add(a, 0.5))),
    "pow": pow_,
    "mod": mod,
    "log": lambda a, b: np.log(a) / np.log(b),
}
