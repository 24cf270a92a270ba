"""Exploration: state spaces, the CSR layout, per-model-type semantics and model errors."""

from __future__ import annotations

import numpy as np
import pytest

from scmgc.diagnostics import SpecError
from scmgc.ir import (
    Assignment, Binary, BoolType, Command, Game, IntType, Lit, Module, Player, Ref, Update, Variable, eq,
)
from scmgc.verify import explore
from scmgc.verify.examples import grid_pursuit, mdp_rewards, r0_bound, rps2, smg_example

x, y = Ref("x"), Ref("y")


def cmd(actions, guard, *updates, origin=None):
    return Command(tuple(actions), guard, tuple(Update(Lit(p), tuple(Assignment(k, v if not isinstance(v, int) else Lit(v))
                                                                     for k, v in a.items())) for p, a in updates),
                   origin=origin)


def counter(model_type="mdp", *commands, hi=3, init=None, players=()):
    m = Module("m", (Variable("x", IntType(Lit(0), Lit(hi))),), tuple(commands))
    return Game("counter", model_type, modules=(m,), players=players, init=init)


# (builder, states, choices, transitions, deadlocks)
SIZES = [
    (smg_example, 5, 9, 11, 0),
    (rps2, 4, 36, 36, 0),
    (r0_bound, 3, 4, 5, 0),
    (mdp_rewards, 4, 7, 10, 0),
    (lambda: grid_pursuit(3), 81, 33 * 33, 57 * 57, 0),  # 33 = sum over cells of (moves + stay)
]


@pytest.mark.parametrize("build, states, choices, transitions, deadlocks", SIZES,
                         ids=["smg_example", "rps2", "r0_bound", "mdp_rewards", "grid3"])
def test_sizes(build, states, choices, transitions, deadlocks):
    g = explore(build())
    assert (g.n_states, g.n_choices, g.n_transitions, int(g.deadlock.sum())) == (states, choices, transitions, deadlocks)
    # CSR invariants: offsets cover everything, every state has a choice, distributions sum to 1
    assert g.choice_offsets[0] == 0 and g.choice_offsets[-1] == g.n_choices
    assert (np.diff(g.choice_offsets) >= 1).all()
    assert np.allclose(np.add.reduceat(g.probs, g.trans_offsets[:-1]), 1.0)


def test_states_are_sorted_and_decoded():
    g = explore(smg_example())
    assert g.variables == ("h", "c")
    assert g.states.tolist() == [[0, 0], [1, 0], [1, 1], [2, 0], [2, 2]]
    assert g.state_dict(2) == {"h": 1, "c": 1}
    assert g.initial.tolist() == [0]


def test_smg_ownership_and_synchronisation():
    g = explore(smg_example())
    # (0,0): send1, send2 (synchronised host+client, player p1) and host's unlabelled restart
    assert g.state_player.tolist() == [0, 0, 1, 0, 1]
    first = slice(g.choice_offsets[0], g.choice_offsets[1])
    assert sorted(g.choice_action[first].tolist()) == [-1, 0, 1]
    send1 = g.choice_offsets[0] + int(np.flatnonzero(g.choice_action[first] == 0)[0])
    lo, hi = g.trans_offsets[send1], g.trans_offsets[send1 + 1]
    assert dict(zip(g.targets[lo:hi].tolist(), g.probs[lo:hi].tolist())) == pytest.approx({1: 0.15, 2: 0.85})  # (h,c) = (1,0), (1,1)


def test_csg_joint_actions_are_the_product_of_players_actions():
    g = explore(rps2())
    assert g.player_actions == (("r1", "p1", "s1"), ("r2", "p2", "s2"))
    first = g.choice_joint[g.choice_offsets[0]:g.choice_offsets[1]]
    assert sorted(map(tuple, first.tolist())) == [(a, b) for a in range(3) for b in range(3)]
    # rock (0) against scissors (2): player 1 wins, win = 1 is state index 2 (win in -1..2)
    c = g.choice_offsets[0] + [tuple(r) for r in first.tolist()].index((0, 2))
    assert g.states[g.targets[g.trans_offsets[c]]].tolist() == [1]


def test_deadlocks_get_a_self_loop():
    g = explore(counter("mdp", cmd((), Binary("<", x, Lit(2)), (1.0, {"x": Binary("+", x, Lit(1))}))))
    assert g.n_states == 3 and g.deadlock.tolist() == [False, False, True]
    c = g.choice_offsets[2]
    assert g.targets[g.trans_offsets[c]] == 2 and g.choice_action[c] == -2


