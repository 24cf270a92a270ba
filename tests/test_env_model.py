"""The model env: the Gymnasium / PettingZoo / vector APIs, snapshots, rewards and costs, and
fidelity to the verified model (transitions of the explored game, frequencies by chi-square)."""

import warnings
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test
from scipy.stats import chisquare

from scmgc.diagnostics import SpecError
from scmgc.envs import ModelEnv, ModelVectorEnv, from_prism, make_env
from scmgc.frontend import load_game
from scmgc.verify import explore
from scmgc.verify.examples import grid_pursuit

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT.parent / "shared" / "reference" / "prism-games-tests"
SPECS = sorted([*ROOT.glob("specs/*.scmg"), *ROOT.glob("examples/*.scmg"), *ROOT.glob("examples/*.yaml"),
                *ROOT.glob("examples/refinement/*.scmg")])
PAPER = ROOT / "specs" / "paper-warehouse.scmg"


def _reference(name: str) -> Path:
    path = REFERENCE / name
    if not path.exists():
        pytest.fail(f"{path} not found: copy shared/ (PRISM-games reference data) beside the clone, "
                    "see docs/testing.md", pytrace=False)
    return path


def _checked(fn, *args, **kwargs):
    """Run an API checker; a multi-agent env's tuple reward is the contract, not a mistake."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*reward returned by `step\\(\\)` must be a float.*")
        return fn(*args, **kwargs)


#: Model envs that refuse to draw initial states (tests/test_gym_backend.py asserts the refusal):
#: 19 robots at random distinct cells are not found by uniform draws of 38 coordinates.
MODEL_ENV_REFUSED = {"rware-large-19ag.scmg"}


@pytest.mark.parametrize("spec", [s for s in SPECS if s.name not in MODEL_ENV_REFUSED], ids=lambda p: p.name)
def test_model_env_passes_the_gymnasium_and_pettingzoo_checkers(spec):
    env = make_env(spec, kind="model", max_steps=20)
    _checked(check_env, env, skip_render_check=True)
    _checked(parallel_api_test, make_env(spec, kind="model", parallel=True, max_steps=20), num_cycles=60)


def test_vector_env_equals_single_envs_seeded_alike_through_autoresets():
    B, T = 6, 40
    game = load_game(PAPER)
    vec = ModelVectorEnv(game, B, max_steps=7)
    singles = [ModelEnv(game, max_steps=7) for _ in range(B)]
    obs, _ = vec.reset(seed=11)
    assert np.array_equal(obs, np.stack([e.reset(seed=11 + i)[0] for i, e in enumerate(singles)]))
    rng = np.random.default_rng(3)
    done = np.zeros(B, bool)
    for _ in range(T):
        actions = rng.integers(0, 6, size=(B, 2))
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        for i, env in enumerate(singles):
            if done[i]:  # next-step autoreset: the single env is reset by its user
                o, info = env.reset()
                r, term, trunc, cost = (0.0, 0.0), False, False, {"collision": (0.0, 0.0)}
            else:
                o, r, term, trunc, info = env.step(tuple(actions[i]))
                cost = info["cost"]
            assert np.array_equal(obs[i], o) and tuple(rewards[i]) == r
            assert (terminated[i], truncated[i]) == (term, trunc)
            assert tuple(infos["cost"]["collision"][i]) == cost["collision"]
            assert np.array_equal(infos["action_mask"][i, 0, :6], info["action_mask"][0])
            done[i] = term or trunc
    assert not terminated.any() and vec.autoresetting.sum() == truncated.sum()


def test_episodes_truncate_at_max_steps_and_never_terminate():
    env = make_env(PAPER, kind="model", max_steps=3)
    env.reset(seed=0)
    ends = [env.step((1, 1))[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]


def test_snapshot_round_trips_and_restarts_the_same_episode():
    env = make_env(PAPER, kind="model")
    env.reset(seed=5)
    for a in [(1, 0), (3, 2), (1, 1)]:
        env.step(a)
    snap = env.snapshot()
    # r1: down, right, down; r2: up is disabled at the top row (so down), left, down
    assert snap == {"step": 3, "variables": {"r1_x": 1, "r1_y": 2, "r1_load": 0, "r2_x": 8, "r2_y": 2,
                                             "r2_load": 0, "swap_r1_r2": False}}
    other = make_env(PAPER, kind="model")
    obs, info = other.reset(seed=0, options={"state": snap})
    assert other.snapshot() == snap and obs.tolist() == [1, 2, 0, 8, 2, 0, 0]
    # both stand on shelf cells (columns 1-2 and 7-8): all four moves and load are enabled
    assert [m.tolist() for m in info["action_mask"]] == [[1, 1, 1, 1, 1, 0], [1, 1, 1, 1, 1, 0]]


BAD_SNAPSHOTS = {
    "not the shape": ({"robots": {}}, 'a model-env snapshot is {"step": t, "variables"'),
    "unknown variable": ({"variables": {"r1_xx": 1}}, "`r1_xx`, which is not a variable of the model"),
    "missing variables": ({"variables": {"r1_x": 1}}, "gives no value to r1_y, r1_load"),
    "out of range": ({"variables": {"r1_x": 12, "r1_y": 0, "r1_load": 0, "r2_x": 0, "r2_y": 0, "r2_load": 0,
                                    "swap_r1_r2": 0}}, r"`r1_x` the value 12, outside its range \[0..9\]"),
}


@pytest.mark.parametrize("name", BAD_SNAPSHOTS)
def test_bad_snapshots_are_diagnostics(name):
    snap, message = BAD_SNAPSHOTS[name]
    with pytest.raises(SpecError, match=message):
        make_env(PAPER, kind="model").reset(options={"state": snap})


def test_a_swap_costs_both_robots_on_the_step_that_caused_it():
    env = make_env(PAPER, kind="model")
    start = {"r1_x": 3, "r1_y": 0, "r1_load": 0, "r2_x": 4, "r2_y": 0, "r2_load": 0, "swap_r1_r2": False}
    env.reset(options={"state": {"step": 0, "variables": start}})
    obs, reward, _, _, info = env.step((3, 2))  # r1 right, r2 left: they swap cells
    assert obs.tolist() == [4, 0, 0, 3, 0, 0, 1] and info["labels"]["collision"]
    assert info["cost"] == {"collision": (1.0, 1.0)} and reward == (0.0, 0.0)


def test_a_delivery_rewards_the_robot_that_unloaded():
    env = make_env(PAPER, kind="model")
    start = {"r1_x": 4, "r1_y": 10, "r1_load": 1, "r2_x": 0, "r2_y": 0, "r2_load": 0, "swap_r1_r2": False}
    env.reset(options={"state": {"step": 0, "variables": start}})
    _, reward, _, _, info = env.step((5, 1))  # r1 unloads at the goal, r2 moves down
    assert reward == (1.0, 0.0) and info["replaced"] == (False, False)


def test_a_disabled_choice_is_replaced_by_the_first_enabled_action():
    env = make_env(PAPER, kind="model")
    env.reset(seed=0)  # r1 at (0, 0): up, left, load, unload are disabled
    obs, _, _, _, info = env.step((0, 1))
    assert info["replaced"] == (True, False) and obs.tolist()[:3] == [0, 1, 0]  # r1 went down instead


def _explored_successors(ex):
    """(state, joint) -> {target: probability} of an explored csg."""
    out = {}
    for c in range(ex.n_choices):
        lo, hi = ex.trans_offsets[c], ex.trans_offsets[c + 1]
        out[(int(ex.choice_state[c]), tuple(ex.choice_joint[c].tolist()))] = dict(
            zip(ex.targets[lo:hi].tolist(), ex.probs[lo:hi].tolist()))
    return out


def test_rollouts_of_the_model_env_are_transitions_of_the_explored_game():
    game = grid_pursuit(4)
    ex = explore(game)
    index = {tuple(r): i for i, r in enumerate(ex.states.tolist())}
    succ = _explored_successors(ex)
    vec = ModelVectorEnv(game, 64, max_steps=30)
    obs, infos = vec.reset(seed=1)
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(90):
        actions = rng.integers(0, 5, size=(64, 2))
        legal = vec.dynamics.kernel.legal(actions, infos["action_mask"])[0]
        before, resetting = obs, vec.autoresetting
        obs, _, _, _, infos = vec.step(actions)
        for i in np.flatnonzero(~resetting):
            key = (index[tuple(before[i].tolist())], tuple(legal[i].tolist()))
            assert index[tuple(obs[i].tolist())] in succ[key]
            checked += 1
    assert checked > 5000


CHI_SQUARE_CASES = {
    # robot.prism (smg, shared/reference): s=0 south -> 0.8 s=3, 0.1 s=1, 0.1 s=4; s=0 east -> 0.6 s=1, 0.4 s=0
    "robot.prism s=0 south": ("smgs/rewards/robot.prism", {"s": 0}, "south"),
    "robot.prism s=0 east": ("smgs/rewards/robot.prism", {"s": 0}, "east"),
    "robot.prism s=4 west": ("smgs/rewards/robot.prism", {"s": 4}, "west"),
    "robot.prism s=5 north": ("smgs/rewards/robot.prism", {"s": 5}, "north"),
}


@pytest.mark.parametrize("name", CHI_SQUARE_CASES)
def test_sampled_frequencies_match_the_model_probabilities(name):
    model, state, action = CHI_SQUARE_CASES[name]
    path = _reference(model)
    n = 10_000
    vec = from_prism(path, num_envs=n)
    row = vec.dynamics.kernel
    vec.reset(seed=7, options={"state": {"step": 0, "variables": state}})
    obs, *_ = vec.step(np.full((n, 1), row.agent_actions[0].index(action)))
    ex = explore(vec.game)
    s = int(np.flatnonzero((ex.states == [state[v] for v in ex.variables]).all(axis=1))[0])
    c = next(c for c in range(ex.choice_offsets[s], ex.choice_offsets[s + 1])
             if ex.action_names[ex.choice_action[c]] == action)
    lo, hi = ex.trans_offsets[c], ex.trans_offsets[c + 1]
    targets, probs = ex.states[ex.targets[lo:hi]], ex.probs[lo:hi]
    counts = np.array([(obs == t).all(axis=1).sum() for t in targets])
    assert counts.sum() == n  # every sampled successor is a successor of the model
    assert chisquare(counts, probs * n).pvalue > 1e-3


def test_joint_probabilities_of_independent_modules_multiply():
    """grid_pursuit: both robots move, each failing w.p. 0.1: 0.81 / 0.09 / 0.09 / 0.01."""
    game = grid_pursuit(4)
    n = 10_000
    vec = ModelVectorEnv(game, n)
    vec.reset(seed=3, options={"state": {"step": 0, "variables": {"x1": 0, "y1": 0, "x2": 3, "y2": 2}}})
    k = vec.dynamics.kernel
    obs, *_ = vec.step(np.tile([k.agent_actions[0].index("n1"), k.agent_actions[1].index("w2")], (n, 1)))
    outcomes = [[0, 1, 2, 2], [0, 0, 2, 2], [0, 1, 3, 2], [0, 0, 3, 2]]
    counts = np.array([(obs == o).all(axis=1).sum() for o in outcomes])
    assert counts.sum() == n
    assert chisquare(counts, np.array([0.81, 0.09, 0.09, 0.01]) * n).pvalue > 1e-3


def test_make_env_reports_bad_requests():
    with pytest.raises(SpecError, match="unknown env kind `simulator`"):
        make_env(PAPER, kind="simulator")
    with pytest.raises(SpecError, match="does not exist"):
        make_env(ROOT / "specs" / "nope.scmg", kind="model")
    with pytest.raises(SpecError, match="no setting `max_step`"):
        make_env(PAPER, kind="model", max_step=3)


# spec -> the model env's agents (the robots, as the warehouse env's) and the model's players
AGENT_NAMES = [
    ("paper-warehouse.scmg", ("r1", "r2"), ("player1", "player2")),  # players named apart from the robots
    ("rware-tiny-2ag.scmg", ("r1", "r2"), None),
    ("rware-small-4ag.scmg", ("r1", "r2", "r3", "r4"), None),
]


@pytest.mark.parametrize("spec, agents, players", AGENT_NAMES, ids=[a[0] for a in AGENT_NAMES])
def test_model_env_agents_are_the_robots_as_in_the_warehouse_env(spec, agents, players):
    path = ROOT / "specs" / spec
    env, vec = make_env(path, kind="model"), make_env(path, kind="model", num_envs=2)
    assert env.agents == vec.agents == agents == make_env(path).robots
    assert env.players == (players or agents)
    assert make_env(path, kind="model", parallel=True).possible_agents == list(agents) == \
        make_env(path, parallel=True).possible_agents


def test_model_env_of_a_derived_mdp_has_one_agent_choosing_joint_actions():
    env = make_env(PAPER, kind="model", model_type="mdp")
    # 6 x 6 joint actions and each player idle while the other acts: 48
    assert env.agents == ("agent",) and env.action_space.spaces[0].n == 48
    obs, info = env.reset(seed=0)
    enabled = [a for a, on in zip(env.model_actions[0], info["action_mask"][0]) if on]
    assert enabled == ["r1_down__r2_down", "r1_down__r2_left", "r1_right__r2_down", "r1_right__r2_left"]


@pytest.mark.slow
def test_initial_states_of_an_init_predicate_are_drawn_uniformly_from_it():
    game = load_game(ROOT / "specs" / "rware-tiny-2ag.scmg")
    n = 20_000
    vec = ModelVectorEnv(game, n)
    obs, _ = vec.reset()  # unseeded: keys from the env's own generator
    kernel = vec.dynamics.kernel
    assert kernel.evaluate(game.init, obs).all()
    starts = explore(game, depth=0)  # the explorer enumerates the 91,200 initial states
    assert len(starts.initial) == 91_200
    # robot 1's heading is uniform over 4 values among the initial states, so it must be here too
    heading = obs[:, kernel.variables.index("r1_dir")]
    assert chisquare(np.bincount(heading, minlength=4)).pvalue > 1e-3
