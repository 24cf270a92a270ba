"""The fast paths of :mod:`scmgc.verify.topological` give the blocks of the plain algorithm
(distinct component pairs by ``np.unique`` over rows, levels by ``np.maximum.at`` relaxation),
exactly, on random graphs shallow and deep, with and without cycles."""

import numpy as np
import pytest
import scipy.sparse as sp

from scmgc.verify import topological


def plain_blocks(P: sp.csr_matrix, choice_state: np.ndarray, free: np.ndarray) -> list[np.ndarray]:
    """The blocks as computed before the condensation matrix and the peeled levels (from the
    same components: what changed is how pairs and levels are found)."""
    src, tgt, comp = topological.strong_components(P, choice_state, free)
    cu, cv = comp[src], comp[tgt]
    cross = cu != cv
    if (cu[cross] < cv[cross]).any():
        return [np.flatnonzero(free)]
    pairs = np.unique(np.stack([cu[cross], cv[cross]]), axis=1)
    level = np.zeros(comp.max() + 1, np.int64)
    for _ in range(topological.MAX_LEVEL_ROUNDS):
        new = level.copy()
        np.maximum.at(new, pairs[0], level[pairs[1]] + 1)
        if np.array_equal(new, level):
            break
        level = new
    else:
        level = np.arange(comp.max() + 1)
    order = np.flatnonzero(free)
    order = order[np.argsort(level[comp[order]], kind="stable")]
    ends = np.append(np.flatnonzero(np.diff(level[comp[order]])) + 1, len(order))
    least = max(1, len(order) // topological.MAX_BLOCKS)
    return [np.sort(part) for part in np.split(order, topological._cuts(ends, least))]


def random_game(seed: int, n: int, depth: int, back_edges: int):
    """n states in ``depth`` layers, each choice moving to lower layers (plus ``back_edges``
    upward edges making cycles); 1-3 choices per state, 1-3 targets per choice."""
    rng = np.random.default_rng(seed)
    layer = np.sort(rng.integers(0, depth, n))
    choices = rng.integers(1, 4, n)
    choice_state = np.repeat(np.arange(n), choices)
    rows, cols = [], []
    for c, s in enumerate(choice_state):
        below = np.flatnonzero(layer < layer[s])
        pool = below if len(below) else np.array([s])
        for t in rng.choice(pool, size=rng.integers(1, 4)):
            rows.append(c), cols.append(t)
    for _ in range(back_edges):
        c = rng.integers(len(choice_state))
        rows.append(c), cols.append(rng.integers(n))
    P = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(choice_state), n))
    free = rng.random(n) < 0.9
    return P, choice_state, free


@pytest.mark.parametrize("seed, n, depth, back_edges", [
    (0, 200, 5, 0),      # shallow: levels found
    (1, 400, 63, 0),     # the deepest the relaxation still finishes
    (2, 400, 64, 0),     # one deeper: consecutive components instead
    (3, 600, 200, 0),    # deep chains
    (4, 300, 10, 20),    # cycles: multi-state components
    (5, 300, 120, 40),
])
def test_blocks_equal_the_plain_algorithm(seed, n, depth, back_edges):
    P, choice_state, free = random_game(seed, n, depth, back_edges)
    fast = topological.blocks(P, choice_state, free)
    plain = plain_blocks(P, choice_state, free)
    assert len(fast) == len(plain) > 0
    assert all(np.array_equal(a, b) for a, b in zip(fast, plain))


@pytest.mark.parametrize("depth, expected", [(63, 63), (64, None)])
def test_levels_of_a_chain_at_the_round_limit(depth, expected):
    """A chain of depth+1 components: its top is at level ``depth``, found below the limit only."""
    up = np.arange(1, depth + 1)
    levels = topological._levels(sp.csr_matrix((np.ones(depth), (up, up - 1)), shape=(depth + 1,) * 2))
    assert (None if levels is None else int(levels.max())) == expected
