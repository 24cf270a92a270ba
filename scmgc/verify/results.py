"""Results of :func:`scmgc.verify.check`: model statistics and one result per property."""

from __future__ import annotations

import math
from dataclasses import dataclass

from scmgc.ir.printer import print_property
from scmgc.ir.props import Property

#: Relative tolerance when comparing a numeric value with a property's ``expect``.
EXPECT_TOLERANCE = 1e-6


@dataclass(frozen=True)
class ValueRange:
    """A numeric property's values over several initial states, as PRISM-games reports them:
    its default for a numeric property of a model with several initial states is
    ``filter(range, prop, "init")``. ``filter(min|max|first|state, ...)`` picks one value.

    Shown as ``[lo, hi]``, or as one value when both ends show the same (every initial state has
    it, to the shown precision; the JSON keeps both ends).

    >>> str(ValueRange(0.0, 1.0)), str(ValueRange(0.5, 0.5))
    ('[0, 1]', '0.5')
    """

    lo: float
    hi: float

    def __str__(self) -> str:
        lo, hi = format_value(self.lo), format_value(self.hi)
        return lo if lo == hi else f"[{lo}, {hi}]"


Value = float | bool | ValueRange | None


@dataclass(frozen=True)
class ModelStats:
    model_type: str
    states: int
    choices: int
    transitions: int
    initial_states: int
    deadlocks: int
    time_s: float


@dataclass(frozen=True)
class PropertyResult:
    """``value`` is the property's value in the initial state, the range over several initial
    states (:class:`ValueRange`; booleans: whether it holds in all of them), or the filter's
    result; ``initial_values`` has the value in each initial state (None for a filter);
    ``satisfied`` compares the value with ``property.expect`` (a boolean value alone is its own
    verdict; a range meets it only when every initial state does); ``unsupported`` says why the
    engine gave no value (then ``value`` is None).

    Under ``--sound``: ``interval`` is (lower, upper) bound of the value (over all initial
    states), the value its midpoint; ``satisfied`` compares the whole interval with ``expect``
    (None and ``undecided`` where it straddles it); a bounded operator (``P>=q``) whose interval
    straddles q in an initial state is ``undecided`` with value None."""

    property: Property
    text: str
    value: Value
    satisfied: bool | None
    time_s: float
    unsupported: str | None = None
    initial_values: tuple[float | bool, ...] | None = None
    interval: tuple[float, float] | None = None
    undecided: bool = False
    #: Plain mode: why the shown digits are not guaranteed (see ``check_explored(warn_imprecise=)``).
    warning: str | None = None


@dataclass(frozen=True)
class CheckResult:
    stats: ModelStats
    results: tuple[PropertyResult, ...]
    #: The initial states as ``{variable: value}`` (in the order of ``initial_values``).
    initial_states: tuple[dict[str, int | bool], ...] = ()

    def summary(self) -> str:
        s = self.stats
        lines = [f"{s.model_type}: {s.states} states, {s.choices} choices, {s.transitions} transitions "
                 f"({s.initial_states} initial, {s.deadlocks} deadlocks fixed) in {s.time_s:.2f}s"]
        for r in self.results:
            if r.unsupported is not None:
                lines.append(f"  {r.text}: unsupported: {r.unsupported}")
                continue
            verdict = "" if r.satisfied is None else ("  ok" if r.satisfied else "  FAILS")
            verdict = "  undecided" if r.undecided else verdict
            shown = format_value(r.value) + ("" if r.interval is None else f" in {format_interval(r.interval)}")
            lines.append(f"  {r.text}: {shown}{verdict}  ({r.time_s:.3f}s)")
        return "\n".join(lines)


#: Decimals a value is shown with. Value iteration stops when one sweep changes no value by more
#: than 1e-10 relative (``solve_mdp.EPSILON``), which bounds the last step, not the error: digits
#: past the ninth decimal are noise, and `3.36e-11` or `0.9999999998` are 0 and 1 to the engine.
SHOWN_DECIMALS = 9


