"""The kernel against the explorer: in every explored state, the kernel enables exactly the
actions the explored game has choices for, and stepping a chosen joint action reaches exactly
the targets of that choice (one semantics of a CSG, two callers)."""

from pathlib import Path

import numpy as np
import pytest

from scmgc.diagnostics import SpecError
from scmgc.frontend import load_game
from scmgc.ir.expr import TRUE, Binary, Lit, Ref
from scmgc.ir.game import Assignment, Command, Game, IntType, Module, Player, Update, Variable
from scmgc.prism_import import load_model
from scmgc.verify import explore
from scmgc.verify.examples import grid_pursuit, mdp_rewards, r0_bound, rps2, smg_example
from scmgc.verify.explore import DEADLOCK_ACTION, UNLABELLED
from scmgc.verify.kernel import TAU, Kernel

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT.parent / "shared" / "reference" / "prism-games-tests"


def _reference(name: str):
    path = REFERENCE / name
    if not path.exists():
        pytest.fail(f"{path} not found: copy shared/ (PRISM-games reference data) beside the clone, "
                    "see docs/testing.md", pytrace=False)
    return load_model(path)


#: name -> (game factory, constants, how many explored states to check (None: all))
MODELS = {
    "rps2 (csg, joint labels)": (rps2, {"k": 1}, None),
    "grid_pursuit 3 (csg, probabilistic)": (lambda: grid_pursuit(3), {}, None),
    "smg_example (smg, sync + unlabelled)": (smg_example, {"k": 3}, None),
    "r0_bound (smg, nondeterministic unlabelled)": (r0_bound, {}, None),
    "mdp_rewards (actions, no player modules)": (mdp_rewards, {}, None),
    "robot.prism (reference smg)": (lambda: _reference("smgs/rewards/robot.prism"), {}, None),
    "coins.prism (reference smg)": (lambda: _reference("smgs/coins.prism"), {}, None),
    "paper-warehouse (csg, monitors)": (lambda: load_game(ROOT / "specs/paper-warehouse.scmg"), {}, 200),
    "small_warehouse (refined csg)": (lambda: load_game(ROOT / "examples/refinement/small_warehouse.refined.scmg"),
                                      {}, 150),
    # PRISM-games' csg construction: unlabelled commands in unowned modules, overriding labels
    "aloha_backoff2 (csg, unlabelled commands)": (
        lambda: load_model(ROOT / "tests/fixtures/prism_games_case_studies/aloha_backoff2.prism"),
        {"bcmax": 2, "D": 8, "q": 0.9}, None),
    "robot_coordination2 (csg, [] transition rewards)": (
        lambda: load_model(ROOT / "tests/fixtures/prism_games_case_studies/robot_coordination2.prism"),
        {"l": 5, "q": 0.1}, 150),
}


def _kernel_joint(k: Kernel, ex, choices: np.ndarray) -> np.ndarray:
    """The kernel's joint action for each explored choice."""
    if ex.model_type == "csg":
        return ex.choice_joint[choices]
    joint = np.full((len(choices), k.n_agents), -1, np.int64)
    for row, c in enumerate(choices):
        a = ex.choice_action[c]
        name = TAU if a == UNLABELLED else ex.action_names[a]
        agent = 0 if ex.model_type == "mdp" else int(ex.choice_player[c])
        joint[row, agent] = k.agent_actions[agent].index(name)
    return joint


@pytest.mark.parametrize("name", MODELS)
def test_kernel_agrees_with_the_explorer(name):
    factory, constants, limit = MODELS[name]
    game = factory()
    ex = explore(game, constants)
    k = Kernel(game, constants)
    assert k.variables == ex.variables
    states = np.arange(ex.n_states if limit is None else min(limit, ex.n_states))
    choices = np.concatenate([np.arange(ex.choice_offsets[s], ex.choice_offsets[s + 1]) for s in states])
    choices = choices[ex.choice_action[choices] != DEADLOCK_ACTION]
    joint = _kernel_joint(k, ex, choices)

    enabled = k.enabled(ex.states[states])
    expected = np.zeros_like(enabled)
    src = np.searchsorted(states, ex.choice_state[choices])
    for p in range(k.n_agents):
        on = joint[:, p] >= 0
        expected[src[on], p, joint[on, p]] = True
    assert np.array_equal(enabled, expected)

    samples = 200
    rng = np.random.default_rng(0)
    S = np.repeat(ex.states[ex.choice_state[choices]], samples, axis=0)
    J = np.repeat(joint, samples, axis=0)
    reached = k.step(S, J, rng.random((len(S), k.n_uniforms))).states
    target = _state_index(ex, reached).reshape(len(choices), samples)
    # per (state, joint action): the explored choices' targets (an mdp/smg action may have several
    # choices; the kernel samples one of them)
    explored: dict = {}
    sampled: dict = {}
    for i, (c, j) in enumerate(zip(choices, joint.tolist())):
        key = (int(ex.choice_state[c]), tuple(j))
        lo, hi = ex.trans_offsets[c], ex.trans_offsets[c + 1]
        for s, p in zip(ex.targets[lo:hi].tolist(), ex.probs[lo:hi].tolist()):
            explored.setdefault(key, {}).setdefault(s, 0.0)
            explored[key][s] = max(explored[key][s], p)
        sampled.setdefault(key, set()).update(target[i].tolist())
    for key, got in sampled.items():
        assert got <= set(explored[key]), (key, got, explored[key])
        # a target of probability >= 0.1 is missed by 200 samples with probability < 1e-9
        assert {s for s, p in explored[key].items() if p >= 0.1} <= got, (key, got, explored[key])


