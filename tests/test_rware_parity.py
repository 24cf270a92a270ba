"""rware parity: the heading-kinematics warehouse env against rware 2.0.0 itself.

From rware's own states converted to snapshots, random joint actions are applied to rware and to
the env in lockstep (B rware instances beside one vector env of B copies); robots, headings,
loads, shelf positions, requests, rewards, done and the flattened observations must be equal at
every step (compared as arrays: the env's state arrays against rware's state read into arrays;
the snapshots themselves at every episode's last step). The only thing re-synchronised is the
request queue after a delivery (rware draws the replacement from its own random generator).
Deliveries are rare under random actions, so they are also driven on purpose, under all three
reward types.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scmgc.envs.warehouse import make_warehouse_env

import rware.warehouse as rw  # the `rware` extra (README's set-up): a test dependency

ROOT = Path(__file__).resolve().parent.parent
HEADINGS = ("up", "down", "left", "right")
REWARD_TYPES = {"individual": rw.RewardType.INDIVIDUAL, "global": rw.RewardType.GLOBAL,
                "two_stage": rw.RewardType.TWO_STAGE}


def rware_env(shelf_rows: int, agents: int, reward_type: str = "individual", shelf_columns: int = 3) -> "rw.Warehouse":
    """rware's registered rware-{size}-{agents}ag-v2 task (rware/__init__.py's ``_sizes``: tiny (1, 3),
    small (2, 3), medium (2, 5), large (3, 5) shelf rows and columns; column height 8, sensor
    range 1, request queue size = agents, 500 steps)."""
    return rw.Warehouse(shelf_columns, 8, shelf_rows, agents, 0, 1, agents, None, 500, REWARD_TYPES[reward_type])


def snapshot_of(env: "rw.Warehouse") -> dict:
    """rware's state as an scmgc warehouse snapshot."""
    return {"step": env._cur_steps,
            "robots": {f"r{i + 1}": {"x": int(a.x), "y": int(a.y), "heading": HEADINGS[a.dir.value],
                                     "carrying": None if a.carrying_shelf is None else a.carrying_shelf.id - 1}
                       for i, a in enumerate(env.agents)},
            "shelves": [[int(s.x), int(s.y)] for s in env.shelfs],
            "requests": [s.id - 1 for s in env.request_queue]}


def rware_state(envs: list) -> dict[str, np.ndarray]:
    """B rware instances' states as arrays (what :func:`snapshot_of` holds, the per-copy arrays of
    :func:`env_state`): robots (B, n, 4) as x, y, rware's Direction value, carried shelf index or
    -1; shelves (B, shelves, 2) as x, y; requests (B, queue) shelf indices; step (B,)."""
    return {"robots": np.array([[(a.x, a.y, a.dir.value, -1 if a.carrying_shelf is None else a.carrying_shelf.id - 1)
                                 for a in env.agents] for env in envs]),
            "shelves": np.array([[(s.x, s.y) for s in env.shelfs] for env in envs]),
            "requests": np.array([[s.id - 1 for s in env.request_queue] for env in envs]),
            "step": np.array([env._cur_steps for env in envs])}


