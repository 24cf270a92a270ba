"""solve_transient: the block-by-block solution of (I - Q) y = b equals a dense solve, on chains
with one block, several strongly connected components in a row, and branching ones."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from scmgc.verify.block_solve import solve_transient
from scmgc.verify.topological import blocks


def _chain(edges: dict[tuple[int, int], float], n: int) -> sp.csr_matrix:
    rows, cols = zip(*edges)
    return sp.csr_matrix((list(edges.values()), (rows, cols)), shape=(n, n))


CHAINS = {
    # 0 -> 1 -> 2 -> out: acyclic, one state per component
    "line": (_chain({(0, 1): 0.5, (1, 2): 0.5, (2, 2): 0.25}, 3), 3),
    # one cycle 0 -> 1 -> 2 -> 0 with leaks: a single block
    "cycle": (_chain({(0, 1): 0.9, (1, 2): 0.9, (2, 0): 0.9}, 3), 1),
    # two cycles {0, 1} -> {2, 3} and a state 4 feeding both, self-loops included
    "cycles in a row": (_chain({(0, 1): 0.6, (1, 0): 0.3, (1, 2): 0.3, (2, 3): 0.7, (3, 2): 0.2, (3, 3): 0.1,
                                (4, 0): 0.4, (4, 3): 0.4}, 5), 3),
}


@pytest.mark.parametrize("name", CHAINS)
def test_solution_equals_a_dense_solve(name):
    Q, n_blocks = CHAINS[name]
    n = Q.shape[0]
    b = np.linspace(0.1, 0.5, n)
    exact = np.linalg.solve(np.eye(n) - Q.toarray(), b)
    assert len(blocks(Q, np.arange(n), np.ones(n, bool))) == n_blocks
    y = solve_transient(Q, b)
    assert np.allclose(y, exact, rtol=0, atol=1e-14)
    assert np.abs(b - (y - Q @ y)).max() <= 1e-15


def test_many_random_blocks():
    """A 400-state chain of 40 random 10-state components, each leaking to later-solved ones."""
    rng = np.random.default_rng(7)
    n, size = 400, 10
    dense = np.zeros((n, n))
    for start in range(0, n, size):
        block = slice(start, start + size)
        dense[block, block] = rng.random((size, size))
        if start:
            dense[block, :start] = rng.random((size, start)) * (rng.random((size, start)) < 0.05)
    dense *= 0.95 / dense.sum(axis=1, keepdims=True)  # substochastic: every state leaks 5 %
    b = rng.random(n) * 0.05
    y = solve_transient(sp.csr_matrix(dense), b)
    assert np.allclose(y, np.linalg.solve(np.eye(n) - dense, b), rtol=0, atol=1e-13)
