"""What each tagged property asks of refinement: the bad states of a ``safety`` property and
the value it must have, and the value a ``functional`` property must keep.

A safety property is read as "no joint behaviour reaches a bad state":

- ``P... [F φ]`` / ``P... [F<=k φ]``: bad = φ; a query must be 0, a bound is its own verdict;
- ``P... [G φ]`` / ``P... [G<=k φ]``: bad = !φ; a query must be 1;
- ``P... [ψ U φ]``: bad = φ (conservatively: reaching φ at all), a query must be 0;
- ``R{c}... [C]`` / ``[C<=k]`` / ``[F φ]`` over a structure of state items: bad = a state
  with positive cost; a query must be 0.

A property's ``expect`` overrides the required value. Refinement removes every step into a bad
state, which makes a query 0 (resp. 1); a bounded property ``P<=q`` with q > 0 is then met with
room to spare (docs/refinement.md).

A probability's safe value (0, resp. 1) is compared exactly, not within the expectations' tolerance:
"no behaviour reaches a bad state" is a graph fact, and the engine's value is exactly 0 (resp. 1)
precisely where its prob0 precomputation (a graph algorithm) says so, and positive wherever some
path reaches a bad state. A probability of 1e-9 of a collision is a collision that can happen.

>>> from scmgc.ir.expr import Ref
>>> from scmgc.ir.props import Eventually, ProbOp, Property
>>> g = SafetyGoal.of(Property(ProbOp(Eventually(Ref("crash")), optimum="max"), "S", "safety"), None)
>>> g.bad, g.required, g.violated(0.25), g.violated(0.0), g.violated(1e-12)
(Ref(name='crash'), 0.0, True, False, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.ir.expr import FALSE, Binary, Expr, Lit, conj, disj, neg
from scmgc.ir.game import Game
from scmgc.ir.props import (
    CumulativeReward, Eventually, Globally, ProbOp, Property, ReachReward, RewardOp, Until,
)
from scmgc.verify.results import EXPECT_TOLERANCE, PropertyResult, ValueRange

#: Value tolerance when comparing property values before and after a rewrite.
VALUE_TOLERANCE = 1e-9


def property_name(prop: Property, index: int) -> str:
    return prop.name or f"property {index + 1}"


@dataclass(frozen=True)
class SafetyGoal:
    """A safety property as bad states plus the value the property must have (None: a bound,
    whose boolean value is the verdict) and, for a probability, the value that means "never
    bad" (0 or 1), which is compared exactly."""

    property: Property
    bad: Expr
    required: float | bool | None
    safe_value: float | None = None

    @staticmethod
    def of(prop: Property, game: Game | None) -> "SafetyGoal":
        f = prop.formula
        if isinstance(f, ProbOp):
            path = f.path
            if isinstance(path, Eventually):
                bad, safe_value = path.operand, 0.0
            elif isinstance(path, Globally):
                bad, safe_value = neg(path.operand), 1.0
            elif isinstance(path, Until):
                bad, safe_value = path.right, 0.0
            else:
                raise _unsupported(prop, "a probability of F, G or U")
        elif isinstance(f, RewardOp):
            if not isinstance(f.objective, (CumulativeReward, ReachReward)):
                raise _unsupported(prop, "an expected cost with C, C<=k or F")
            bad, safe_value = _positive_cost(prop, f, game), 0.0
        else:
            raise _unsupported(prop, "a P or R operator")
        required = prop.expect if prop.expect is not None else (None if f.bound is not None else safe_value)
        # a probability's 0 / 1 is exact (the graph precomputation); an expected cost's 0 may come
        # from value iteration descending from above, so it keeps the tolerance
        return SafetyGoal(prop, bad, required, safe_value if isinstance(f, ProbOp) else None)

    def violated(self, value) -> bool:
        """Whether ``value`` (in every initial state: a range must meet the goal at both ends)
        breaks the goal."""
        if value is None:
            return True
        if isinstance(value, ValueRange):
            return self.violated(value.lo) or self.violated(value.hi)
        if self.required is None or isinstance(value, bool):
            return not bool(value) if self.required is None else bool(value) != bool(self.required)
        if self.safe_value is not None and float(self.required) == self.safe_value:
            return float(value) != self.safe_value  # qualitative: any positive probability is a violation
        return not math.isclose(float(value), float(self.required), rel_tol=EXPECT_TOLERANCE, abs_tol=EXPECT_TOLERANCE)


def _positive_cost(prop: Property, f: RewardOp, game: Game | None) -> Expr:
    structures = list(game.rewards) if game is not None else []
    if isinstance(f.reward, str):
        structures = [r for r in structures if r.name == f.reward]
    elif isinstance(f.reward, int):
        structures = structures[f.reward - 1:f.reward]
    else:
        structures = structures[:1]
    if not structures:
        raise _unsupported(prop, "a reward structure of the model")
    parts = []
    for item in structures[0].items:
        if item.actions is not None:
            raise _unsupported(prop, "a cost of state items (this one charges transitions)")
        value = item.value
        parts.append(item.guard if isinstance(value, Lit) and value.value else
                     FALSE if isinstance(value, Lit) else conj(item.guard, Binary(">", value, Lit(0))))
    return disj(*parts)


def _unsupported(prop: Property, what: str) -> SpecError:
    return SpecError(Diagnostic(f"safety property {prop.name or ''} is not one refinement can enforce", prop.span,
                                hint=f"refinement needs {what}"))


def safety_goals(game: Game) -> list[SafetyGoal]:
    return [SafetyGoal.of(p, game) for p in game.properties if p.tag == "safety"]


def functional_ok(before: PropertyResult, after: PropertyResult) -> bool:
    """Whether a functional property keeps its value (or, with ``expect``, still meets it)."""
    if before.property.expect is not None and before.satisfied:
        return bool(after.satisfied)
    a, b = before.value, after.value
    if a is None or b is None:
        return a is b
    if isinstance(a, bool) or isinstance(b, bool):
        return bool(a) == bool(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return math.isclose(a, b, rel_tol=EXPECT_TOLERANCE, abs_tol=VALUE_TOLERANCE)