def env_state(vec) -> dict[str, np.ndarray]:
    """The vector env's state arrays in :func:`rware_state`'s layout (the headings' codes are
    rware's Direction values: the snapshots name them by HEADINGS, indexed by that value)."""
    s, W = vec.sim.state, vec.sim.tables.width
    return {"robots": np.stack([s.pos % W, s.pos // W, s.heading, s.carry], axis=2),
            "shelves": np.stack([s.shelf_pos % W, s.shelf_pos // W], axis=2), "requests": s.requests, "step": s.step}


#: rware's registered tasks: spec -> shelf_rows, shelf_columns, agents (benchmarks/env_warehouse.py
#: --parity reads it too).
PARITY_SPECS = {
    "rware-tiny-2ag": (1, 3, 2), "rware-tiny-4ag": (1, 3, 4), "rware-small-4ag": (2, 3, 4),
    "rware-medium-6ag": (2, 5, 6), "rware-large-8ag": (3, 5, 8), "rware-large-19ag": (3, 5, 19),
}
#: 20 copies x 1,000 steps: 20,000 random joint actions on the tiny and small maps; 2,000 on the
#: medium and large ones in the suite (their 20,000 take 20-50 s each: `python
#: benchmarks/env_warehouse.py --parity 20000` runs them, every spec).
SUITE_STEPS = {"rware-medium-6ag": 100, "rware-large-8ag": 100, "rware-large-19ag": 100}


@pytest.mark.parametrize("spec, shelf_rows, shelf_columns, agents, steps", [
    (spec, *dims, SUITE_STEPS.get(spec, 1000)) for spec, dims in PARITY_SPECS.items()
])
@pytest.mark.slow
def test_random_joint_actions_match_rware(spec, shelf_rows, shelf_columns, agents, steps):
    B, episode = 20, 200  # episodes end at rware's max_steps
    rwares = [rware_env(shelf_rows, agents, shelf_columns=shelf_columns) for _ in range(B)]
    vec = make_warehouse_env(ROOT / "specs" / f"{spec}.scmg", num_envs=B)
    rng = np.random.default_rng(7)
    dones = deliveries = 0
    vec.reset(seed=0)
    for k in range(steps):
        if k % episode == 0:  # fresh rware states, 250 steps before rware's 500-step limit
            for b, env in enumerate(rwares):
                env.reset(seed=1000 * k + b)
                env._cur_steps = 500 - episode
            vec.reset(options={"state": [snapshot_of(env) for env in rwares]})
        actions = rng.integers(0, 5, (B, agents))
        queues = [[s.id for s in env.request_queue] for env in rwares]
        expected = [env.step(list(map(int, a))) for env, a in zip(rwares, actions)]
        obs, rewards, terminated, truncated, _ = vec.step(actions)
        changed = [b for b, env in enumerate(rwares) if [s.id for s in env.request_queue] != queues[b]]
        for b in changed:  # re-synchronise only the request queues rware redrew
            obs = vec.set_requests(b, [s.id - 1 for s in rwares[b].request_queue])
        ours, theirs = env_state(vec), rware_state(rwares)
        assert all(np.array_equal(ours[key], theirs[key]) for key in theirs), (k, _differing(ours, theirs))
        if k % episode == episode - 1:  # the snapshot format too, once an episode
            assert [vec.snapshot(b) for b in range(B)] == [snapshot_of(env) for env in rwares], k
        assert np.array_equal(rewards, np.array([e[1] for e in expected], dtype=np.float64)), k
        assert np.array_equal(truncated, np.array([e[2] for e in expected])) and not terminated.any(), k
        assert np.array_equal(obs, np.array([e[0] for e in expected])), k
        dones += int(truncated.sum())
        deliveries += len(changed)
    assert dones == B * (steps // episode)  # every episode ended exactly when rware said done


def _differing(ours: dict[str, np.ndarray], theirs: dict[str, np.ndarray]) -> dict[str, list[int]]:
    """Per state part that differs, the copies where it does (for the failure message)."""
    return {key: np.flatnonzero((ours[key] != theirs[key]).reshape(len(theirs[key]), -1).any(axis=1)).tolist()
            for key in theirs if not np.array_equal(ours[key], theirs[key])}


@pytest.mark.slow
def test_single_env_matches_rware():
    """The single env (plain-Python step, scalar.py) against rware on small-4ag, whose four robots
    meet often enough to exercise the resolver: 2,000 random joint actions."""
    env = rware_env(2, 4)
    ours = make_warehouse_env(ROOT / "specs" / "rware-small-4ag.scmg")
    rng = np.random.default_rng(11)
    meetings = 0
    for k in range(2000):
        if k % 500 == 0:
            env.reset(seed=k)
            ours.reset(seed=0, options={"state": snapshot_of(env)})
        actions = [int(a) for a in rng.integers(0, 5, 4)]
        queue = [s.id for s in env.request_queue]
        r_obs, r_rewards, r_done, _, _ = env.step(actions)
        obs, rewards, terminated, truncated, info = ours.step(actions)
        if [s.id for s in env.request_queue] != queue:
            obs = ours.set_requests(snapshot_of(env)["requests"])
        assert ours.snapshot() == snapshot_of(env), k
        assert list(rewards) == [float(r) for r in r_rewards] and truncated == r_done, k
        assert all(np.array_equal(a, b) for a, b in zip(obs, r_obs)), k
        meetings += any(info["cost"]["collision"])
    assert meetings == 16  # seeded: steps in which rware's resolver had a collision to prevent


def _carrying_requested_shelf_above_goal(env: "rw.Warehouse") -> None:
    """rware state: robot 1 carries the shelf from (2, 8), requested, in the cell above the first
    goal, facing it; robot 2 waits beside the second goal."""
    env.reset(seed=3)
    gx, gy = env.goals[0]
    shelf = next(s for s in env.shelfs if (s.x, s.y) == (2, 8))
    env.request_queue = [shelf] + [s for s in env.request_queue if s is not shelf][:1]
    a1, a2 = env.agents
    a1.x, a1.y, a1.dir, a1.carrying_shelf = gx, gy - 1, rw.Direction.DOWN, shelf
    shelf.x, shelf.y = gx, gy - 1
    a2.x, a2.y, a2.dir, a2.carrying_shelf = env.goals[1][0] + 1, gy, rw.Direction.UP, None
    env._recalc_grid()


# robot 1: onto the goal (delivery), turn round, up, left along row 9, up into (2, 8), put down
DELIVERY_SCRIPT = [(1, 0), (2, 0), (2, 0), (1, 0), (2, 0), (1, 0), (1, 0), (3, 0), (1, 0), (4, 0)]


@pytest.mark.parametrize("reward_type", ["individual", "global", "two_stage"])
def test_deliveries_and_rewards_match_rware(reward_type):
    """Robot 1 drives a requested shelf onto a goal (a delivery: reward, queue replaced), then
    back up the column and puts it down (rware's two-stage return reward)."""
    env = rware_env(1, 2, reward_type)
    _carrying_requested_shelf_above_goal(env)
    ours = make_warehouse_env(ROOT / "specs" / "rware-tiny-2ag.scmg", reward_type=reward_type)
    ours.reset(seed=0, options={"state": snapshot_of(env)})
    total = np.zeros(2)
    redrawn = 0
    for k, actions in enumerate(DELIVERY_SCRIPT):
        queue = [s.id for s in env.request_queue]
        r_obs, r_rewards, r_done, _, _ = env.step(list(actions))
        obs, rewards, terminated, truncated, _ = ours.step(actions)
        if [s.id for s in env.request_queue] != queue:
            redrawn += 1
            obs = ours.set_requests(snapshot_of(env)["requests"])
        assert ours.snapshot() == snapshot_of(env), k
        assert list(rewards) == [float(r) for r in r_rewards], k
        assert all(np.array_equal(a, b) for a, b in zip(obs, r_obs)), k
        total += rewards
    assert redrawn == 1 and ours.snapshot()["robots"]["r1"] == {"x": 2, "y": 8, "heading": "up", "carrying": None}
    # individual: robot 1 earns the delivery; global: both; two-stage: half on delivery, half on return
    assert total.tolist() == {"individual": [1.0, 0.0], "global": [1.0, 1.0], "two_stage": [1.0, 0.0]}[reward_type]


def _same_dict_observation(theirs: dict, ours: dict) -> bool:
    """rware's DICT observation (a tuple of per-cell dicts) against ours (a dict of arrays)."""
    me, it = ours["self"], theirs["self"]
    same = (list(it["location"]) == me["location"].tolist() and it["carrying_shelf"] == me["carrying_shelf"].tolist()
            and it["direction"] == me["direction"] and it["on_highway"] == me["on_highway"].tolist())
    for key in ("has_agent", "direction", "has_shelf", "shelf_requested"):
        values = [c[key][0] if isinstance(c[key], list) else c[key] for c in theirs["sensors"]]
        same &= values == ours["sensors"][key].tolist()
    return same


@pytest.mark.parametrize("observation", ["dict", "image"])
def test_dict_and_image_observations_match_rware(observation):
    kind = {"dict": rw.ObservationType.DICT, "image": rw.ObservationType.IMAGE}[observation]
    env = rw.Warehouse(3, 8, 2, 4, 0, 1, 4, None, 500, rw.RewardType.INDIVIDUAL, observation_type=kind)
    ours = make_warehouse_env(ROOT / "specs" / "rware-small-4ag.scmg", observation=observation)
    env.reset(seed=1)
    ours.reset(seed=0, options={"state": snapshot_of(env)})
    rng = np.random.default_rng(5)
    for k in range(300):
        actions = [int(a) for a in rng.integers(0, 5, 4)]
        r_obs, *_ = env.step(actions)
        obs, *_ = ours.step(actions)
        if observation == "dict":
            assert all(_same_dict_observation(a, b) for a, b in zip(r_obs, obs)), k
        else:
            assert all(np.array_equal(a, b) for a, b in zip(r_obs, obs)), k
