"""Shields over actions rware may cancel (scmgc/shield/cancellation.py): the heading model drops
where shelves stand, so a loaded robot's `forward` into a shelf cell may be stopped by a shelf the
model does not see. A shield must keep that outcome safe too. It used to allow the joint action
whose model outcome was safe, and shielded SCPO on rware-tiny-2ag's warehouse env paid collision
costs: robot A stopped by a shelf, robot B driving into the cell A was leaving."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from scmgc.frontend import load_game
from scmgc.shield import shield_for_game
from scmgc.train.collector import build_env

SPEC = '''
scmg cancel_heading
layout small = """
  .....
  .x.x.
  .x.x.
  ..g..
"""
kinematics heading
robot r1 at random
robot r2 at random
requests 2 uniform
cost collision limit 0
reward delivery(r) = delivered(r) : 1 individual
safety S1: <<r1, r2>> Pmax=? [F collision]
model { keep position, heading, load; drop requests, shelves }
'''
UP, RIGHT = 0, 3  # heading codes (rware's)


@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cancel") / "cancel.scmg"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def game(spec):
    return load_game(spec)


@pytest.fixture(scope="module")
def shields(game):
    """The full shield of the game and of the game without its cancellable actions (the old
    shield), each built once for the tests below (each build explores the whole model)."""
    return {"aware": shield_for_game(game), "unaware": shield_for_game(replace(game, cancellable=()))}


def test_the_heading_model_lists_each_robots_cancellable_actions(game):
    assert [(c.action, c.becomes) for c in game.cancellable] == [
        ("r1_forward", "r1_noop"), ("r1_toggle_load", "r1_noop"), ("r2_forward", "r2_noop"), ("r2_toggle_load", "r2_noop")]


@pytest.mark.slow
def test_a_robot_a_shelf_may_stop_is_not_counted_on_to_clear_the_way(shields):
    # r1, loaded, at (1,3) facing the shelf cell (1,2); r2, loaded, at (0,3) facing r1
    state = {"r1_x": 1, "r1_y": 3, "r1_load": 1, "r1_dir": UP, "r2_x": 0, "r2_y": 3, "r2_load": 1, "r2_dir": RIGHT,
             "swap_r1_r2": False}
    shield, unaware = shields["aware"], shields["unaware"]
    allowed = {shield.names(j) for j in shield.allowed_joint(state)}
    assert ("r1_forward", "r2_forward") in {unaware.names(j) for j in unaware.allowed_joint(state)}  # the old shield
    assert ("r1_forward", "r2_forward") not in allowed  # a shelf at (1,2) stops r1 and r2 drives into it
    assert ("r1_noop", "r2_forward") not in allowed
    assert ("r1_forward", "r2_noop") in allowed and ("r1_left", "r2_forward") not in allowed


def _shielded_collision_cost(spec: Path, game, steps: int, kind: str = "full", guard=None) -> float:
    env = build_env(spec, "warehouse", 64, True, max_steps=500, game=game, shield_kind=kind, guard=guard)
    _, info = env.reset(seed=0)
    rng, total = np.random.default_rng(0), 0.0
    for _ in range(steps):
        mask = np.asarray(info["action_mask"])
        pick = rng.random(mask.shape) * mask  # uniform over the allowed actions of each robot
        _, _, _, _, info = env.step(pick.argmax(axis=-1))
        total += float(np.asarray(info["cost"]["collision"]).sum())
    return total


@pytest.mark.slow
def test_shielded_random_robots_on_the_warehouse_env_never_collide(spec, game, shields):
    assert _shielded_collision_cost(spec, game, 500, guard=shields["aware"]) == 0.0  # 32,000 env steps
    unaware = replace(game, cancellable=())
    assert _shielded_collision_cost(spec, unaware, 500, guard=shields["unaware"]) > 0  # what the old shield let through
    assert _shielded_collision_cost(spec, game, 500, "online") == 0.0  # the online shield (docs/shields.md)
