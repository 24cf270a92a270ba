"""How many steps from the initial states a property looks: the exploration depth that gives
every property its value on the full model (``None``: the whole reachable model is needed).

``explore(game, depth=k)`` expands states up to k steps from the initial states; a state found
in round k keeps a self-loop instead of its successors. A property whose value at the initial
states depends only on the first k steps is therefore exact on that model, e.g. ``F<=k phi``,
``C<=k`` and ``I=k``, while an unbounded ``F``, ``U``, ``G``, ``C`` or reward-reachability
``R [F phi]`` needs the whole model. Nested operators add up: ``P [F<=3 P>0.5 [X a]]`` looks
four steps ahead. The built-in label ``"deadlock"`` needs one more step (a state at the depth
bound has not been expanded, so whether it deadlocks is not known).

>>> from scmgc.ir.expr import LabelRef, Lit
>>> from scmgc.ir import props as P
>>> steps = lambda e: int(e.value)
>>> goal = LabelRef("goal")
>>> property_depth(P.ProbOp(P.Eventually(goal, Lit(6)), optimum="max"), steps)
6
>>> property_depth(P.ProbOp(P.Eventually(P.ProbOp(P.Next(goal), bound=P.Bound(">", Lit(0.5))), Lit(3))), steps)
4
>>> property_depth(P.RewardOp(P.ReachReward(goal), optimum="min"), steps) is None
True
>>> property_depth(P.ProbOp(P.Globally(LabelRef("deadlock"), Lit(2)), optimum="min"), steps)
3
"""

from __future__ import annotations

from typing import Callable, Iterable, Mapping

from scmgc.ir import props as P
from scmgc.ir.expr import Expr, LabelRef

#: Evaluates a step bound (an expression over constants) to an int.
StepEvaluator = Callable[[Expr], int]


def property_depth(formula: Expr, steps: StepEvaluator, labels: Mapping[str, Expr] | None = None) -> int | None:
    """Steps ``formula`` looks ahead of the state it is evaluated in; None when unbounded.
    ``labels``: the model's label definitions, looked through for ``"deadlock"``."""
    labels = labels or {}

    def state(e: Expr, seen: frozenset[str] = frozenset()) -> int | None:
        if isinstance(e, P.ProbOp):
            return path(e.path)
        if isinstance(e, P.RewardOp):
            return objective(e.objective)
        if isinstance(e, LabelRef):
            if e.name == "deadlock":
                return 1
            if e.name in labels and e.name not in seen:
                return state(labels[e.name], seen | {e.name})
            return 0
        return deepest(state(c, seen) for c in e.children())

    def path(e: Expr) -> int | None:
        if isinstance(e, P.Next):
            return plus(1, state(e.operand))
        if isinstance(e, (P.Until, P.Eventually, P.Globally)):
            if e.bound is None:
                return None
            return plus(steps(e.bound), deepest(state(c) for c in e.children()))
        return state(e)

    def objective(e: Expr) -> int | None:
        if isinstance(e, P.CumulativeReward):
            return None if e.bound is None else steps(e.bound)
        if isinstance(e, P.InstantReward):
            return steps(e.step)
        return None  # R [F phi]: reward until a target, however far

    return state(formula)


def exploration_depth(formulas: Iterable[Expr], steps: StepEvaluator,
                      labels: Mapping[str, Expr] | None = None) -> int | None:
    """The deepest of ``formulas``' depths (0 for none); None when one of them is unbounded."""
    return deepest((property_depth(f, steps, labels) for f in formulas), empty=0)


def deepest(depths: Iterable[int | None], empty: int = 0) -> int | None:
    out = empty
    for d in depths:
        if d is None:
            return None
        out = max(out, d)
    return out


def plus(k: int, d: int | None) -> int | None:
    return None if d is None else k + d
