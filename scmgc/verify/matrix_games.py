"""Values of many zero-sum matrix games at once: the per-iteration core of concurrent games.

A batch is an array ``M`` of shape (games, m, k); the row player maximises, mixed strategies.
Every game goes down the cheapest path that decides it, all paths vectorised over the batch:

1. a pure saddle point (``max min = min max``; every 1 x k and m x 1 game has one);
2. two rows (or two columns): the maximum of the lower envelope of k lines, in closed form;
3. a *support* remembered from an earlier call (a :class:`SupportCache`): the square linear
   system "the row mix equalises the support's columns, the column mix the support's rows",
   solved batched and accepted only if the two mixes are a certified equilibrium of the whole
   game (no row or column outside beats the value). Value iteration changes the entries a
   little per iteration, so the optimal supports rarely change: this is the warm start;
   small games without one (3 x 3: 10 candidate supports) try every square support pair;
4. the rest in one LP whose independent blocks are the games (HiGHS), whose solution also
   gives the supports for the next call.

Infinite entries (rewards of states that never reach their target) are allowed: a row with a
``-inf`` entry is never played by the maximiser, a column with ``+inf`` never by the minimiser,
and the value is infinite if one side has no other action.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from scmgc.verify.errors import Unsupported

#: Relative tolerance of a certified equilibrium, and of "lower = upper" for a saddle point.
CERTIFY = 1e-11
#: LP probabilities below this are noise, not part of a support.
SUPPORT_MIN = 1e-9
#: Games with at most this many square support pairs (size >= 2) are tried on each before an LP.
MAX_CANDIDATES = 64


@dataclass
class SupportCache:
    """Per game of a batch that keeps its shape across calls: the rows and columns of the last
    optimal mixed strategies found by LP (mutable: value iteration refreshes it every call)."""

    rows: np.ndarray
    cols: np.ndarray
    known: np.ndarray = field(init=False)

    def __post_init__(self):
        self.known = np.zeros(len(self.rows), bool)

    @classmethod
    def empty(cls, n: int, m: int, k: int) -> "SupportCache":
        return cls(np.zeros((n, m), bool), np.zeros((n, k), bool))


def batch_values(M: np.ndarray, cache: SupportCache | None = None) -> np.ndarray:
    """Values of the games ``M`` (games x m x k) for the maximising row player.

    >>> pennies = np.array([[1., 0.], [0., 1.]])
    >>> rps = np.array([[0., -1., 1.], [1., 0., -1.], [-1., 1., 0.]])
    >>> batch_values(np.stack([pennies, 1 - pennies])).tolist()
    [0.5, 0.5]
    >>> batch_values(rps[None]).round(12).tolist()
    [0.0]
    """
    n, m, k = M.shape
    values = np.empty(n)
    M, decided = _without_infinities(M, values)
    open_ = np.flatnonzero(~decided)
    if not len(open_):
        return values
    Mo = M[open_] if len(open_) < n else M
    lower = reduce_short(np.maximum, reduce_short(np.minimum, Mo, 2), 1)
    upper = reduce_short(np.minimum, reduce_short(np.maximum, Mo, 1), 1)
    values[open_] = lower
    hard = open_[upper - lower > CERTIFY * np.maximum(1.0, np.abs(upper))]
    if not len(hard):
        return values
    if m == 2:
        values[hard] = two_rows(M[hard])
    elif k == 2:
        values[hard] = -two_rows(-M[hard].transpose(0, 2, 1))
    else:
        values[hard] = _general(M, hard, cache)
    return values


def optimal_strategies(M: np.ndarray, cache: SupportCache | None = None,
                       remember: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Optimal mixed strategies (rows, columns) of the games ``M``: pure at saddle points, from
    the remembered supports where they certify, else from one LP (its duals for the columns).
    ``remember`` (with a ``cache``): small games the cache does not decide try every square
    support first (exact mixes, no LP), the LP's mixes are :func:`sharpened` to rounding accuracy
    (so every mix returned is exact up to rounding where its game allows), and the supports found
    go into the cache, so the next call re-solves them instead of calling the LP again. Off by
    default: the plain engine's strategies stay exactly what they were.

    >>> x, y = optimal_strategies(np.array([[[3., 0.], [0., 1.]], [[3., 1.], [4., 2.]]]))
    >>> x.round(6).tolist(), y.round(6).tolist()
    ([[0.25, 0.75], [0.0, 1.0]], [[0.25, 0.75], [0.0, 1.0]])
    """
    n, m, k = M.shape
    M, _ = _without_infinities(M, np.empty(n))
    row_min, col_max = M.min(axis=2), M.max(axis=1)
    lower, upper = row_min.max(axis=1), col_max.min(axis=1)
    x, y = np.zeros((n, m)), np.zeros((n, k))
    x[np.arange(n), row_min.argmax(axis=1)] = 1.0
    y[np.arange(n), col_max.argmin(axis=1)] = 1.0
    hard = np.flatnonzero(upper - lower > CERTIFY * np.maximum(1.0, np.abs(upper)))
    if cache is not None and len(hard):
        known = hard[cache.known[hard]]
        values, X, Y = _on_supports(M[known], cache.rows[known], cache.cols[known])
        done = np.isfinite(values)
        x[known[done]], y[known[done]] = X[done], Y[done]
        hard = np.setdiff1d(hard, known[done])
    if remember and cache is not None and len(hard):
        found, rows, cols = enumerate_supports(M[hard])
        done = np.isfinite(found)
        if done.any():
            _, x[hard[done]], y[hard[done]] = _on_supports(M[hard[done]], rows[done], cols[done])
            cache.rows[hard[done]], cache.cols[hard[done]], cache.known[hard[done]] = rows[done], cols[done], True
        hard = hard[~done]
    if len(hard):
        _, xs, ys = solve_matrix_games(list(M[hard]), with_columns=True)
        x[hard] = np.clip(np.array(xs), 0.0, None)
        x[hard] /= x[hard].sum(axis=1, keepdims=True)
        y[hard] = np.array(ys)
        if remember and cache is not None:
            x[hard], y[hard] = sharpened(M[hard], x[hard], y[hard])
            cache.rows[hard], cache.cols[hard], cache.known[hard] = x[hard] > SUPPORT_MIN, y[hard] > SUPPORT_MIN, True
    if remember:  # distributions, not just solutions of the equalising systems (a bound needs one)
        x, y = np.clip(x, 0.0, None), np.clip(y, 0.0, None)
        x, y = x / x.sum(axis=1, keepdims=True), y / y.sum(axis=1, keepdims=True)
    return x, y


