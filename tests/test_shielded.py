"""The batched shield (``Shield.masks`` / ``Shield.closest`` over arrays of states) and the
``Shielded`` wrapper: masks in ``info``, enforcement, interventions, and the paper's case study
run a million random-policy steps with the shield enforcing: no collision."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scmgc.diagnostics import SpecError
from scmgc.envs import ModelEnv, ModelVectorEnv, Shielded
from scmgc.envs.shielded import ShieldedVector
from scmgc.frontend import load_game
from scmgc.refine.examples import SMALL_SPEC, write_example
from scmgc.shield import Shield, bad_states, shield_for_game
from scmgc.verify import explore

PAPER = Path(__file__).resolve().parents[1] / "specs" / "paper-warehouse.scmg"


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    game = load_game(write_example(tmp_path_factory.mktemp("small"), SMALL_SPEC))
    ex = explore(game)
    return game, ex, Shield.from_explored(ex, bad_states(ex)[0])


@pytest.fixture(scope="module")
def paper():
    game = load_game(PAPER)
    return game, shield_for_game(game)


def test_batched_masks_and_closest_equal_the_per_state_ones(small):
    _, ex, shield = small
    masks = shield.masks(ex.states)
    assert masks.shape == (ex.n_states, 2, 6)
    rng = np.random.default_rng(0)
    requested = rng.integers(0, 6, size=(ex.n_states, 2))
    joint, inside = shield.closest(ex.states, requested)
    for s, state in enumerate(ex.states):
        one = shield.masks(state)
        assert [m.tolist() for m in one] == [masks[s, i, :len(m)].tolist() for i, m in enumerate(one)]
        assert inside[s] == (shield.index(state) is not None)
        if inside[s]:
            assert tuple(joint[s]) == shield.fix(state, tuple(requested[s]))
        else:
            assert not masks[s].any() and tuple(joint[s]) == tuple(requested[s])
    assert inside.sum() == shield.n_states == 264


def test_batched_masks_reject_states_of_the_wrong_width(small):
    _, ex, shield = small
    with pytest.raises(SpecError, match=r"states are an \(N, 7\) array"):
        shield.masks(ex.states[:, :3])


def test_wrapper_puts_the_shields_masks_in_info_and_replaces_an_unsafe_joint_action(paper):
    game, shield = paper
    env = Shielded(ModelEnv(game), shield)
    start = {"r1_x": 3, "r1_y": 0, "r1_load": 0, "r2_x": 4, "r2_y": 0, "r2_load": 0, "swap_r1_r2": False}
    _, info = env.reset(options={"state": {"step": 0, "variables": start}})
    # side by side in the top row: each move is in some safe joint action (r1 right while r2 goes
    # right too), so the per-agent masks allow down, left and right for both
    assert info["action_mask"][0].tolist() == [0, 1, 1, 1, 0, 0]
    assert info["action_mask"][1].tolist() == [0, 1, 1, 1, 0, 0]
    obs, _, _, _, info = env.step((3, 2))  # a swap: the closest safe joint action changes one robot
    assert info["intervened"] and info["interventions"] == 1 and info["cost"] == {"collision": (0.0, 0.0)}
    assert info["shield_action"] == shield.fix(shield.vector(start), (3, 2))
    obs, _, _, _, info = env.step((1, 1))  # both down: safe, kept
    assert not info["intervened"] and info["interventions"] == 1 and info["shield_action"] == (1, 1)


def test_a_disabled_choice_is_the_envs_to_replace_not_an_intervention(paper):
    game, shield = paper
    env = Shielded(ModelEnv(game), shield)
    env.reset(seed=0)  # r1 at (0, 0): up is disabled, the env takes down, which is safe
    _, _, _, _, info = env.step((0, 1))
    assert not info["intervened"] and info["shield_action"] == (1, 1)


def test_monitor_mode_masks_without_changing_actions(paper):
    game, shield = paper
    env = Shielded(ModelEnv(game), shield, enforce=False)
    start = {"r1_x": 3, "r1_y": 0, "r1_load": 0, "r2_x": 4, "r2_y": 0, "r2_load": 0, "swap_r1_r2": False}
    env.reset(options={"state": {"step": 0, "variables": start}})
    _, _, _, _, info = env.step((3, 2))
    assert info["cost"] == {"collision": (1.0, 1.0)} and not info["intervened"]


def test_a_shield_of_another_model_is_refused(small, paper):
    game, _ = paper
    _, _, shield = small
    bad = Shield(("zz",) + shield.variables[1:], shield.lows, shield.highs, shield.states, shield.offsets,
                 shield.joint, shield.players, shield.player_actions)
    with pytest.raises(SpecError, match="the shield reads variables the env's model state lacks: zz"):
        Shielded(ModelEnv(game), bad)
    renamed = Shield(shield.variables, shield.lows, shield.highs, shield.states, shield.offsets, shield.joint,
                     shield.players, (("a",) * 6, shield.player_actions[1]))
    with pytest.raises(SpecError, match="env action `r1_up` of agent player1 is not an action"):
        Shielded(ModelEnv(game), renamed)


@pytest.mark.slow
def test_a_million_shielded_random_steps_on_the_paper_case_study_never_collide(paper):
    game, shield = paper
    B, T = 1000, 1000
    env = Shielded(ModelVectorEnv(game, B, max_steps=500), shield)
    assert isinstance(env, ShieldedVector)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    collisions = unshielded = steps = 0
    for _ in range(T):
        _, _, _, _, infos = env.step(rng.integers(0, 6, size=(B, 2)))
        collisions += int(infos["cost"]["collision"].sum())
        unshielded += int(infos["unshielded"].sum())
        steps += B
    rate = env.interventions / steps
    print(f"\nshielded random policy: {steps} steps, {collisions} collisions, interventions {rate:.2%}")
    assert steps == 1_000_000 and collisions == 0 and unshielded == 0
    # the random policy asks for an unsafe joint action now and then: the shield does act
    assert 0.005 < rate < 0.2
