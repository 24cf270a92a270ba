"""One result format for every external engine (Storm, PRISM-games).

A property an engine cannot decide is reported with ``value=None`` and a reason in
``unsupported`` — never with a made-up value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class EngineModelStats:
    """Size of the model an engine built."""

    states: int
    transitions: int
    #: Choices of a nondeterministic model (MDP, SMG, CSG); None for Markov chains or when unknown.
    choices: int | None
    #: ``dtmc``, ``ctmc``, ``mdp``, ``smg`` or ``csg``.
    model_type: str


@dataclass(frozen=True)
class EnginePropertyResult:
    """The value of one property in the initial state."""

    text: str
    name: str | None
    #: A probability or expected reward (float), a verdict (bool), or None when ``unsupported``.
    value: float | bool | None
    #: Why the engine gave no value, in words a user can act on; None when it gave one.
    unsupported: str | None
    time_s: float


@dataclass(frozen=True)
class EngineResult:
    engine: str
    #: None when the engine could not build the model at all (e.g. Storm and a ``csg``).
    model: EngineModelStats | None
    properties: tuple[EnginePropertyResult, ...]
    build_time_s: float

    def to_json(self) -> dict:
        """A JSON-ready dict; infinite and NaN values become the strings ``"Infinity"``, ``"NaN"``.

        >>> result = EngineResult("storm", EngineModelStats(3, 5, 4, "mdp"),
        ...     (EnginePropertyResult('Pmax=? [ F "goal" ]', None, 0.5, None, 0.001),), 0.01)
        >>> result.to_json()["model"]
        {'states': 3, 'transitions': 5, 'choices': 4, 'type': 'mdp'}
        >>> result.to_json()["properties"][0]["value"]
        0.5
        """
        model = None
        if self.model is not None:
            model = {
                "states": self.model.states,
                "transitions": self.model.transitions,
                "choices": self.model.choices,
                "type": self.model.model_type,
            }
        return {
            "engine": self.engine,
            "model": model,
            "build_time_s": self.build_time_s,
            "properties": [
                {
                    "name": p.name,
                    "text": p.text,
                    "value": json_value(p.value),
                    "unsupported": p.unsupported,
                    "time_s": p.time_s,
                }
                for p in self.properties
            ],
        }


def json_value(value: float | bool | None) -> float | bool | str | None:
    """A value as strict JSON allows it: infinities and NaN as the strings PRISM prints (a range,
    ``filter(range, ...)``, as the list of its ends)."""
    if isinstance(value, tuple):
        return [json_value(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    return value
