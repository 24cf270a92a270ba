"""Results of :func:`scmgc.verify.check`: model statistics and one result per property."""

from __future__ import annotations

import math
from dataclasses import dataclass

from scmgc.ir.printer import print_property
from scmgc.ir.props import Property

#: Relative tolerance when comparing a numeric value with a property's ``expect``.
EXPECT_TOLERANCE = 1e-6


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
    """``value`` is the property's value in the (first) initial state, or the filter's result;
    ``satisfied`` compares it with ``property.expect`` (a boolean value alone is its own verdict);
    ``unsupported`` says why the engine gave no value (then ``value`` is None)."""

    property: Property
    text: str
    value: float | bool | None
    satisfied: bool | None
    time_s: float
    unsupported: str | None = None


@dataclass(frozen=True)
class CheckResult:
    stats: ModelStats
    results: tuple[PropertyResult, ...]

    def summary(self) -> str:
        s = self.stats
        lines = [f"{s.model_type}: {s.states} states, {s.choices} choices, {s.transitions} transitions "
                 f"({s.initial_states} initial, {s.deadlocks} deadlocks fixed) in {s.time_s:.2f}s"]
        for r in self.results:
            if r.unsupported is not None:
                lines.append(f"  {r.text}: unsupported: {r.unsupported}")
                continue
            verdict = "" if r.satisfied is None else ("  ok" if r.satisfied else "  FAILS")
            lines.append(f"  {r.text}: {format_value(r.value)}{verdict}  ({r.time_s:.3f}s)")
        return "\n".join(lines)


def format_value(value: float | bool | None) -> str:
    if isinstance(value, tuple):  # filter(range, ...): PRISM prints [lo,hi]
        return "[" + ",".join(format_value(v) for v in value) + "]"
    if isinstance(value, bool) or value is None:
        return str(value).lower()
    if math.isinf(value):
        return "Infinity" if value > 0 else "-Infinity"
    return f"{value:.10g}"


def make_result(prop: Property, value: float | bool | None, time_s: float, unsupported: str | None = None) -> PropertyResult:
    return PropertyResult(prop, print_property(prop), value, verdict(value, prop.expect), time_s, unsupported)


def verdict(value: float | bool | None, expect: float | bool | None) -> bool | None:
    """Whether ``value`` meets ``expect``; a boolean value without ``expect`` is its own verdict.

    >>> verdict(0.5, 0.5000001), verdict(True, None), verdict(0.3, None)
    (True, True, None)
    """
    if value is None or isinstance(value, tuple):
        return None
    if expect is None:
        return value if isinstance(value, bool) else None
    if isinstance(value, bool) or isinstance(expect, bool):
        return bool(value) == bool(expect)
    if math.isinf(value) or math.isinf(expect):
        return value == expect
    return abs(value - expect) <= EXPECT_TOLERANCE * max(1.0, abs(expect))
