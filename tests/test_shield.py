"""Shields (scmgc.shield): soundness and maximal permissiveness checked exhaustively on small
models, the per-agent masks, the closest safe joint action, the .npz format, and the runtime
(bounded-horizon) shield from a snapshot."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from scmgc.frontend import load_game
from scmgc.passes.runtime_snapshot import instantiate
from scmgc.pipeline import write_shield
from scmgc.refine.examples import SMALL_GENERIC_SPEC, SMALL_SPEC, write_example
from scmgc.shield import Shield, ShieldError, bad_states, runtime_shield, shield_for_game
from scmgc.shield.bounded import explore_bounded
from scmgc.verify import explore

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "refinement"
#: spec → (region states, reachable states)
MODELS = {
    "warehouse-4x3": (SMALL_SPEC, 264, 348),
    "listing-3x3": (SMALL_GENERIC_SPEC, 72, 81),
    "listing-3x3-refined": ((EXAMPLES / "small_listing.refined.scmg").read_text(), 72, 72),
}
START = {"r1_x": 0, "r1_y": 0, "r1_load": 0, "r2_x": 3, "r2_y": 0, "r2_load": 0, "swap_r1_r2": False}


def _explored(name: str, tmp_path: Path):
    text = MODELS[name][0]
    return explore(load_game(write_example(tmp_path, text)))


@pytest.mark.parametrize("name", sorted(MODELS))
def test_shield_is_sound_and_maximally_permissive(name: str, tmp_path: Path) -> None:
    ex = _explored(name, tmp_path)
    bad, _ = bad_states(ex)
    shield = Shield.from_explored(ex, bad)
    assert (shield.n_states, ex.n_states) == MODELS[name][1:]
    region = np.zeros(ex.n_states, bool)
    for s in range(ex.n_states):
        region[s] = shield.index(ex.states[s]) is not None
    assert not (region & bad).any()
    assert region[ex.initial].all()
    for s in np.flatnonzero(region):
        allowed = {tuple(row) for row in shield.allowed_joint(ex.states[s])}
        assert allowed
        for c in range(ex.choice_offsets[s], ex.choice_offsets[s + 1]):
            succ = ex.targets[ex.trans_offsets[c]:ex.trans_offsets[c + 1]]
            stays = bool(region[succ].all())
            # allowed exactly when every successor stays in the region (so never bad)
            assert (tuple(ex.choice_joint[c]) in allowed) == stays


def test_masks_and_fix(tmp_path: Path) -> None:
    ex = _explored("warehouse-4x3", tmp_path)
    shield = Shield.from_explored(ex, bad_states(ex)[0])
    state = dict(START, r2_x=1)  # side by side in the top row
    masks = shield.masks(state)
    actions = shield.player_actions
    assert [a for a, ok in zip(actions[0], masks[0]) if ok] == ["r1_down", "r1_right"]
    assert [a for a, ok in zip(actions[1], masks[1]) if ok] == ["r2_down", "r2_left", "r2_right"]
    for i, mask in enumerate(masks):  # an agent's action is allowed iff some safe joint action has it
        assert mask.tolist() == [any(row[i] == a for row in shield.allowed_joint(state)) for a in range(len(actions[i]))]
    safe = ("r1_down", "r2_right")
    assert shield.is_safe(state, safe) and shield.names(shield.fix(state, safe)) == safe
    assert not shield.is_safe(state, ("r1_right", "r2_left"))  # a swap
    assert shield.names(shield.fix(state, ("r1_right", "r2_left"))) == ("r1_down", "r2_left")
    assert shield.names(shield.fix(state, ("r1_right", "r2_down"))) == ("r1_right", "r2_down")  # following is safe
    crashed = dict(START, r2_x=0)
    assert shield.allowed_joint(crashed).shape == (0, 2)
    with pytest.raises(ShieldError, match="outside the shield's safe region"):
        shield.fix(crashed, ("r1_down", "r2_down"))
    with pytest.raises(ShieldError, match="gives no value to swap_r1_r2"):
        shield.masks({k: v for k, v in START.items() if k != "swap_r1_r2"})


def test_npz_round_trip(tmp_path: Path) -> None:
    shield = shield_for_game(load_game(write_example(tmp_path, SMALL_SPEC)))
    path = shield.save(tmp_path / "shield.npz")
    again = Shield.load(path)
    data = np.load(path, allow_pickle=False)
    assert sorted(data.files) == ["action_names", "action_offsets", "highs", "horizon", "joint", "lows", "offsets",
                                  "players", "properties", "states", "variables"]
    assert again.variables == ("r1_x", "r1_y", "r1_load", "r2_x", "r2_y", "r2_load", "swap_r1_r2")
    assert again.player_actions == shield.player_actions and again.properties == ("S1",) and again.horizon is None
    assert np.array_equal(again.joint, shield.joint) and np.array_equal(again.offsets, shield.offsets)
    assert [m.tolist() for m in again.masks(START)] == [m.tolist() for m in shield.masks(START)]


def test_runtime_shield_for_the_next_k_steps(tmp_path: Path) -> None:
    game = load_game(write_example(tmp_path, SMALL_SPEC))
    snapshot = {"r1_x": 1, "r1_y": 0, "r2_x": 2, "r2_y": 0}
    one = runtime_shield(game, snapshot, horizon=1)
    state = dict(START, **snapshot)
    # one step: exactly the joint actions with no bad successor
    ex = explore_bounded(instantiate(game, snapshot), 1)
    bad, _ = bad_states(ex)
    first = ex.initial[0]
    expected = {tuple(ex.choice_joint[c]) for c in range(ex.choice_offsets[first], ex.choice_offsets[first + 1])
                if not bad[ex.targets[ex.trans_offsets[c]:ex.trans_offsets[c + 1]]].any()}
    assert {tuple(r) for r in one.allowed_joint(state)} == expected
    assert ("r1_right", "r2_left") not in {one.names(r) for r in one.allowed_joint(state)}
    # a horizon past the model's depth gives the whole-model shield at the snapshot
    far = runtime_shield(game, snapshot, horizon=40)
    whole = shield_for_game(instantiate(game, snapshot))
    assert np.array_equal(far.allowed_joint(state), whole.allowed_joint(state))
    assert len(one.allowed_joint(state)) >= len(far.allowed_joint(state))


def test_write_shield_from_a_snapshot_file(tmp_path: Path) -> None:
    spec = write_example(tmp_path, SMALL_SPEC)
    snap = tmp_path / "snapshot.json"
    snap.write_text(json.dumps({"robots": {"r1": {"x": 1, "y": 0}, "r2": {"x": 2, "y": 0}}}))
    shield = write_shield(spec, tmp_path / "out" / "shield.npz", horizon=3, init=snap)
    loaded = Shield.load(tmp_path / "out" / "shield.npz")
    assert loaded.horizon == 3 and loaded.n_states == shield.n_states
    assert loaded.summary().startswith(f"shield for S1: {shield.n_states} safe states")
    assert loaded.summary().endswith("safe for the next 3 steps")
    assert not loaded.is_safe(dict(START, r1_x=1, r2_x=2), ("r1_right", "r2_left"))
