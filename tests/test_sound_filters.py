"""``filter(...)`` under ``--sound`` (scmgc/verify/sound_filters.py): intervals that contain the
exact value and are at most the precision wide, conditions decided where the bounds decide them.

Exact values per state, by hand from the fixtures' own comments:

- mdp/end_component.prism, s = 0..3: Pmax [F "win"] = 3/5, 3/5, 1, 0 (try again and again:
  x = 3/10 + x/2); Pmin [G !"win"] = 2/5, 2/5, 0, 1 (one minus the former, s=3 lost for ever).
- mdp/total_reward.prism, s = 0..3: R{"cost"}min [C] = 12/5, 14/5, 1, 0 (fast for ever:
  V0 = 1 + V1/2, V1 = 2 + V0/3); R{"cost"}max [C] = 5, 11/3, 1, 0 (slow: 4 + 1).
- csg/stay_or_gamble.prism, s = 0..2: <<p1>> Pmax [F "won"] = 2 - sqrt(2), 1, 0.
- csg/hide_or_run.prism, s = 0..2: <<p1>> Pmax [F<=4 "home"] = 4/5, 1, 0.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from scmgc import models
from scmgc.prism_import import parse_properties
from scmgc.verify import explore
from scmgc.verify.check import check_explored
from scmgc.verify.results import ValueRange
from scmgc.verify.sound import Precision
from scmgc.verify.sound_filters import sound_filter

FIXTURES = Path(__file__).parent / "fixtures"
PRECISION = 1e-8
ROOT2 = math.sqrt(2)
END = "mdp/end_component.prism"
TOTAL = "mdp/total_reward.prism"
GAMBLE = "csg/stay_or_gamble.prism"


def sound(model: str, prop: str, constants: dict | None = None):
    game, _, _ = models.load_for_check(FIXTURES / model, None, constants or {})
    return check_explored(explore(game), parse_properties(prop, game), sound=Precision(PRECISION))[0]


# (model, constants, filter property, exact value)
NUMERIC = [
    (END, {}, 'filter(max, Pmax=? [ F "win" ], s<=1)', 3 / 5),
    (END, {}, 'filter(min, Pmax=? [ F "win" ])', 0.0),
    (END, {}, 'filter(sum, Pmax=? [ F "win" ])', 11 / 5),
    (END, {}, 'filter(avg, Pmax=? [ F "win" ])', 11 / 20),
    (END, {}, 'filter(avg, Pmin=? [ G !"win" ])', 9 / 20),
    (END, {}, 'filter(first, Pmax=? [ F "win" ], s>=1)', 3 / 5),
    (END, {}, 'filter(state, Pmin=? [ G !"win" ], s=1)', 2 / 5),
    (END, {}, 'filter(print, Pmax=? [ F "win" ])', 3 / 5),  # the operand's value in the initial state
    (TOTAL, {}, 'filter(sum, R{"cost"}min=? [ C ])', 31 / 5),  # four states' widths add up: tightened
    (TOTAL, {}, 'filter(max, R{"cost"}max=? [ C ], s>=1)', 11 / 3),
    (TOTAL, {}, 'filter(avg, R{"cost"}min=? [ C ], s<=1)', 13 / 5),
    (GAMBLE, {}, 'filter(sum, <<p1>> Pmax=? [ F "won" ])', 3 - ROOT2),
    (GAMBLE, {}, 'filter(max, <<p1>> Pmax=? [ F "won" ], s!=1)', 2 - ROOT2),
    (GAMBLE, {"can_stay": "true"}, 'filter(avg, <<p2>> Pmax=? [ G !"won" ], s<=1)', (ROOT2 - 1) / 2),
    ("csg/hide_or_run.prism", {}, 'filter(min, <<p1>> Pmax=? [ F<=4 "home" ], s<=1)', 4 / 5),
]


@pytest.mark.parametrize("model, constants, prop, value", NUMERIC, ids=[f"{m}:{p}" for m, _, p, _ in NUMERIC])
def test_filter_interval_contains_the_exact_value(model, constants, prop, value):
    result = sound(model, prop, constants)
    assert result.unsupported is None, result.unsupported
    lo, hi = result.interval
    assert hi - lo <= PRECISION
    assert lo - 1e-15 <= value <= hi + 1e-15, (result.interval, value)
    assert result.value == pytest.approx(value, abs=PRECISION) and not result.undecided


def test_range_filter_bounds_both_ends():
    """R{"cost"}min [C] over s <= 2 ranges over [1, 14/5]: the interval holds it, each end's
    midpoint is within the precision."""
    result = sound(TOTAL, 'filter(range, R{"cost"}min=? [ C ], s<=2)')
    lo, hi = result.interval
    assert isinstance(result.value, ValueRange)
    assert lo <= 1.0 and 14 / 5 <= hi and (1.0 - lo) + (hi - 14 / 5) <= PRECISION
    assert result.value.lo == pytest.approx(1.0, abs=PRECISION)
    assert result.value.hi == pytest.approx(14 / 5, abs=PRECISION)


# (model, filter property, value: a bool, a count, or None where undecided, interval of an undecided one)
CONDITIONS = [
    # Pmax [F "win"] >= 0.6 is undecided in s=0 and s=1 (their value is the bound); s=2 surely holds
    (END, 'filter(exists, Pmax>=0.6 [ F "win" ])', True, None),
    (END, 'filter(forall, Pmax>=0.6 [ F "win" ])', False, None),  # s=3 surely fails
    (END, 'filter(forall, Pmax>=0.6 [ F "win" ], s<=1)', None, (False, True)),
    (END, 'filter(exists, Pmax>=0.6 [ F "win" ], s<=1)', None, (False, True)),
    (END, 'filter(forall, Pmax>0.5 [ F "win" ], s<=2)', True, None),
    (END, 'filter(exists, Pmax<0.5 [ F "win" ], s<=1)', False, None),
    (END, 'filter(count, Pmax>0.5 [ F "win" ])', 3, None),
    (END, 'filter(count, Pmax>=0.6 [ F "win" ])', None, (1, 3)),
    (END, 'filter(first, Pmax>=0.6 [ F "win" ], s>=2)', True, None),
    (END, 'filter(state, Pmax>=0.6 [ F "win" ], s=0)', None, (False, True)),
    (END, 'filter(forall, Pmax>0.5 [ F "win" ] | s=3)', True, None),  # an exact condition inside logic
    # argmin / argmax where the bounds determine them: s=3 (the only 0), s=2 (the only 1)
    (END, 'filter(count, filter(argmin, Pmax=? [ F "win" ]))', 1, None),
    (END, 'filter(count, filter(argmax, Pmax=? [ F "win" ]) | s=0)', 2, None),
    (END, 'filter(forall, filter(argmax, Pmax=? [ F "win" ]) => s=2)', True, None),
    # 2 - sqrt(2) = 0.585786... is below 0.5858 in s=0; s=2 has 0
    (GAMBLE, 'filter(exists, <<p1>> Pmax>=0.5858 [ F "won" ], s!=1)', False, None),
    (GAMBLE, 'filter(count, <<p1>> Pmax>0.5857 [ F "won" ])', 2, None),
]


@pytest.mark.parametrize("model, prop, value, interval", CONDITIONS, ids=[f"{m}:{p}" for m, p, _, _ in CONDITIONS])
def test_filter_condition_decided_only_where_the_bounds_decide_it(model, prop, value, interval):
    result = sound(model, prop)
    assert result.unsupported is None, result.unsupported
    assert result.value == value and type(result.value) is type(value)
    assert result.undecided is (value is None)
    if interval is not None:
        assert result.interval == interval


@pytest.mark.parametrize("prop, message", [
    ('filter(argmax, Pmax=? [ F "win" ], s<=1)', "`filter(argmax, ...)` is not determined by the bounds: 2 states"),
    ('filter(argmin, Pmax=? [ F "win" ], s<=2)', "`filter(argmin, ...)` is not determined by the bounds: 2 states"),
    ('filter(forall, Pmax>=0.6 [ F "win" ] | s=3)', 'Pmax>=0.6 [ F "win" ]` inside `Pmax>=0.6 [ F "win" ] | s = 3`'),
    ('filter(max, Pmax=? [ F "win" ] + 1)', 'is undecided or inexact in some states'),
    ('filter(max, Pmax=? [ F "win" ], Pmax>=0.6 [ F "win" ])', 'the nested `Pmax>=0.6 [ F "win" ]` is undecided'),
])
def test_filter_not_determined_by_the_bounds_is_unsupported_with_the_reason(prop, message):
    result = sound(END, prop)
    assert result.value is None and message in result.unsupported


@pytest.mark.parametrize("op, lo, hi, bounds", [
    ("min", [0.1, 0.3], [0.2, 0.4], (0.1, 0.2)),
    ("max", [0.1, 0.3], [0.2, 0.4], (0.3, 0.4)),
    ("sum", [0.1, 0.3], [0.2, 0.4], (0.4, 0.6000000000000001)),
    ("avg", [0.1, 0.3], [0.2, 0.4], (0.2, 0.30000000000000004)),
    ("range", [0.1, 0.3], [0.2, 0.4], (0.1, 0.4)),
    ("forall", [True, False], [True, True], (False, True)),
    ("exists", [True, False], [True, True], (True, True)),
    ("count", [True, False], [True, True], (1, 2)),
])
def test_filter_rules_on_given_bounds(op, lo, hi, bounds):
    out = sound_filter(op, np.array(lo), np.array(hi), np.array([True, True]))
    assert (out.lo, out.hi) == bounds
