"""A shielded vector env restored with ``set_state`` decides for the restored states: the online
shield's per-step check (its masks, conditional masks and repair) is recomputed, not left from the
env's own last reset. Before this, the first step after ``train --resume`` was shielded with the
check of other states, and a resumed shielded SCPO run on rware-small-4ag paid a collision."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scmgc.models import load_spec
from scmgc.train.collector import build_env

ROOT = Path(__file__).resolve().parents[1]


def _env(spec, seed):
    env = build_env(spec, "warehouse", 32, True, 500, shield_kind="online")
    env.reset(seed=seed)
    return env


@pytest.mark.parametrize("name", ["rware-tiny-4ag", "rware-small-4ag"])
def test_a_restored_shield_decides_for_the_restored_states(name):
    spec = load_spec(ROOT / "specs" / f"{name}.scmg")
    rng = np.random.default_rng(0)
    source = _env(spec, 1)
    n_agents, n_actions = len(source.single_action_space.nvec), int(source.single_action_space.nvec[0])
    for _ in range(20):  # robots spread from their start: other states than a fresh reset's
        mask = source.safe_masks(source._states)
        actions = np.stack([rng.choice(np.flatnonzero(mask[b, i])) for b in range(32) for i in range(n_agents)])
        source.step(actions.reshape(32, n_agents))
    saved = source.get_state()
    restored = _env(spec, 2)  # another reset: other states, until set_state
    restored.set_state(saved)
    assert (restored._states == source._states).all()
    requested = rng.integers(0, n_actions, size=(200, 32, n_agents))
    for k in range(n_agents):
        chosen = requested[0]
        assert (restored.conditional_mask(k, chosen) == source.conditional_mask(k, chosen)).all(), k
    for joint in requested:
        a, _, _ = source.safe_joint(source._states, joint, source._env_mask)
        b, _, _ = restored.safe_joint(restored._states, joint, restored._env_mask)
        assert (a == b).all()
