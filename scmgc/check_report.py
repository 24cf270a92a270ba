"""What `scmgc check` prints: one report shape for the embedded engine and the external ones.

The JSON form is::

    {"engine": "embedded",
     "model": {"states": N, "transitions": M, "choices": C, "type": "csg"},
     "properties": [{"name": ..., "text": ..., "value": <number, bool or "Infinity">,
                     "satisfied": <bool or null>, "expected": ..., "unsupported": <reason or null>,
                     "time_s": ...}]}

A runtime check adds ``"reduction": {"name": "robot pairs" | "single robots" | "none", "states":
N | null, "note": ...}`` to each property (the exact reduction that answered it, or why the plain
product did).

With several initial states (embedded engine), a numeric value is their range
``{"min": lo, "max": hi}`` (PRISM-games' default ``filter(range, ..., "init")``), ``model`` gains
``"initial_states": [{variable: value}, ...]`` and each property ``"initial_values": [...]``, the
value in each of those states, in the same order (at most 10,000 listed).

With ``--sound`` each property also has ``"interval": [lo, hi]`` (the value is their midpoint)
and ``"undecided": true|false`` (the interval straddles its expect or bound).
"""

from __future__ import annotations

from dataclasses import dataclass

from scmgc.engines.result import EngineResult, json_value
from scmgc.ir.printer import print_expr
from scmgc.ir.props import Property
from scmgc.verify.results import CheckResult, ValueRange, format_interval, format_value, verdict


@dataclass(frozen=True)
class PropertyRow:
    name: str | None
    text: str
    value: float | bool | None
    satisfied: bool | None
    expected: float | bool | None
    unsupported: str | None
    time_s: float
    #: For a failed property whose failure is a reachable bad state: a shortest path there
    #: (:class:`scmgc.analysis.counterexample.Witness`).
    witness: object | None = None
    #: With several initial states: the value in each (``CheckReport.initial_states``' order).
    initial_values: tuple[float | bool, ...] | None = None
    #: ``--sound``: lower and upper bound of the value, and whether they straddle its expect/bound.
    interval: tuple[float, float] | None = None
    undecided: bool = False
    #: Plain mode: why the value's shown digits are not guaranteed.
    warning: str | None = None
    #: A runtime check (``--init``/``--horizon``): the exact reduction that answered the property
    #: (``"robot pairs"``, ``"single robots"``; ``"none"`` when the plain product did,
    #: ``reduction_note`` saying why), the states it explored, and what decided the value
    #: (scmgc/runtime_check.py).
    reduction: str | None = None
    reduction_states: int | None = None
    reduction_note: str | None = None


