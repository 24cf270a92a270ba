"""Exact reachability values of small turn-based games and MDPs in rational arithmetic, the
reference for the sound engine's tests. Independent of the engine's solvers: it reads only the
explored choices (states, choices, successor distributions, who owns each state), turns each
probability into a :class:`~fractions.Fraction`, and solves

- an MDP by policy iteration with exact linear solves (the maximum: strict improvements from any
  policy end at the least fixed point; the minimum: first the states where the minimiser can
  avoid the target for ever, by a graph fixed point, then policy iteration where every policy
  leaves, so the fixed point is unique);
- a turn-based game by enumerating the minimiser's pure memoryless strategies (optimal ones
  exist for reachability) and solving the maximiser's MDP against each.
"""

from __future__ import annotations

from fractions import Fraction
from itertools import product

import numpy as np

Choices = list[list[dict[int, Fraction]]]  # per state, per choice: successor -> probability


def choices_of(explored, choice_filter=None) -> Choices:
    """The explored game's choices as exact distributions (``choice_filter(c)``: keep choice c)."""
    out: Choices = []
    for s in range(explored.n_states):
        here = []
        for c in range(explored.choice_offsets[s], explored.choice_offsets[s + 1]):
            if choice_filter is not None and not choice_filter(c):
                continue
            lo, hi = explored.trans_offsets[c], explored.trans_offsets[c + 1]
            dist: dict[int, Fraction] = {}
            for t, p in zip(explored.targets[lo:hi].tolist(), explored.probs[lo:hi].tolist()):
                dist[t] = dist.get(t, Fraction(0)) + Fraction(p).limit_denominator(10**6)
            here.append(dist)
        out.append(here)
    return out


def _solve(A: list[list[Fraction]], b: list[Fraction]) -> list[Fraction]:
    """Gaussian elimination over the rationals (A nonsingular)."""
    n = len(b)
    M = [row[:] + [bi] for row, bi in zip(A, b)]
    for col in range(n):
        pivot = next(r for r in range(col, n) if M[r][col] != 0)
        M[col], M[pivot] = M[pivot], M[col]
        inv = 1 / M[col][col]
        M[col] = [v * inv for v in M[col]]
        for r in range(n):
            if r != col and M[r][col] != 0:
                f = M[r][col]
                M[r] = [a - f * c for a, c in zip(M[r], M[col])]
    return [M[r][n] for r in range(n)]


def chain_reach(dists: list[dict[int, Fraction]], target: set[int], allowed: set[int]) -> list[Fraction]:
    """Probability of ``allowed U target`` in the Markov chain ``dists`` (one per state)."""
    n = len(dists)
    reach = set(target)
    changed = True
    while changed:  # states with a path to the target through allowed states
        changed = False
        for s in range(n):
            if s not in reach and s in allowed and any(t in reach for t in dists[s]):
                reach.add(s)
                changed = True
    live = sorted(reach - set(target))
    index = {s: i for i, s in enumerate(live)}
    A = [[Fraction(int(i == j)) for j in range(len(live))] for i in range(len(live))]
    b = [Fraction(0)] * len(live)
    for s in live:
        for t, p in dists[s].items():
            if t in target:
                b[index[s]] += p
            elif t in index:
                A[index[s]][index[t]] -= p
    x = _solve(A, b) if live else []
    return [Fraction(1) if s in target else (x[index[s]] if s in index else Fraction(0)) for s in range(n)]


def mdp_reach(choices: Choices, target: set[int], allowed: set[int], maximise: bool) -> list[Fraction]:
    """Max or min probability of ``allowed U target`` in the MDP ``choices``."""
    n = len(choices)
    region = set(range(n))
    if not maximise:  # value 0 where the minimiser avoids the target for ever: keep only the rest
        region = set(target)
        changed = True
        while changed:
            changed = False
            for s in range(n):
                if s not in region and s in allowed and all(any(t in region for t in d) for d in choices[s]):
                    region.add(s)
                    changed = True
    pick = [0] * n
    while True:
        dists = [choices[s][pick[s]] if s in region else {s: Fraction(1)} for s in range(n)]
        v = chain_reach(dists, target, allowed & region)
        improved = False
        for s in region - set(target):
            if s not in allowed:
                continue
            q = [sum(p * v[t] for t, p in d.items()) for d in choices[s]]
            best = max(q) if maximise else min(q)
            if best != q[pick[s]]:
                pick[s] = q.index(best)
                improved = True
        if not improved:
            return v


def game_reach(choices: Choices, maximiser: list[bool], target: set[int], allowed: set[int]) -> list[Fraction]:
    """The value of ``allowed U target`` in a turn-based game (``maximiser[s]``: the state's owner
    maximises), by enumerating the minimiser's pure memoryless strategies."""
    minimiser_states = [s for s in range(len(choices)) if not maximiser[s] and len(choices[s]) > 1]
    best = None
    for picks in product(*(range(len(choices[s])) for s in minimiser_states)):
        fixed = [list(c) for c in choices]
        for s, i in zip(minimiser_states, picks):
            fixed[s] = [choices[s][i]]
        v = mdp_reach(fixed, target, allowed, maximise=True)
        best = v if best is None else [min(a, b) for a, b in zip(best, v)]
    return best


def states_where(explored, mask: np.ndarray) -> set[int]:
    return set(np.flatnonzero(mask).tolist())
