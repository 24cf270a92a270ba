"""The kernel against the explorer: in every explored state, the kernel enables exactly the
actions the explored game has choices for, and the successor distribution of a chosen joint
action (every update combination the kernel can draw, with its probability) is exactly that
choice's transitions (one semantics of a game, two callers: :mod:`scmgc.verify.semantics`)."""

from pathlib import Path

import numpy as np
import pytest

from scmgc.diagnostics import SpecError
from scmgc.frontend import load_game
from scmgc.ir.expr import TRUE, Binary, Lit, Ref
from scmgc.ir.game import Assignment, Command, Game, IntType, Module, Player, Update, Variable
from scmgc.passes import derive
from scmgc.prism_import import load_model
from scmgc.verify import explore
from scmgc.verify.examples import grid_pursuit, mdp_rewards, r0_bound, rps2, smg_example
from scmgc.verify.kernel import TAU, Kernel
from scmgc.verify.properties import Evaluator
from scmgc.verify.semantics import DEADLOCK_ACTION, UNLABELLED

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT.parent / "shared" / "reference" / "prism-games-tests"


def _reference(name: str):
    path = REFERENCE / name
    if not path.exists():
        pytest.fail(f"{path} not found: copy shared/ (PRISM-games reference data) beside the clone, "
                    "see docs/testing.md", pytrace=False)
    return load_model(path)


def _spec(path: str, model_type: str = "csg"):
    return lambda: derive(load_game(ROOT / path), model_type)


#: name -> (game factory, constants); every reachable state of each is checked
MODELS = {
    "rps2 (csg, joint labels)": (rps2, {"k": 1}),
    "grid_pursuit 3 (csg, probabilistic)": (lambda: grid_pursuit(3), {}),
    "smg_example (smg, sync + unlabelled)": (smg_example, {"k": 3}),
    "r0_bound (smg, nondeterministic unlabelled)": (r0_bound, {}),
    "mdp_rewards (actions, no player modules)": (mdp_rewards, {}),
    "robot.prism (reference smg)": (lambda: _reference("smgs/rewards/robot.prism"), {}),
    "coins.prism (reference smg)": (lambda: _reference("smgs/coins.prism"), {}),
    "paper-warehouse (csg, monitors)": pytest.param((_spec("specs/paper-warehouse.scmg"), {}),
                                                    marks=pytest.mark.slow),  # 278,364 choices: ~30 s
    "corridor-2ag (csg)": (_spec("examples/corridor-2ag.scmg"), {}),
    "corridor-2ag (mdp, to-mdp)": (_spec("examples/corridor-2ag.scmg", "mdp"), {}),
    "corridor-2ag (smg, to-smg)": (_spec("examples/corridor-2ag.scmg", "smg"), {}),
    "small_warehouse (refined csg)": (_spec("examples/refinement/small_warehouse.refined.scmg"), {}),
    # PRISM-games' csg construction: unlabelled commands in unowned modules, overriding labels
    "aloha_backoff2 (csg, unlabelled commands)": (
        lambda: load_model(ROOT / "tests/fixtures/prism_games_case_studies/aloha_backoff2.prism"),
        {"bcmax": 2, "D": 8, "q": 0.9}),
    "robot_coordination2 (csg, [] transition rewards)": (
        lambda: load_model(ROOT / "tests/fixtures/prism_games_case_studies/robot_coordination2.prism"),
        {"l": 5, "q": 0.1}),
}


def _kernel_joint(k: Kernel, ex, choices: np.ndarray) -> np.ndarray:
    """The kernel's joint action for each explored choice."""
    if ex.model_type == "csg":
        return ex.choice_joint[choices].astype(np.int64)
    joint = np.full((len(choices), k.n_agents), -1, np.int64)
    for row, c in enumerate(choices):
        a = ex.choice_action[c]
        name = TAU if a == UNLABELLED else ex.action_names[a]
        agent = 0 if ex.model_type == "mdp" else int(ex.choice_player[c])
        joint[row, agent] = k.agent_actions[agent].index(name)
    return joint