@dataclass(frozen=True)
class CheckReport:
    engine: str
    model_type: str | None
    states: int | None
    transitions: int | None
    choices: int | None
    time_s: float
    rows: tuple[PropertyRow, ...]
    #: The initial states (embedded engine, when there are several), as ``{variable: value}``.
    initial_states: tuple[dict, ...] = ()

    @property
    def failed(self) -> bool:
        """An ``expect`` or a bound does not hold, or is undecided under ``--sound`` (exit status 1)."""
        return any(r.satisfied is False or r.undecided for r in self.rows)

    def to_json(self) -> dict:
        model = None if self.states is None else {
            "states": self.states, "transitions": self.transitions, "choices": self.choices, "type": self.model_type,
            **({"initial_states": list(self.initial_states)} if len(self.initial_states) > 1 else {}),
        }
        return {
            "engine": self.engine,
            "model": model,
            "time_s": self.time_s,
            "properties": [
                {"name": r.name, "text": r.text, "value": json_value(r.value), "satisfied": r.satisfied,
                 "expected": json_value(r.expected), "unsupported": r.unsupported, "time_s": r.time_s,
                 **({"initial_values": [json_value(v) for v in r.initial_values]}
                    if r.initial_values is not None else {}),
                 **({"interval": [json_value(v) for v in r.interval], "undecided": r.undecided}
                    if r.interval is not None else {}),
                 **({"warning": r.warning} if r.warning is not None else {}),
                 **({"reduction": {"name": r.reduction, "states": r.reduction_states, "note": r.reduction_note}}
                    if r.reduction is not None else {}),
                 **({"witness": r.witness.to_dict()} if r.witness is not None else {})}
                for r in self.rows
            ],
        }

    def table(self) -> str:
        """A fixed-width table: property, value, bound met, time; the model's size above it."""
        lines = []
        if self.states is not None:
            lines.append(f"model: {self.model_type}, {self.states} states, {self.transitions} transitions"
                         + (f", {self.choices} choices" if self.choices is not None else "")
                         + (f", {len(self.initial_states)} initial states" if len(self.initial_states) > 1 else "")
                         + f"  [{self.engine}, {self.time_s:.2f} s]")
        sound = any(r.interval is not None for r in self.rows)
        header = ("property", "value", *(("interval",) if sound else ()), "expected", "met", "time")
        body = [
            (r.name or r.text,
             "unsupported" if r.unsupported else ("undecided" if r.value is None and r.undecided
                                                  else format_value(r.value)),
             *((format_interval(r.interval) if r.interval is not None else "",) if sound else ()),
             "" if r.expected is None else format_value(r.expected),
             "undecided" if r.undecided else {True: "yes", False: "NO", None: ""}[r.satisfied], f"{r.time_s:.3f}s")
            for r in self.rows
        ]
        widths = [max(len(row[i]) for row in (header, *body)) for i in range(len(header))]
        fmt = "  ".join(f"{{:<{w}}}" for w in widths)
        lines.append(fmt.format(*header).rstrip())
        lines += [fmt.format(*row).rstrip() for row in body]
        for r in self.rows:
            if r.name and r.name != r.text:
                lines.append(f"  {r.name}: {r.text}")
            if r.unsupported:
                lines.append(f"  unsupported ({r.name or r.text}): {r.unsupported}")
            if r.warning:
                lines.append(f"  warning ({r.name or r.text}): {r.warning}")
            if r.reduction is not None:
                states = "" if r.reduction_states is None else f", {r.reduction_states} states explored"
                lines.append(f"  reduction ({r.name or r.text}): {r.reduction}{states}; {r.reduction_note}")
        if sound:
            lines.append("  interval: a lower and an upper bound of the value (--sound), guaranteed up to float "
                         "rounding; the value is their midpoint")
        if len(self.initial_states) > 1 and any(isinstance(r.value, ValueRange) for r in self.rows):
            lines.append(f"  [lo, hi]: the range over the {len(self.initial_states)} initial states (each one's value "
                         "in --json; filter(min|max|first|state, ...) picks one)")
        for r in self.rows:
            if r.witness is not None:
                steps = "1 step" if r.witness.length == 1 else f"{r.witness.length} steps"
                lines.append(f"\nwitness for {r.name or r.text}: a path of {steps} into a violating state")
                lines.append(r.witness.to_table())
        return "\n".join(lines)


def from_embedded(result: CheckResult) -> CheckReport:
    s = result.stats
    rows = tuple(
        PropertyRow(r.property.name, print_expr(r.property.formula), r.value, r.satisfied, r.property.expect,
                    r.unsupported, r.time_s, initial_values=r.initial_values, interval=r.interval,
                    undecided=r.undecided, warning=r.warning)
        for r in result.results
    )
    return CheckReport("embedded", s.model_type, s.states, s.transitions, s.choices,
                       s.time_s + sum(r.time_s for r in result.results), rows, result.initial_states)


def from_engine(result: EngineResult, properties: tuple[Property, ...] = ()) -> CheckReport:
    """An external engine's result; ``properties`` (same order) supply names and ``expect``."""
    rows = []
    for i, p in enumerate(result.properties):
        prop = properties[i] if i < len(properties) else None
        expect = prop.expect if prop is not None else None
        name = p.name or (prop.name if prop else None)
        text = p.text.removeprefix(f'"{name}":').strip() if name else p.text
        rows.append(PropertyRow(name, text, p.value, verdict(p.value, expect), expect, p.unsupported, p.time_s))
    m = result.model
    return CheckReport(result.engine, m.model_type if m else None, m.states if m else None,
                       m.transitions if m else None, m.choices if m else None,
                       result.build_time_s + sum(p.time_s for p in result.properties), tuple(rows))