def _state_index(ex, rows: np.ndarray) -> np.ndarray:
    """The explored index of each state row (all of them must be explored states)."""
    radix = ex.highs - ex.lows + 1
    strides = np.array([int(np.prod(radix[i + 1:])) for i in range(len(radix))], dtype=np.int64)
    codes = ((ex.states - ex.lows) * strides).sum(axis=1)
    found = np.searchsorted(codes, ((rows - ex.lows) * strides).sum(axis=1))
    assert np.array_equal(ex.states[found], rows)
    return found


def test_legal_replaces_disabled_choices_and_idles_players_without_actions():
    enabled = np.array([[[False, True, True], [False, False, False]]])
    joint, replaced = Kernel.legal(np.array([[0, 2]]), enabled)
    assert joint.tolist() == [[1, -1]] and replaced.tolist() == [[True, False]]
    joint, replaced = Kernel.legal(np.array([[2, 0]]), enabled)
    assert joint.tolist() == [[2, -1]] and replaced.tolist() == [[False, False]]


def test_step_reports_an_update_out_of_range_as_a_diagnostic():
    x = Ref("x")
    counter = Module("counter", (Variable("x", IntType(Lit(0), Lit(2)), Lit(2)),),
                     (Command(("inc",), TRUE, (Update(Lit(1.0), (Assignment("x", Binary("+", x, Lit(1))),)),)),))
    k = Kernel(Game("overflow", "csg", modules=(counter,), players=(Player("p", ("counter",)),)))
    with pytest.raises(SpecError, match=r"sets `x` to 3, outside its range \[0..2\]"):
        k.step(k.initial_states(), np.array([[0]]), np.zeros((1, k.n_uniforms)))


def test_rewards_follow_the_verifier_on_joint_labels():
    game = rps2()
    k = Kernel(game, {"k": 1})
    S = np.zeros((9, 1), np.int64)
    joint = np.array([[a, b] for a in range(3) for b in range(3)])
    r = k.transition_reward(game.rewards[0], S, joint, np.full(9, -1))
    assert not k.state_reward(game.rewards[0], S).any()
    # rock, paper, scissors against rock, paper, scissors: player 1's utility
    assert r.tolist() == [0, -1, 1, 1, 0, -1, -1, 1, 0]


def _counter(*commands: Command) -> Kernel:
    module = Module("counter", (Variable("x", IntType(Lit(0), Lit(2)), Lit(0)),), commands)
    return Kernel(Game("bad", "csg", modules=(module,), players=(Player("p", ("counter",)),)))


def test_step_reports_probabilities_that_do_not_sum_to_one():
    k = _counter(Command(("inc",), TRUE, (Update(Lit(0.5), (Assignment("x", Lit(1)),)), Update(Lit(0.4)))))
    with pytest.raises(SpecError, match=r"probabilities of command \[inc\] true -> \.\.\. of module counter are "
                                        r"\[0\.5, 0\.4\] in state \(x=0\); they must be non-negative and sum to 1"):
        k.step(k.initial_states(), np.array([[0]]), np.zeros((1, k.n_uniforms)))


def test_step_reports_two_commands_of_one_module_firing_together():
    k = _counter(Command(("inc",), TRUE, (Update(Lit(1.0), (Assignment("x", Lit(1)),)),)),
                 Command(("inc",), Binary("=", Ref("x"), Lit(0)), (Update(Lit(1.0), (Assignment("x", Lit(2)),)),)))
    # the explorer's own check and message: the kernel fires commands by the explorer's rules
    with pytest.raises(SpecError, match=r"both command \[inc\] true .* and command \[inc\] x = 0 .* fire for joint "
                                        r"action \[inc\]; a module has one command per joint action"):
        k.step(k.initial_states(), np.array([[0]]), np.zeros((1, k.n_uniforms)))