def sharpened(M: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mixes ``x``, ``y`` of the games ``M`` (say from the LP, accurate to its tolerance, ~1e-9)
    re-solved on their own supports by the equalising linear systems, where those are square and
    the result is a certified equilibrium: accurate to rounding. Others are returned as given.

    >>> M = np.array([[[1.0, 0.25], [0.0, 1.0]]])
    >>> x, y = sharpened(M, np.array([[0.57, 0.43]]), np.array([[0.43, 0.57]]))
    >>> (x * 7).round(12).tolist(), (y * 7).round(12).tolist()
    ([[4.0, 3.0]], [[3.0, 4.0]])
    """
    rows, cols = x > SUPPORT_MIN, y > SUPPORT_MIN
    values, X, Y = np.full(len(M), np.nan), np.zeros(rows.shape), np.zeros(cols.shape)
    pure = (rows.sum(axis=1) == 1) & (cols.sum(axis=1) == 1)  # most games: no linear system to solve
    for part, solve in ((np.flatnonzero(pure), _on_pure_supports), (np.flatnonzero(~pure), _on_supports)):
        if len(part):
            values[part], X[part], Y[part] = solve(M[part], rows[part], cols[part])
    ok = np.isfinite(values)
    rest = np.flatnonzero(~ok & (rows.sum(axis=1) + cols.sum(axis=1) > 2))  # not pure: try other supports
    if len(rest):
        found, r, c = enumerate_supports(M[rest])
        done = rest[np.isfinite(found)]
        if len(done):
            _, X[done], Y[done] = _on_supports(M[done], r[np.isfinite(found)], c[np.isfinite(found)])
            ok[done] = True
    x, y = x.copy(), y.copy()
    x[ok] = np.clip(X[ok], 0.0, None) / np.clip(X[ok], 0.0, None).sum(axis=1, keepdims=True)
    y[ok] = np.clip(Y[ok], 0.0, None) / np.clip(Y[ok], 0.0, None).sum(axis=1, keepdims=True)
    return x, y


def reduce_short(ufunc, A: np.ndarray, axis: int) -> np.ndarray:
    """``ufunc.reduce(A, axis)`` as elementwise operations over the slices of a short axis: far
    faster than numpy's reduction along an axis of length 2 or 3 (this is most of an iteration).

    >>> reduce_short(np.minimum, np.arange(12.).reshape(2, 2, 3), 2).tolist()
    [[0.0, 3.0], [6.0, 9.0]]
    """
    A = np.moveaxis(A, axis, 0)
    out = A[0].copy()
    for part in A[1:]:
        ufunc(out, part, out=out)
    return out


def _without_infinities(M: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Replace the rows with a ``-inf`` entry (columns with ``+inf``) by a finite row (column)
    below (above) every finite entry, so that they are strictly dominated; games where one side
    has only such actions are decided: their value goes into ``values``."""
    bad = np.isinf(M)
    if not bad.any():
        return M, np.zeros(len(M), bool)
    M = M.copy()
    bad_rows = (M == -np.inf).any(axis=2)
    bad_cols = (M == np.inf).any(axis=1)
    low = np.where(bad, np.inf, M).min(axis=(1, 2))
    high = np.where(bad, -np.inf, M).max(axis=(1, 2))
    low = np.where(np.isfinite(low), low, 0.0) - 1.0
    high = np.where(np.isfinite(high), high, 0.0) + 1.0
    no_rows = bad_rows.all(axis=1)
    no_cols = bad_cols.all(axis=1) & ~no_rows
    values[no_rows] = -np.inf
    values[no_cols] = np.inf
    M = np.where(bad_rows[:, :, None], low[:, None, None], M)
    M = np.where(bad_cols[:, None, :] & ~bad_rows[:, :, None], high[:, None, None], M)
    M = np.where(np.isinf(M), high[:, None, None], M)  # +inf in a bad row: dominated anyway
    return M, no_rows | no_cols


def two_rows(M: np.ndarray) -> np.ndarray:
    """Values of 2 x k games: the row player's mix (p, 1-p) earns ``min_j b_j + p (a_j - b_j)``
    against column j, a concave piecewise-linear function of p whose maximum lies at p = 0, 1 or
    where two of the lines cross.

    >>> two_rows(np.array([[[3., 0., 2.], [0., 1., 1.]]])).round(12).tolist()
    [0.75]
    """
    low = M.min(axis=(1, 2), keepdims=True)
    M = M - low  # shifted first: no cancellation when entries differ little
    a, b = M[:, 0, :], M[:, 1, :]
    slope = a - b
    j, l = np.triu_indices(M.shape[2], k=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = (b[:, l] - b[:, j]) / (slope[:, j] - slope[:, l])
    cross = np.where(np.isfinite(cross), np.clip(cross, 0.0, 1.0), 0.0)
    p = np.concatenate([np.zeros((len(M), 1)), np.ones((len(M), 1)), cross], axis=1)
    earned = (b[:, None, :] + p[:, :, None] * slope[:, None, :]).min(axis=2)
    return earned.max(axis=1) + low[:, 0, 0]


def _general(M: np.ndarray, hard: np.ndarray, cache: SupportCache | None) -> np.ndarray:
    """Values of the games ``M[hard]`` (at least 3 x 3): remembered supports first, then LP."""
    out = np.full(len(hard), np.nan)
    if cache is not None:
        known = np.flatnonzero(cache.known[hard])
        if len(known):
            out[known] = _on_supports(M[hard[known]], cache.rows[hard[known]], cache.cols[hard[known]])[0]
    left = np.flatnonzero(np.isnan(out))
    if len(left):
        found, rows, cols = enumerate_supports(M[hard[left]])
        done = np.isfinite(found)
        out[left[done]] = found[done]
        if cache is not None:
            g = hard[left[done]]
            cache.rows[g], cache.cols[g], cache.known[g] = rows[done], cols[done], True
        left = left[~done]
    if len(left):
        values, xs, ys = solve_matrix_games(list(M[hard[left]]), with_columns=True)
        out[left] = values
        if cache is not None:
            g = hard[left]
            cache.rows[g] = np.array(xs) > SUPPORT_MIN
            cache.cols[g] = np.array(ys) > SUPPORT_MIN
            cache.known[g] = True
    return out


def enumerate_supports(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Values of small games (at most ``MAX_CANDIDATES`` square supports of size >= 2, e.g. 10 for
    3 x 3) by trying every square support pair, batched: a game whose equalising mixes on one are
    a certified equilibrium is decided without an LP (a nondegenerate game always has one). NaN
    where none certifies (degenerate games: the LP decides them); the supports that did.

    >>> rps = np.array([[0., -1., 1.], [1., 0., -1.], [-1., 1., 0.]])
    >>> values, rows, cols = enumerate_supports(np.stack([rps, rps + 1]))
    >>> values.round(12).tolist(), rows.tolist()
    ([0.0, 1.0], [[True, True, True], [True, True, True]])
    """
    n, m, k = M.shape
    out = np.full(n, np.nan)
    rows, cols = np.zeros((n, m), bool), np.zeros((n, k), bool)
    sizes = range(2, min(m, k) + 1)
    if sum(math.comb(m, size) * math.comb(k, size) for size in sizes) > MAX_CANDIDATES:
        return out, rows, cols
    for size in sizes:
        for R in itertools.combinations(range(m), size):
            for C in itertools.combinations(range(k), size):
                todo = np.flatnonzero(np.isnan(out))
                if not len(todo):
                    return out, rows, cols
                r, c = np.zeros((len(todo), m), bool), np.zeros((len(todo), k), bool)
                r[:, R], c[:, C] = True, True
                values = _on_supports(M[todo], r, c)[0]
                ok = np.isfinite(values)
                out[todo[ok]], rows[todo[ok]], cols[todo[ok]] = values[ok], r[ok], c[ok]
    return out, rows, cols


def _on_supports(M: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Values of games from candidate supports (bool masks), NaN where the candidate is not
    square, singular, or its equalising mixes are not an equilibrium of the whole game; and the
    two mixes (rows, columns) where they are."""
    out = np.full(len(M), np.nan)
    X_all, Y_all = np.zeros(rows.shape), np.zeros(cols.shape)
    size = rows.sum(axis=1)
    for s in np.unique(size[size == cols.sum(axis=1)]):
        at = np.flatnonzero((size == s) & (cols.sum(axis=1) == s))
        r = np.nonzero(rows[at])[1].reshape(len(at), s)
        c = np.nonzero(cols[at])[1].reshape(len(at), s)
        A = M[at[:, None, None], r[:, :, None], c[:, None, :]]  # (games, s, s)
        x, v = _equalise(A.transpose(0, 2, 1))  # x^T A = v on the support's columns
        y, w = _equalise(A)  # A y = w on the support's rows
        X = np.zeros(rows[at].shape)
        Y = np.zeros(cols[at].shape)
        np.put_along_axis(X, r, x, axis=1)
        np.put_along_axis(Y, c, y, axis=1)
        Ma = M[at]
        earns = np.einsum("gi,gij->gj", X, Ma).min(axis=1)  # the row mix against every column
        concedes = np.einsum("gij,gj->gi", Ma, Y).max(axis=1)  # the column mix against every row
        scale = CERTIFY * np.maximum(1.0, np.abs(Ma).max(axis=(1, 2)))
        ok = ((x >= -scale[:, None]).all(axis=1) & (y >= -scale[:, None]).all(axis=1)
              & (concedes - earns <= scale) & np.isfinite(v) & np.isfinite(w))
        out[at[ok]] = (earns[ok] + concedes[ok]) / 2
        X_all[at[ok]], Y_all[at[ok]] = X[ok], Y[ok]
    return out, X_all, Y_all


def _on_pure_supports(M: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_on_supports` for one row and one column per game (a candidate saddle point),
    without the equalising systems: the row's minimum and the column's maximum must meet."""
    g = np.arange(len(M))
    i, j = rows.argmax(axis=1), cols.argmax(axis=1)
    earns, concedes = M[g, i, :].min(axis=1), M[g, :, j].max(axis=1)
    ok = concedes - earns <= CERTIFY * np.maximum(1.0, np.abs(M).max(axis=(1, 2)))
    X, Y = np.where(ok[:, None], rows, False).astype(float), np.where(ok[:, None], cols, False).astype(float)
    return np.where(ok, (earns + concedes) / 2, np.nan), X, Y


def _equalise(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per game, the mix ``y`` (summing to 1) with ``A y`` constant, and that constant; NaN
    where the system is singular."""
    g, s, _ = A.shape
    K = np.zeros((g, s + 1, s + 1))
    K[:, :s, :s] = A
    K[:, :s, s] = -1.0
    K[:, s, :s] = 1.0
    rhs = np.zeros((g, s + 1))
    rhs[:, s] = 1.0
    sol = np.full((g, s + 1), np.nan)
    regular = np.abs(np.linalg.det(K)) > 1e-300
    if regular.any():
        with np.errstate(all="ignore"):
            sol[regular] = np.linalg.solve(K[regular], rhs[regular][:, :, None])[:, :, 0]
    return sol[:, :s], sol[:, s]


def solve_matrix_games(games: list[np.ndarray], with_columns: bool = False):
    """Value and an optimal mixed strategy of the row player (maximising) of each matrix game,
    from one LP whose blocks are the games: per game (m x k, B) variables x_1..x_m, v;
    v <= sum_i x_i B_ij for every column j, sum x = 1; maximise the sum of the v's. Entries are
    rescaled into [1, 2] so values are positive and differences far above HiGHS' tolerances.
    ``with_columns``: also the column player's optimal strategies (the LP's duals).

    >>> rps = np.array([[0., -1., 1.], [1., 0., -1.], [-1., 1., 0.]])
    >>> values, strategies = solve_matrix_games([rps, np.array([[3., 0.], [0., 1.]])])
    >>> values.round(6).tolist(), [s.round(6).tolist() for s in strategies]
    ([0.0, 0.75], [[0.333333, 0.333333, 0.333333], [0.25, 0.75]])
    """
    from scipy.optimize import linprog  # imported on first need: ~0.7 s, and most runs never need it

    ub_rows, ub_cols, ub_vals, eq_rows, eq_cols = [], [], [], [], []
    n_var = n_ub = 0
    starts, ub_starts, scales = [], [], []
    for b, A in enumerate(games):
        m, k = A.shape
        low, span = A.min(), A.max() - A.min()
        span = span if span > 0 else 1.0
        B = (A - low) / span + 1.0
        scales.append((low, span))
        ub_rows += [n_ub + np.repeat(np.arange(k), m), n_ub + np.arange(k)]
        ub_cols += [n_var + np.tile(np.arange(m), k), np.full(k, n_var + m)]
        ub_vals += [-B.T.reshape(-1), np.ones(k)]
        eq_rows.append(np.full(m, b))
        eq_cols.append(n_var + np.arange(m))
        starts.append(n_var)
        ub_starts.append(n_ub)
        n_var += m + 1
        n_ub += k
    A_ub = sp.csr_matrix((np.concatenate(ub_vals), (np.concatenate(ub_rows), np.concatenate(ub_cols))),
                         shape=(n_ub, n_var))
    A_eq = sp.csr_matrix((np.ones(sum(len(r) for r in eq_rows)), (np.concatenate(eq_rows), np.concatenate(eq_cols))),
                         shape=(len(games), n_var))
    v_index = [s + A.shape[0] for s, A in zip(starts, games)]
    c = np.zeros(n_var)
    c[v_index] = -1.0
    bounds = np.zeros((n_var, 2))
    bounds[:, 1] = np.inf
    bounds[v_index, 0] = -np.inf
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(n_ub), A_eq=A_eq, b_eq=np.ones(len(games)), bounds=bounds,
                  method="highs")
    if res.status != 0:
        raise Unsupported(f"the LP of the matrix games failed: {res.message}")
    values = np.array([(res.x[v] - 1.0) * span + low for v, (low, span) in zip(v_index, scales)])
    strategies = [res.x[s:s + A.shape[0]] for s, A in zip(starts, games)]
    if not with_columns:
        return values, strategies
    duals = -res.ineqlin.marginals  # one per column constraint: the column player's mix
    columns = []
    for u, A in zip(ub_starts, games):
        y = np.clip(duals[u:u + A.shape[1]], 0.0, None)
        columns.append(y / y.sum() if y.sum() > 0 else np.full(A.shape[1], 1.0 / A.shape[1]))
    return values, strategies, columns


def matrix_game_values(games: list[np.ndarray]) -> np.ndarray:
    """Values of matrix games of any shapes for the row player (maximising): batched by shape.

    >>> matrix_game_values([np.array([[0., -1., 1.], [1., 0., -1.], [-1., 1., 0.]]),
    ...                     np.array([[3., 0.], [0., 1.], [-1., -1.]])]).round(9).tolist()
    [0.0, 0.75]
    """
    values = np.empty(len(games))
    shapes: dict[tuple[int, int], list[int]] = {}
    for i, A in enumerate(games):
        shapes.setdefault(A.shape, []).append(i)
    for idx in shapes.values():
        values[idx] = batch_values(np.stack([games[i] for i in idx]).astype(float))
    return values
