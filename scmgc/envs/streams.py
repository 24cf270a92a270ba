"""Counter-based random streams: uniforms as a pure function of (key, position).

A vector env of B copies must draw, in one numpy call, exactly what B single envs seeded alike
draw one at a time. A stateful generator per copy would need a Python loop over copies; a
counter-based stream (SplitMix64 of key and position) needs none: copy ``i`` reads positions of
its own key, whatever the batch it sits in.

>>> k = seed_keys(np.array([0, 1]))
>>> u = uniforms(k, np.array([0, 0]), 3)
>>> u.shape, bool(((u >= 0) & (u < 1)).all())
((2, 3), True)
>>> np.array_equal(uniforms(k[1:], np.array([0]), 3), u[1:])
True
"""

from __future__ import annotations

import numpy as np

#: SplitMix64's increment (the golden ratio) and its finaliser's multipliers: the one copy, which
#: the warehouse env's per-copy generator (:mod:`scmgc.envs.warehouse.rng`) reads too.
GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
#: Salts separating a key's streams (initial states, steps) and its next episode's key.
INIT_SALT = np.uint64(0x1F2E3D4C5B6A7988)
STEP_SALT = np.uint64(0x0123456789ABCDEF)
NEXT_SALT = np.uint64(0xA5A5A5A55A5A5A5A)


def finalise(z: np.ndarray) -> np.ndarray:
    """SplitMix64's output function, elementwise on uint64 (wrapping arithmetic)."""
    with np.errstate(over="ignore"):
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
        return z ^ (z >> np.uint64(31))


def mix(z: np.ndarray) -> np.ndarray:
    """SplitMix64's step and output, elementwise on uint64: ``finalise(z + GAMMA)``."""
    with np.errstate(over="ignore"):
        return finalise(np.asarray(z, dtype=np.uint64) + GAMMA)


def seed_keys(seeds: np.ndarray) -> np.ndarray:
    """The key of an episode started with ``reset(seed=s)``."""
    return mix(np.asarray(seeds, dtype=np.int64).astype(np.uint64))


def next_keys(keys: np.ndarray) -> np.ndarray:
    """The key of the episode after one with ``keys`` (a reset without a seed)."""
    return mix(keys ^ NEXT_SALT)


def uniforms(keys: np.ndarray, start: np.ndarray, width: int, salt: np.uint64 = STEP_SALT) -> np.ndarray:
    """``(N, width)`` uniforms in [0, 1): positions ``start[i] .. start[i] + width - 1`` of stream ``keys[i]``."""
    with np.errstate(over="ignore"):
        pos = np.asarray(start, dtype=np.uint64)[:, None] + np.arange(width, dtype=np.uint64)[None, :]
        z = mix(mix(np.asarray(keys, dtype=np.uint64) ^ salt)[:, None] + mix(pos))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))
