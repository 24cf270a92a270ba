"""Expected values for a PRISM properties file, from its ``// RESULT: v`` annotations, so that
``scmgc check MODEL.prism`` fills the report's "expected" column as it does for a spec's
``expect``. An annotation pinned to constants (``// RESULT (k=2): 5/9``) applies when ``-D``
gives those constants those values; one that is not a value (``Error``, ``?``) is no expectation.

>>> expectations('// RESULT: 1/3\\nPmax=? [ F a ]\\n// RESULT (k=2): true\\nP>0 [ F<=k a ]\\n', {"k": "2"})
{0: 0.3333333333333333, 1: True}
>>> expectations('// RESULT (k=3): 1\\nPmax=? [ F<=k a ]\\n', {"k": "2"})
{}
"""

from __future__ import annotations

import math
from fractions import Fraction

from scmgc.prism_import.results import parse_result_annotations


def expected_value(text: str) -> float | bool | None:
    """``5/9`` → 0.555..., ``true`` → True, ``Infinity`` → inf; None for anything else."""
    text = text.strip()
    if text in ("true", "false"):
        return text == "true"
    if text in ("Infinity", "+Infinity", "Inf"):
        return math.inf
    try:
        return float(Fraction(text))
    except (ValueError, ZeroDivisionError):
        return None


def _same(a: str, b: str) -> bool:
    try:
        return Fraction(a) == Fraction(b)
    except (ValueError, ZeroDivisionError):
        return a.strip() == b.strip()


def expectations(text: str, defines: dict[str, str]) -> dict[int, float | bool]:
    """Property index (as RESULT annotations count them) → expected value under ``defines``."""
    out: dict[int, float | bool] = {}
    for index, pinned, value in parse_result_annotations(text):
        if index in out or not all(k in defines and _same(defines[k], v) for k, v in pinned.items()):
            continue
        expected = expected_value(value)
        if expected is not None:
            out[index] = expected
    return out
