"""PRISM's ``filter(op, prop, states)`` applied to the values of ``prop`` in every state.

The operators are PRISM's (``explicit/StateModelChecker.checkExpressionFilter``): ``min``,
``max``, ``sum``, ``avg`` over the states satisfying ``states`` (default: all), ``count`` of those
where ``prop`` holds, ``forall``/``exists``, ``first`` (the first such state in state order),
``state`` (the value in the only such state), ``range`` (the interval of the values),
``argmin``/``argmax`` (the states of the extreme value, a state set), and ``print``/``printall``
(the values themselves; scmgc keeps them in the result instead of printing them).

A filter gives one value, the same in every state, except ``range``, ``print``, ``printall``
(whose vector is the operand's, as in PRISM) and ``argmin``/``argmax`` (a state set).

>>> values, where = np.array([0.5, 0.2, 0.9]), np.array([True, True, False])
>>> apply_filter("range", values, where).scalar, apply_filter("argmin", values, where).vector.tolist()
(ValueRange(lo=0.2, hi=0.5), [False, True, False])
>>> apply_filter("state", values, np.array([False, True, False])).scalar
0.2
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.verify.results import ValueRange

FILTER_OPS = ("min", "max", "argmin", "argmax", "count", "sum", "avg", "first", "range", "forall", "exists",
              "print", "printall", "state")
#: How close a value must be to the extreme to count for argmin/argmax (PRISM: "close" values).
CLOSE = 1e-6


@dataclass(frozen=True)
class Filtered:
    """A filter's outcome: ``scalar`` (its value, None for a state set or values left as they are)
    and ``vector`` (what an enclosing formula sees in every state)."""

    scalar: float | bool | ValueRange | None
    vector: np.ndarray


def apply_filter(op: str, values: np.ndarray, where: np.ndarray) -> Filtered:
    """``filter(op, prop, states)`` where ``values`` is ``prop`` and ``where`` is ``states``."""
    if op not in FILTER_OPS:
        raise SpecError(Diagnostic(f"unknown filter `{op}`", hint=f"filters: {', '.join(FILTER_OPS)}"))
    if not where.any():
        raise SpecError(Diagnostic(f"the states of `filter({op}, ...)` are empty: no state satisfies them"))
    selected = values[where]
    boolean = values.dtype == bool
    if op in ("forall", "exists", "count") and not boolean:
        raise SpecError(Diagnostic(f"`filter({op}, ...)` needs a condition, not a number"))
    if op in ("min", "max", "sum", "avg", "range", "argmin", "argmax") and boolean:
        raise SpecError(Diagnostic(f"`filter({op}, ...)` needs a number, not a condition"))
    if op in ("print", "printall"):
        return Filtered(None, values)
    if op == "range":
        return Filtered(ValueRange(float(selected.min()), float(selected.max())), values)
    if op in ("argmin", "argmax"):
        best = selected.min() if op == "argmin" else selected.max()
        close = np.isclose(values, best, rtol=CLOSE, atol=0.0) | (values == best)
        return Filtered(None, close & where)
    if op == "state" and int(where.sum()) != 1:
        raise SpecError(Diagnostic(f"`filter(state, ...)` needs exactly one state, not {int(where.sum())}",
                                   hint="give a condition that one state satisfies, e.g. the state's variables"))
    scalar = {
        "forall": lambda v: bool(np.all(v)),
        "exists": lambda v: bool(np.any(v)),
        "count": lambda v: int(np.count_nonzero(v)),
        "min": lambda v: float(np.min(v)),
        "max": lambda v: float(np.max(v)),
        "sum": lambda v: float(np.sum(v)),
        "avg": lambda v: float(np.mean(v)),
        "first": lambda v: v[0].item(),
        "state": lambda v: v[0].item(),
    }[op](selected)
    return Filtered(scalar, np.full(len(values), scalar))
