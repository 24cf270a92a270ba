"""Simplifying a forbid condition without changing what it forbids.

A condition ``W`` only matters where the forbidden action could be taken at all (its own
guard, the *context*). A conjunct (or a disjunct inside one) is dropped when the condition without
it agrees with ``W`` on every state of the variables' domain inside the context — checked
exhaustively with numpy over the product of the ranges of the variables ``W`` mentions (up to
:data:`MAX_DOMAIN` states; above that only the syntactic folding is done). Being an equivalence
over the whole domain, not only the reachable states, the simplified rule forbids exactly the
same steps in any model the rule is later used in.

>>> import numpy as np
>>> from scmgc.ir.expr import Binary, Lit, Ref, conj
>>> from scmgc.ir.printer import print_expr
>>> dom = Domain({"x": 0, "y": 1}, np.array([0, 0]), np.array([3, 3]), {})
>>> w = conj(Binary("<", Ref("x"), Lit(3)), Binary("=", Binary("+", Ref("x"), Lit(1)), Ref("y")))
>>> print_expr(simplify(w, Lit(True), dom))
'x + 1 = y'
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from scmgc.ir.expr import FALSE, TRUE, Binary, Expr, conj, disj, free_names
from scmgc.verify.compile import ExprCompiler, Scalar

#: Most states an equivalence check enumerates.
MAX_DOMAIN = 1 << 22


def conjuncts(e: Expr) -> list[Expr]:
    if isinstance(e, Binary) and e.op == "&":
        return conjuncts(e.left) + conjuncts(e.right)
    return [e]


def disjuncts(e: Expr) -> list[Expr]:
    if isinstance(e, Binary) and e.op == "|":
        return disjuncts(e.left) + disjuncts(e.right)
    return [e]


@dataclass(frozen=True)
class Domain:
    """The variables (name → column), their ranges and the constants' values."""

    columns: Mapping[str, int]
    lows: np.ndarray
    highs: np.ndarray
    constants: Mapping[str, Scalar]

    def states(self, names: set[str]) -> np.ndarray | None:
        """Every combination of values of the variables ``names`` (the others at their lows)."""
        cols = sorted(self.columns[n] for n in names if n in self.columns)
        sizes = [int(self.highs[c] - self.lows[c] + 1) for c in cols]
        total = int(np.prod(sizes, dtype=float)) if sizes else 1
        if total > MAX_DOMAIN:
            return None
        S = np.tile(self.lows, (total, 1)).astype(np.int64)
        if cols:
            grid = np.indices(sizes).reshape(len(cols), -1)
            for k, c in enumerate(cols):
                S[:, c] = grid[k] + self.lows[c]
        return S

    def evaluate(self, e: Expr, S: np.ndarray) -> np.ndarray:
        value = ExprCompiler(self.columns, self.constants).compile(e)(S)
        return np.broadcast_to(np.asarray(value, dtype=bool), (len(S),))


def simplify(condition: Expr, context: Expr, domain: Domain) -> Expr:
    """``condition`` with the conjuncts (and disjuncts of conjuncts) that do not matter inside
    ``context`` removed, and duplicates dropped."""
    parts = list(dict.fromkeys(conjuncts(condition)))
    if FALSE in parts:
        return FALSE
    parts = [p for p in parts if p != TRUE]
    S = domain.states(free_names(conj(context, *parts)))
    if S is None:
        return conj(*parts)
    inside = domain.evaluate(context, S)
    if not inside.any():
        return FALSE
    S = S[inside]
    # Each conjunct (and each disjunct of one) is evaluated once; a candidate is then a
    # combination of those arrays, so trying one costs an `&`, not a compile and an evaluation.
    values = [domain.evaluate(p, S) for p in parts]
    reference = np.logical_and.reduce(values, initial=True, axis=0) if values else np.ones(len(S), bool)
    if not reference.any():
        return FALSE

    def same(arrays: list[np.ndarray]) -> bool:
        return bool(np.array_equal(np.logical_and.reduce(arrays, axis=0) if arrays else np.ones(len(S), bool),
                                   reference))

    k = 0
    while k < len(parts):
        if same(values[:k] + values[k + 1:]):
            del parts[k], values[k]
            continue
        options = list(dict.fromkeys(disjuncts(parts[k])))
        option_values = [domain.evaluate(o, S) for o in options] if len(options) > 1 else [values[k]]
        j = 0
        while len(options) > 1 and j < len(options):
            fewer = option_values[:j] + option_values[j + 1:]
            if same(values[:k] + [np.logical_or.reduce(fewer, axis=0)] + values[k + 1:]):
                del options[j], option_values[j]
                continue
            j += 1
        parts[k] = disj(*options)
        values[k] = np.logical_or.reduce(option_values, axis=0)
        k += 1
    return conj(*parts) if parts else TRUE
