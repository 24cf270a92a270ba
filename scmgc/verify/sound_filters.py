"""PRISM's filters (:mod:`scmgc.verify.filters`) under ``--sound``: the operand is known in each
state only as an interval ``lo <= v <= hi``, and the filter's value must be bounded from those.

A condition is an interval too, in the order ``False < True``: ``lo`` holds where the condition
surely holds, ``hi`` where it may (a bounded ``P>=q`` whose interval straddles q: lo False, hi
True). Why each rule is sound:

- ``min``, ``max``, ``sum``, ``avg``, ``count``, ``forall``, ``exists``, ``first``, ``state``:
  each is monotone (non-decreasing) in every state's value, so ``lo <= v <= hi`` state-wise gives
  ``f(lo) <= f(v) <= f(hi)``: the filter applied to the lower bounds, and to the upper ones.
  (``forall`` is a conjunction, ``exists`` a disjunction, ``count`` a sum of 0/1: all monotone.)
  A condition's value is decided when both ends agree: ``exists`` is true as soon as one state
  surely holds, false when none may; ``forall`` false as soon as one surely fails.
- ``range``: its ends are ``min`` and ``max``, each bounded as above; the interval
  ``[min lo, max hi]`` holds every value of the range.
- ``print``/``printall`` leave the operand as it is: its bounds, state by state.
- ``argmin`` (``argmax`` mirrored): a state s with ``lo_s > m = min_t hi_t`` has
  ``v_s >= lo_s > m >= min_t v_t``, so it is not a minimiser; the argmin lies within the other
  states (the candidates). One candidate: it is the argmin (which is never empty). Candidates
  that are all one exact point c: each has ``v = c = min v``, so they are the argmin. Otherwise
  the intervals do not tell which states are minimal: unsupported, with that reason. (Exact
  extremes: plain mode's 1e-6 closeness would need the values, not bounds.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scmgc.verify.errors import Unsupported
from scmgc.verify.filters import apply_filter
from scmgc.verify.results import ValueRange

#: The filters whose value is the operand itself in every state.
PASS_THROUGH = ("print", "printall")


@dataclass(frozen=True, eq=False)
class SoundFiltered:
    """A filter's bounds: ``lo``/``hi`` of its value (None for ``print``/``printall``, whose value
    is the operand's; ``range``: the interval holding the whole range) and ``vector_lo`` /
    ``vector_hi``, what an enclosing formula sees in every state."""

    op: str
    lo: float | int | bool | None
    hi: float | int | bool | None
    vector_lo: np.ndarray
    vector_hi: np.ndarray
    #: ``range`` only: the bounds of its two ends, ((min lo, min hi), (max lo, max hi)).
    ends: tuple[tuple[float, float], tuple[float, float]] | None = None

    @property
    def decided(self) -> bool:
        return self.lo == self.hi

    def value(self) -> float | int | bool | ValueRange | None:
        """The value as plain mode gives it: a number's midpoint, each end's midpoint of a
        range, a condition's or a count's value only where both bounds agree (else None)."""
        if self.ends is not None:
            (a, b), (c, d) = self.ends
            return ValueRange(_midpoint(a, b), _midpoint(c, d))
        if self.decided or isinstance(self.lo, float):
            return self.lo if self.decided else _midpoint(self.lo, self.hi)
        return None


def sound_filter(op: str, lo: np.ndarray, hi: np.ndarray, where: np.ndarray) -> SoundFiltered:
    """``filter(op, prop, states)`` where ``prop`` lies in ``[lo, hi]`` in every state (booleans
    for a condition) and ``where`` is ``states`` (exact). Validation (unknown operator, empty
    states, a number where a condition is needed) is plain mode's: :func:`apply_filter`."""
    low, high = apply_filter(op, lo, where), apply_filter(op, hi, where)
    if op in PASS_THROUGH:
        return SoundFiltered(op, None, None, lo, hi)
    if op == "range":
        ends = ((low.scalar.lo, high.scalar.lo), (low.scalar.hi, high.scalar.hi))
        return SoundFiltered(op, low.scalar.lo, high.scalar.hi, lo, hi, ends)
    if op in ("argmin", "argmax"):
        chosen = _extreme_states(op, lo, hi, where)
        return SoundFiltered(op, None, None, chosen, chosen)
    return SoundFiltered(op, low.scalar, high.scalar, low.vector, high.vector)


def _extreme_states(op: str, lo: np.ndarray, hi: np.ndarray, where: np.ndarray) -> np.ndarray:
    """The exact argmin/argmax where the bounds determine it (module docstring), else Unsupported."""
    if op == "argmin":
        candidates = where & (lo <= hi[where].min())
    else:
        candidates = where & (hi >= lo[where].max())
    points = lo[candidates] == hi[candidates]
    if candidates.sum() == 1 or (points.all() and np.unique(lo[candidates]).size == 1):
        return candidates
    extreme = "minimum" if op == "argmin" else "maximum"
    raise Unsupported(f"--sound: `filter({op}, ...)` is not determined by the bounds: {int(candidates.sum())} "
                      f"states may hold the {extreme} (their intervals overlap); a smaller --precision may "
                      f"separate them, and filter({op[3:]}, ...) gives the {extreme} itself")


def _midpoint(a: float, b: float) -> float:
    return a if a == b else (a + b) / 2