def test_init_predicate_gives_several_initial_states():
    g = explore(counter("mdp", cmd((), Lit(True), (1.0, {})), init=Binary(">=", x, Lit(2))))
    assert g.initial.tolist() == [0, 1] and g.states.ravel().tolist() == [2, 3]


def test_updates_to_the_same_state_are_merged():
    g = explore(counter("mdp", cmd((), Lit(True), (0.5, {}), (0.5, {}))))
    assert g.n_transitions == 1 and g.probs.tolist() == [1.0]


ERRORS = [
    (counter("mdp", cmd((), Lit(True), (1.0, {"x": Binary("+", x, Lit(1))}), origin="spec.scmg:3 robot r1")),
     r"sets `x` to 4, outside its range \[0\.\.3\], in state \(x=3\)"),
    (counter("mdp", cmd((), Lit(True), (0.5, {"x": 1}), (0.4, {}))), r"sum to 0\.9, not 1, in state \(x=0\)"),
    (counter("mdp", cmd((), Lit(True), (1.0, {"x": Binary("/", x, Lit(2))})), cmd((), Binary("=", x, Lit(0)), (1.0, {"x": 3}))),
     r"assigns the non-integer 1\.5 to `x` in state \(x=3\)"),
    (counter("smg", cmd(("a",), Lit(True), (1.0, {})), cmd(("b",), Lit(True), (1.0, {})),
             players=(Player("p", (), ("a",)), Player("q", (), ("b",)))),
     r"has choices of players p and q; in an smg one player must own each state"),
]


@pytest.mark.parametrize("game, message", ERRORS, ids=["range", "sum", "non-integer", "two-owners"])
def test_model_errors_name_the_command_and_a_state(game, message):
    with pytest.raises(SpecError, match=message):
        explore(game)


def test_error_message_names_the_command_origin():
    game = counter("mdp", cmd((), Lit(True), (1.0, {"x": Binary("+", x, Lit(1))}), origin="spec.scmg:3 robot r1"))
    with pytest.raises(SpecError, match=r"spec\.scmg:3 robot r1"):
        explore(game)


def test_synchronised_writes_to_one_global_are_an_error():
    g = Game("g", "mdp", globals=(Variable("y", BoolType()),), modules=(
        Module("a", (), (cmd(("go",), Lit(True), (1.0, {"y": Lit(True)})),)),
        Module("b", (), (cmd(("go",), Lit(True), (1.0, {"y": Lit(False)})),)),
    ))
    with pytest.raises(SpecError, match="both write `y` when they synchronise"):
        explore(g)


def test_expressions_evaluate_on_all_states():
    g = explore(smg_example())
    assert g.evaluate(eq(Ref("c"), 0)).tolist() == [True, True, False, True, False]


def test_depth_bound_stops_the_bfs_and_marks_the_horizon():
    g = explore(counter("mdp", cmd((), Binary("<", x, Lit(10)), (1.0, {"x": Binary("+", x, Lit(1))})), hi=10), depth=3)
    assert g.states.ravel().tolist() == [0, 1, 2, 3]
    assert g.horizon.tolist() == [False, False, False, True] and g.deadlock[3]
    assert explore(counter("mdp", cmd((), Lit(True), (1.0, {}))), depth=0).horizon.tolist() == [True]


def test_compact_layout_shares_the_csr_and_fits_storms_bytes_per_transition():
    """int32 indices, the CSR sharing targets / probs / offsets (no copy), narrow state columns:
    at most Storm's sparse layout (16 bytes per entry, 8 per row and per state) per transition."""
    g = explore(grid_pursuit(6))
    M = g.matrix
    assert g.targets.dtype == np.int32 and g.trans_offsets.dtype == np.int32 and g.states.dtype == np.int8
    assert all(np.shares_memory(a, b) for a, b in ((M.data, g.probs), (M.indices, g.targets), (M.indptr, g.trans_offsets)))
    arrays = [g.states, g.choice_offsets, g.trans_offsets, g.targets, g.probs, g.choice_action, g.choice_joint,
              g.choice_player, g.state_player, g.deadlock, g.choice_state]
    ours = sum(a.nbytes if a.base is None else 0 for a in arrays) + sum(
        a.base.nbytes for a in arrays if a.base is not None)
    storm = 16 * g.n_transitions + 8 * (g.n_choices + 1) + 8 * (g.n_states + 1)
    assert ours <= storm
    # narrow columns are widened before any arithmetic: no wrap-around in int8
    assert (g.evaluate(Binary("*", Ref("x1"), Lit(1000))) == g.states[:, 0].astype(np.int64) * 1000).all()
