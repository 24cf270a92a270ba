"""Evaluating constant expressions (constant values, ranges, cells, limits) to Python values,
by the operators of :mod:`scmgc.ir.operators` (PRISM's, as the engine computes them); a value
that is no finite number (``1/0``, ``log(0, 2)``) is refused with its position.

>>> from scmgc.ir.expr import Binary, Lit, Ref
>>> evaluate(Binary("+", Ref("n"), Lit(2)), {"n": 3})
5
>>> evaluate(Binary("/", Lit(1), Lit(4)), {})
0.25
"""

from __future__ import annotations

import math
import operator
from typing import Mapping

import numpy as np

from scmgc.diagnostics import SpecError
from scmgc.ir.expr import Binary, Call, Expr, Ite, Lit, Ref, Unary
from scmgc.ir.operators import BINARY_OPS, CALLS, UNARY_OPS

Value = int | float | bool

#: Integer arithmetic on constants is exact (numpy's int64 would wrap silently past 2**63).
_EXACT = {"+": operator.add, "-": operator.sub, "*": operator.mul}


def evaluate(e: Expr, env: Mapping[str, Value]) -> Value:
    """The value of ``e`` given constant values ``env``; :class:`SpecError` if it is not constant
    or cannot be computed (division by zero, ...)."""
    if isinstance(e, Lit):
        return e.value
    if isinstance(e, Ref):
        if e.name in env:
            return env[e.name]
        raise SpecError(f"`{e.name}` is not a constant here", getattr(e, "span", None))
    if isinstance(e, Unary):
        return _apply(UNARY_OPS[e.op], e.op, [evaluate(e.operand, env)], e)
    if isinstance(e, Binary):
        a, b = evaluate(e.left, env), evaluate(e.right, env)
        if e.op == "/" and b == 0:
            raise SpecError("division by zero in a constant expression", e.span)
        if e.op in _EXACT and type(a) is int and type(b) is int:
            return _EXACT[e.op](a, b)
        return _apply(BINARY_OPS[e.op], e.op, [a, b], e)
    if isinstance(e, Ite):
        return evaluate(e.then if evaluate(e.cond, env) else e.else_, env)
    if isinstance(e, Call) and e.func in CALLS:
        value = _apply(CALLS[e.func], e.func, [evaluate(a, env) for a in e.args], e)
        if isinstance(value, float) and not math.isfinite(value):
            raise SpecError(f"cannot compute `{e.func}` here: the result is not a finite number ({value})", e.span)
        return value
    raise SpecError("expected a constant expression", getattr(e, "span", None))


def _apply(fn, name: str, args: list[Value], e: Expr) -> Value:
    """``fn(*args)`` as a Python value; an operand it cannot take is a :class:`SpecError` at ``e``."""
    try:
        with np.errstate(divide="ignore", invalid="ignore"):
            value = fn(*args)
    except (ValueError, TypeError, ArithmeticError) as err:
        raise SpecError(f"cannot compute `{name}` here: {err}", e.span) from None
    return value.item() if isinstance(value, np.generic) else value


def try_evaluate(e: Expr, env: Mapping[str, Value]) -> Value | None:
    """``evaluate`` or None where ``e`` is not constant."""
    try:
        return evaluate(e, env)
    except (SpecError, OverflowError, TypeError):
        return None
