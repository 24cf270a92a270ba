"""The envs' exact state (``get_state()`` / ``set_state()``, docs/environment.md "Exact state"): a
fresh env given another's state steps on exactly as that one does, through episode ends and
autoresets, on both kinematics, with forbid rules, on the model env and under the shield."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scmgc.envs import ShieldedVector, make_env

ROOT = Path(__file__).resolve().parents[1]
B, MAX_STEPS, BEFORE, AFTER = 4, 7, 10, 20  # the state is taken mid-episode; 20 more steps cross two ends


def build(spec: str, kind: str, shielded: bool):
    env = make_env(ROOT / spec, kind, B, max_steps=MAX_STEPS)
    if shielded:
        from scmgc.models import load
        from scmgc.shield import shield_for_game

        env = ShieldedVector(env, shield_for_game(load(ROOT / spec)))
    return env


def flat(tree) -> list[np.ndarray]:
    """The arrays of a nested state or observation, in key order (a generator as its state)."""
    if isinstance(tree, dict):
        return [a for k in sorted(tree) for a in flat(tree[k])]
    if isinstance(tree, np.random.Generator):
        return [np.asarray(str(tree.bit_generator.state))]
    return [np.asarray(tree)]


def same(a, b) -> bool:
    fa, fb = flat(a), flat(b)
    return len(fa) == len(fb) and all(np.array_equal(x, y) for x, y in zip(fa, fb))


def run(env, actions: np.ndarray) -> list[dict]:
    out = []
    for a in actions:
        obs, rewards, terminated, truncated, info = env.step(a)
        out.append({"obs": obs, "rewards": rewards, "terminated": terminated, "truncated": truncated,
                    "mask": np.asarray(info["action_mask"]), "cost": info["cost"]})
    return out


@pytest.mark.parametrize("spec, kind, shielded", [
    ("examples/corridor-2ag.scmg", "warehouse", False),   # absolute kinematics
    ("specs/rware-tiny-2ag.scmg", "warehouse", False),    # heading kinematics: rware's resolver, two-stage returns
    ("examples/forbid-zones.scmg", "warehouse", False),   # forbid rules
    ("examples/corridor-2ag.scmg", "warehouse", True),    # the shield wrapper
    ("examples/corridor-2ag.scmg", "model", False),
    ("examples/corridor-2ag.scmg", "model", True),
])
def test_a_fresh_env_given_a_state_steps_on_exactly(spec, kind, shielded):
    source = build(spec, kind, shielded)
    source.reset(seed=3)
    nvec = np.asarray(source.action_space.nvec)
    actions = np.random.default_rng(0).integers(0, nvec, size=(BEFORE + AFTER, *nvec.shape))
    run(source, actions[:BEFORE])
    state = source.get_state()

    copy = build(spec, kind, shielded)
    copy.reset(seed=99)  # other episodes entirely: set_state replaces all of it
    assert not same(copy.get_state(), state)
    copy.set_state(state)
    expected, got = run(source, actions[BEFORE:]), run(copy, actions[BEFORE:])
    assert sum(int(step["truncated"].sum()) for step in expected) >= B  # every copy's episode ended on the way
    for t, (a, b) in enumerate(zip(expected, got)):
        assert same(a, b), f"step {BEFORE + t}"
    assert same(source.get_state(), copy.get_state())
