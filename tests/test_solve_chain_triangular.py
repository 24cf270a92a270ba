""":func:`scmgc.verify.solve_mdp.solve_chain` on an acyclic chain (self-loops allowed) solves by
substitution in the components' order; its values equal the sparse LU's (the plain path, taken
on chains with a cycle) to 1e-12 relative."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from scmgc.verify.solve_mdp import _acyclic_order, solve_chain


def random_chain(seed: int, n: int, cyclic: bool):
    """n maybe states (shuffled numbering) and 2 exits, each row a distribution over a self-loop,
    states of lower rank and the exits; ``cyclic``: a few edges upwards as well."""
    rng = np.random.default_rng(seed)
    rank = rng.permutation(n)
    rows, cols, vals = [], [], []
    for s in range(n):
        lower = np.flatnonzero(rank < rank[s])
        succ = [s, n + rng.integers(2)] + list(rng.choice(lower, size=min(3, len(lower)), replace=False))
        if cyclic and rng.random() < 0.05:
            succ.append(rng.integers(n))
        weights = rng.random(len(succ))
        rows.extend([s] * len(succ))
        cols.extend(succ)
        vals.extend(weights / weights.sum())
    P = sp.csr_matrix((vals, (rows, cols)), shape=(n, n + 2))
    maybe = np.r_[np.ones(n, bool), False, False]
    x = np.r_[np.zeros(n), 1.0, 0.25]
    return P, maybe, x, rng.random(n)


def plain(P, maybe, x, reward):
    idx = np.flatnonzero(maybe)
    A = sp.identity(len(idx), format="csc") - P[:, idx].tocsc()
    return spla.spsolve(A, P[:, ~maybe] @ x[~maybe] + reward)


@pytest.mark.parametrize("seed, n, cyclic", [(0, 30, False), (1, 400, False), (2, 2000, False), (3, 300, True)])
def test_substitution_equals_the_lu_solve(seed, n, cyclic):
    P, maybe, x, reward = random_chain(seed, n, cyclic)
    assert (_acyclic_order(P[:, :n]) is None) == cyclic
    y = solve_chain(P, maybe, x, reward)
    expected = plain(P, maybe, x, reward)
    assert y[:n] == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert np.array_equal(y[n:], x[n:])


def test_the_order_puts_successors_first():
    P, _, _, _ = random_chain(4, 200, False)
    order = _acyclic_order(P[:, :200])
    position = np.empty(200, int)
    position[order] = np.arange(200)
    coo = P[:, :200].tocoo()
    off = coo.row != coo.col
    assert (position[coo.col[off]] < position[coo.row[off]]).all()


def plain_transient(inner, outer) -> bool:
    leaves = np.asarray(outer.sum(axis=1)).ravel() > 0
    pattern = (inner > 0).astype(np.int32)
    while True:
        new = leaves | (pattern @ leaves.astype(np.int32) > 0)
        if (new == leaves).all():
            return bool(leaves.all())
        leaves = new


@pytest.mark.parametrize("seed, n, cyclic, trapped", [(5, 300, False, 0), (6, 300, True, 0), (7, 300, False, 3),
                                                      (8, 300, True, 3), (9, 50, True, 1)])
def test_transient_equals_the_plain_closure(seed, n, cyclic, trapped):
    """``trapped`` states lose their exits and keep only moves among themselves: not transient."""
    from scmgc.verify.solve_mdp import _transient

    P, _, _, _ = random_chain(seed, n, cyclic)
    P = P.tolil()
    for s in range(trapped):  # s <-> s+1 ... and no exit
        P.rows[s], P.data[s] = [(s + 1) % trapped], [1.0]
    P = P.tocsr()
    inner, outer = P[:, :n], P[:, n:]
    assert _transient(inner, outer) == plain_transient(inner, outer) == (trapped == 0)
