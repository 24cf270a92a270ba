"""One random stream per copy, advanced only when that copy draws (splitmix64, vectorised).

A vector env of B copies must equal B single envs seeded alike, so a copy's draws may depend on
its own history only: each copy owns a 64-bit state, and a draw for a subset of copies advances
just their states. splitmix64 (Steele et al., 2014) is a counter-based generator: the k-th output
of a state is a fixed mix of ``state + k * GAMMA``, so K draws for M copies are one numpy
expression. The mix is :mod:`scmgc.envs.streams`' (the model env's keyed streams); the
construction differs (a state advanced per draw here, a position in a keyed stream there), so the
two generators stay two, on one SplitMix64.

>>> s = seed_states(np.array([0, 1]))
>>> u, s2 = uniforms(s, 3)
>>> u.shape, bool((u >= 0).all() and (u < 1).all()), bool((s2 != s).all())
((2, 3), True, True)
>>> bool((uniforms(seed_states(np.array([1])), 3)[0] == u[1:]).all())   # copy 1 alone draws the same
True
"""

from __future__ import annotations

import numpy as np

from scmgc.envs.streams import GAMMA, finalise


def seed_states(seeds: np.ndarray) -> np.ndarray:
    """Initial states of copies seeded with the integers ``seeds`` (any int, negative included)."""
    with np.errstate(over="ignore"):
        return finalise(np.asarray(seeds).astype(np.int64).view(np.uint64) + GAMMA)


def uniforms(states: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``k`` uniforms in [0, 1) per copy, shape (len(states), k), and the advanced states."""
    with np.errstate(over="ignore"):
        steps = np.arange(1, k + 1, dtype=np.uint64) * GAMMA
        z = finalise(states[:, None] + steps[None, :])
        return (z >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53)), states + np.uint64(k) * GAMMA