def _kernel_distributions(k: Kernel, S: np.ndarray, joint: np.ndarray, pick: float):
    """Every successor the kernel can draw for each row of ``S`` under ``joint``, with its
    probability: (row, successor states, probability) arrays. Each update combination of the
    fired commands is drawn once, with the uniform at the middle of the chosen updates'
    intervals; ``pick`` the uniform of an mdp/smg scheduler's pick among offering commands."""
    uniforms = np.full((len(S), k.n_uniforms), pick)
    plan = k.plan(S, joint, uniforms)
    combos = np.ones(len(S), np.int64)
    for f in plan.fired:
        combos[f.rows] *= f.cum.shape[1]
    rows_out, states_out, probs_out = [], [], []
    for c in range(int(combos.max())):
        live = c < combos
        stride = np.ones(len(S), np.int64)
        weight = np.ones(len(S))
        for f in plan.fired:
            m = f.cum.shape[1]
            which = (c // stride[f.rows]) % m
            stride[f.rows] *= m
            p = np.diff(f.cum, axis=1, prepend=0.0)[np.arange(len(f.rows)), which]
            lo = np.where(which > 0, f.cum[np.arange(len(f.rows)), which - 1], 0.0)
            uniforms[f.rows, 2 * f.module + 1] = (lo + p / 2) / f.cum[:, -1]
            weight[f.rows] *= p
        live &= weight > 0
        drawn = k.draw(plan, uniforms).states
        rows_out.append(np.flatnonzero(live))
        states_out.append(drawn[live])
        probs_out.append(weight[live])
    return np.concatenate(rows_out), np.concatenate(states_out), np.concatenate(probs_out)


@pytest.mark.parametrize("model", MODELS.values(), ids=MODELS)
def test_kernel_agrees_with_the_explorer(model):
    factory, constants = model
    game = factory()
    ex = explore(game, constants)
    k = Kernel(game, constants)
    assert k.variables == ex.variables
    choices = np.flatnonzero(ex.choice_action != DEADLOCK_ACTION)
    joint = _kernel_joint(k, ex, choices)
    states = ex.choice_state[choices]

    enabled = k.enabled(ex.states.astype(np.int64))
    expected = np.zeros_like(enabled)
    for p in range(k.n_agents):
        on = joint[:, p] >= 0
        expected[states[on], p, joint[on, p]] = True
    assert np.array_equal(enabled, expected)

    explored = {int(c): _as_dict(ex.targets[ex.trans_offsets[c]:ex.trans_offsets[c + 1]],
                                 ex.probs[ex.trans_offsets[c]:ex.trans_offsets[c + 1]]) for c in choices}
    # an mdp/smg action with several choices in a state (several commands offer it in a module):
    # the kernel's scheduler takes one of them, so its distribution is one of theirs
    same_key: dict = {}
    for c, key in zip(choices.tolist(), zip(states.tolist(), map(tuple, joint.tolist()))):
        same_key.setdefault(key, []).append(c)
    for pick in (0.0, 0.999999) if ex.model_type != "csg" else (0.0,):
        rows, reached, probs = _kernel_distributions(k, ex.states[states].astype(np.int64), joint, pick)
        targets = _state_index(ex, reached)
        drawn: dict[int, dict[int, float]] = {}
        for r, t, p in zip(rows.tolist(), targets.tolist(), probs.tolist()):
            d = drawn.setdefault(r, {})
            d[t] = d.get(t, 0.0) + p
        for r, c in enumerate(choices.tolist()):
            key = (int(states[r]), tuple(joint[r].tolist()))
            candidates = [explored[o] for o in same_key[key]]
            assert any(_close(drawn[r], want) for want in candidates), (key, drawn[r], candidates)


def _as_dict(targets: np.ndarray, probs: np.ndarray) -> dict[int, float]:
    return dict(zip(targets.tolist(), probs.tolist()))


def _close(got: dict[int, float], want: dict[int, float]) -> bool:
    return got.keys() == want.keys() and all(abs(got[s] - want[s]) <= 1e-12 for s in want)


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


#: models with transition rewards: labelled and `[]` items, csg joint labels, mdp/smg actions
REWARD_MODELS = ["rps2 (csg, joint labels)", "mdp_rewards (actions, no player modules)", "robot.prism (reference smg)",
                 "corridor-2ag (csg)", "corridor-2ag (mdp, to-mdp)", "corridor-2ag (smg, to-smg)",
                 "robot_coordination2 (csg, [] transition rewards)"]


@pytest.mark.parametrize("name", REWARD_MODELS)
def test_the_kernel_earns_the_evaluators_rewards_on_every_choice(name):
    """One reward-label rule: the kernel's state and transition rewards of each explored choice
    are the evaluator's (:meth:`Evaluator.rewards`), deadlock loops included."""
    factory, constants = MODELS[name]
    game = factory()
    ex = explore(game, constants)
    k = Kernel(game, constants)
    evaluator = Evaluator(ex)
    choices = np.arange(ex.n_choices)
    live = ex.choice_action != DEADLOCK_ACTION
    joint = np.full((ex.n_choices, k.n_agents), -1, np.int64)
    joint[live] = _kernel_joint(k, ex, choices[live])
    # the step's label: the action's index (mdp/smg), -1 for a csg's moves, NOTHING_FIRED for a loop
    label = np.where(live, ex.choice_action if ex.model_type != "csg" else UNLABELLED, DEADLOCK_ACTION)
    S = ex.states[ex.choice_state].astype(np.int64)
    assert game.rewards
    for rs in game.rewards:
        state, transition = evaluator.rewards(rs)
        assert np.array_equal(k.state_reward(rs, ex.states.astype(np.int64)), state), rs.name
        assert np.array_equal(k.transition_reward(rs, S, joint, label), transition), rs.name


def _counter(*commands: Command) -> Kernel:
    module = Module("counter", (Variable("x", IntType(Lit(0), Lit(2)), Lit(0)),), commands)
    return Kernel(Game("bad", "csg", modules=(module,), players=(Player("p", ("counter",)),)))


#: a model the kernel steps into an error, and the message (the explorer's: one set of checks)
BROKEN_STEPS = {
    "probabilities not summing to 1": (
        (Command(("inc",), TRUE, (Update(Lit(0.5), (Assignment("x", Lit(1)),)), Update(Lit(0.4)))),),
        r"the probabilities of command \[inc\] true -> \.\.\. of module counter sum to 0\.9, not 1, in state \(x=0\)"),
    "a negative probability": (
        (Command(("inc",), TRUE, (Update(Lit(1.5), (Assignment("x", Lit(1)),)), Update(Lit(-0.5)))),),
        r"command \[inc\] true -> \.\.\. of module counter has probability -0\.5 in state \(x=0\)"),
    "a non-integer assignment": (
        (Command(("inc",), TRUE, (Update(Lit(1.0), (Assignment("x", Lit(0.5)),)),)),),
        r"assigns the non-integer 0\.5 to `x` in state \(x=0\)"),
    "an update out of range": (
        (Command(("inc",), TRUE, (Update(Lit(1.0), (Assignment("x", Lit(3)),)),)),),
        r"command \[inc\] true -> \.\.\. of module counter sets `x` to 3, outside its range \[0\.\.2\], in state \(x=0\)"),
}


@pytest.mark.parametrize("commands, message", BROKEN_STEPS.values(), ids=BROKEN_STEPS)
def test_the_kernel_and_the_explorer_report_a_broken_step_alike(commands, message):
    k = _counter(*commands)
    with pytest.raises(SpecError, match=message):
        k.step(k.initial_states(), np.array([[0]]), np.zeros((1, k.n_uniforms)))
    with pytest.raises(SpecError, match=message):
        explore(k.game)


def test_commands_writing_one_variable_are_reported_alike():
    shared = Ref("x")
    a = Module("a", (Variable("x", IntType(Lit(0), Lit(2)), Lit(0)),),
               (Command(("go",), TRUE, (Update(Lit(1.0), (Assignment("x", Lit(1)),)),)),))
    b = Module("b", (Variable("y", IntType(Lit(0), Lit(2)), Lit(0)),),
               (Command(("stay",), Binary("=", shared, Lit(0)), (Update(Lit(1.0), (Assignment("x", Lit(2)),)),)),))
    game = Game("clash", "csg", modules=(a, b), players=(Player("p", ("a",)), Player("q", ("b",))))
    message = (r"command \[go\] true -> \.\.\. of module a and command \[stay\] x = 0 -> \.\.\. of module b both "
               r"write `x` when they synchronise \(e\.g\. in state \(x=0, y=0\)\)")
    with pytest.raises(SpecError, match=message):
        explore(game)
    k = Kernel(game)
    with pytest.raises(SpecError, match=message):
        k.step(k.initial_states(), np.array([[0, 0]]), np.zeros((1, k.n_uniforms)))


def test_step_reports_two_commands_of_one_module_firing_together():
    k = _counter(Command(("inc",), TRUE, (Update(Lit(1.0), (Assignment("x", Lit(1)),)),)),
                 Command(("inc",), Binary("=", Ref("x"), Lit(0)), (Update(Lit(1.0), (Assignment("x", Lit(2)),)),)))
    # the explorer's own check and message: the kernel fires commands by the explorer's rules
    with pytest.raises(SpecError, match=r"both command \[inc\] true .* and command \[inc\] x = 0 .* fire for joint "
                                        r"action \[inc\]; a module has one command per joint action"):
        k.step(k.initial_states(), np.array([[0]]), np.zeros((1, k.n_uniforms)))
