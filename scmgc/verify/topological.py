"""Topological value iteration: the states still to solve, split into strongly connected
components of the game graph and iterated bottom-up, one block of components at a time.

Value iteration over all states at once keeps updating states whose values settled long ago and
needs as many iterations as the slowest corner of the game plus the distance information has to
travel. Solving the components in reverse topological order (sinks first), each block is iterated
to convergence with the values below it already final, so a state is iterated only as often as
its own block needs. The fixed point is the same (the Bellman equations of a block read only the
block and the blocks below it); each block stops by the same criterion as a global iteration
(:func:`scmgc.verify.solve_mdp.converged`), now per block.

Components come from :func:`scipy.sparse.csgraph.connected_components`, whose labels are a
reverse topological order (checked on every edge; where they are not, one block of everything).
Components are grouped by *level* (longest path to a sink of the condensation), which are
mutually independent, and consecutive levels are merged until a block holds at least
``1 / MAX_BLOCKS`` of the states, so the per-block overhead stays bounded on deep chains.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

#: At most about this many blocks (each costs a few numpy calls per iteration).
MAX_BLOCKS = 64
#: Levels are computed by relaxation over the condensation, at most this many rounds (deeper: blocks
#: of consecutive components in topological order instead).
MAX_LEVEL_ROUNDS = 64


def blocks(P: sp.csr_matrix, choice_state: np.ndarray, free: np.ndarray) -> list[np.ndarray]:
    """The ``free`` states in blocks to solve in order: every transition of a block's states
    leads into the block itself, an earlier block, or a state not ``free``.

    >>> P = sp.csr_matrix(np.array([[0., 1., 0.], [1., 0., 0.], [0., 0.5, 0.5]]))  # 0 <-> 1 <- 2
    >>> [b.tolist() for b in blocks(P, np.arange(3), np.ones(3, bool))]
    [[0, 1], [2]]
    """
    src, tgt, comp = strong_components(P, choice_state, free)
    cu, cv = comp[src], comp[tgt]
    cross = cu != cv
    if (cu[cross] < cv[cross]).any():  # not a reverse topological order: no decomposition
        return [np.flatnonzero(free)]
    n_comp = int(comp.max()) + 1
    # The condensation, one entry per distinct (up, down) pair: building the CSR buckets by row,
    # cheaper than sorting the pairs (np.unique over them was most of this function's time).
    condensation = sp.csr_matrix((np.ones(int(cross.sum()), np.int32), (cu[cross], cv[cross])),
                                 shape=(n_comp, n_comp))
    level = _levels(condensation)
    if level is None:  # consecutive components in topological order: the labels themselves
        level = np.arange(n_comp)
    order = np.flatnonzero(free)
    order = order[np.argsort(level[comp[order]], kind="stable")]
    ends = np.append(np.flatnonzero(np.diff(level[comp[order]])) + 1, len(order))  # where each level ends
    return [np.sort(part) for part in np.split(order, _cuts(ends, max(1, len(order) // MAX_BLOCKS)))]


def strong_components(P: sp.csr_matrix, choice_state: np.ndarray, free: np.ndarray):
    """The edges between distinct ``free`` states (sources, targets) and every state's strongly
    connected component label (scipy numbers them in reverse topological order where it can)."""
    n = len(free)
    src = np.repeat(choice_state, np.diff(P.indptr))
    tgt = P.indices
    keep = free[src] & free[tgt] & (src != tgt)
    src, tgt = src[keep], tgt[keep]
    graph = sp.csr_matrix((np.ones(len(src), np.int8), (src, tgt)), shape=(n, n))
    from scipy.sparse.csgraph import connected_components  # here: csgraph imports scipy.linalg (start-up)

    _, comp = connected_components(graph, directed=True, connection="strong")
    return src, tgt, comp


def _cuts(ends: np.ndarray, least: int) -> np.ndarray:
    """Where blocks of consecutive levels (ending at ``ends``, increasing) of at least ``least``
    states end, the last one excepted (it takes what is left): one search per block, not a
    Python step per level (10^5 levels of one state each are common in deep chains).

    >>> _cuts(np.array([1, 2, 5, 6, 9]), 3).tolist()
    [5]
    """
    cuts, start = [], 0
    while True:
        k = int(np.searchsorted(ends, start + least))
        if k >= len(ends) - 1:
            return np.array(cuts, dtype=np.int64)
        start = int(ends[k])
        cuts.append(start)


def _levels(condensation: sp.csr_matrix) -> np.ndarray | None:
    """Longest path from each component down to a sink (0) of the acyclic ``condensation``
    (component -> components below it), or None where it is MAX_LEVEL_ROUNDS or more.
    Peeled from the sinks up (Kahn's order by layers): a component's level is the round in which
    its last edge down is removed, so each edge is touched once.

    >>> up, down = np.array([1, 2, 2, 3]), np.array([0, 0, 1, 2])
    >>> _levels(sp.csr_matrix((np.ones(4), (up, down)), shape=(4, 4))).tolist()
    [0, 1, 2, 3]
    """
    n_comp = condensation.shape[0]
    above = condensation.T.tocsr()  # component -> components with an edge down to it
    left = np.diff(condensation.indptr)  # edges down not yet removed
    level = np.zeros(n_comp, np.int64)
    frontier = np.flatnonzero(left == 0)
    for depth in range(MAX_LEVEL_ROUNDS):
        level[frontier] = depth
        ups = above.indices[choices_of(above.indptr, frontier)]
        heads, counts = np.unique(ups, return_counts=True)
        left[heads] -= counts
        frontier = heads[left[heads] == 0]
        if not len(frontier):
            return level
    return None


def choices_of(choice_offsets: np.ndarray, states: np.ndarray, counts: np.ndarray | None = None) -> np.ndarray:
    """The choice indices of ``states`` (sorted), in order. ``counts``: ``np.diff(choice_offsets)``, where a caller asks often (it is a pass over all).

    >>> choices_of(np.array([0, 2, 3, 6]), np.array([0, 2])).tolist()
    [0, 1, 3, 4, 5]
    """
    starts = choice_offsets[states]
    counts = (np.diff(choice_offsets) if counts is None else counts)[states]
    first = np.repeat(starts - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    return first + np.arange(counts.sum())