def format_value(value: Value) -> str:
    """A value as the tables show it: to :data:`SHOWN_DECIMALS` decimals (JSON keeps every digit).

    >>> [format_value(v) for v in (3.36e-11, 0.9999999998, 5 / 9, 24828.0, True, None, -1e-12)]
    ['0', '1', '0.555555556', '24828', 'true', 'none', '0']
    """
    if isinstance(value, ValueRange):
        return str(value)
    if isinstance(value, bool) or value is None:
        return str(value).lower()
    if math.isinf(value):
        return "Infinity" if value > 0 else "-Infinity"
    if abs(value) >= 1e9:
        return f"{value:.10g}"
    text = f"{round(value, SHOWN_DECIMALS) + 0.0:.{SHOWN_DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if text == "-0" else text


def format_interval(interval: tuple[float, float]) -> str:
    """A sound interval, with the digits that tell its ends apart (12 significant).

    >>> format_interval((0.9083120001, 0.9083120049)), format_interval((0.5, 0.5))
    ('[0.9083120001, 0.9083120049]', '[0.5, 0.5]')
    """
    lo, hi = (format_value(v) if isinstance(v, bool) or math.isinf(v) else f"{v + 0.0:.12g}" for v in interval)
    return f"[{lo}, {hi}]"


def make_result(prop: Property, value: Value, time_s: float, unsupported: str | None = None,
                initial_values: tuple[float | bool, ...] | None = None, interval: tuple[float, float] | None = None,
                undecided: bool = False, warning: str | None = None) -> PropertyResult:
    satisfied = verdict(value, prop.expect)
    if interval is not None and not isinstance(value, bool) and value is not None:
        satisfied = interval_verdict(interval, prop.expect)
        undecided = undecided or (prop.expect is not None and satisfied is None)
    if undecided:
        satisfied = None
    return PropertyResult(prop, print_property(prop), value, satisfied, time_s, unsupported, initial_values,
                          interval, undecided, warning)


def interval_verdict(interval: tuple[float, float], expect: float | bool | None) -> bool | None:
    """Whether every value of a sound interval meets ``expect`` (True), none does (False), or
    some do and some do not (None: undecided).

    >>> interval_verdict((0.4999999, 0.5000001), 0.5), interval_verdict((0.6, 0.7), 0.5)
    (True, False)
    >>> interval_verdict((0.49, 0.51), 0.5), interval_verdict((0.49, 0.51), None)
    (None, None)
    """
    if expect is None or isinstance(expect, bool):
        return None
    lo, hi = interval
    if math.isinf(expect):
        return bool(lo == expect and hi == expect)
    slack = EXPECT_TOLERANCE * max(1.0, abs(expect))
    if expect - slack <= lo and hi <= expect + slack:
        return True
    if hi < expect - slack or lo > expect + slack:
        return False
    return None


def verdict(value: Value, expect: float | bool | None) -> bool | None:
    """Whether ``value`` meets ``expect``; a boolean value without ``expect`` is its own verdict;
    a range meets ``expect`` when both its ends do (so every initial state does).

    >>> verdict(0.5, 0.5000001), verdict(True, None), verdict(0.3, None)
    (True, True, None)
    >>> verdict(ValueRange(0.0, 1.0), 1.0), verdict(ValueRange(1.0, 1.0), 1.0), verdict(ValueRange(0.0, 1.0), None)
    (False, True, None)
    """
    if value is None:
        return None
    if isinstance(value, ValueRange):
        if expect is None:
            return None
        return bool(verdict(value.lo, expect) and verdict(value.hi, expect))
    if expect is None:
        return value if isinstance(value, bool) else None
    if isinstance(value, bool) or isinstance(expect, bool):
        return bool(value) == bool(expect)
    if math.isinf(value) or math.isinf(expect):
        return value == expect
    return abs(value - expect) <= EXPECT_TOLERANCE * max(1.0, abs(expect))
