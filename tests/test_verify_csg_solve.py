"""Zero-sum concurrent games end to end: the batched matrix-game solver, the qualitative
precomputation (prob0, almost-sure, limit-sure), unbounded rewards with split coalitions, and
the convergence criterion. Expected values are derived by hand or by independent routes: a
reference LP per game, the MDP solver where one side has a single action, duality of G and F,
and the Bellman equation solved state by state with a plain LP."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from scmgc import models
from scmgc.ir.expr import LabelRef
from scmgc.prism_import import parse_properties
from scmgc.verify import csg_qualitative, explore, topological
from scmgc.verify.check import check_explored
from scmgc.verify.matrix_games import SupportCache, batch_values, optimal_strategies
from scmgc.verify.properties import Evaluator
from scmgc.verify.solve_mdp import Convergence

FIXTURES = Path(__file__).parent / "fixtures" / "csg"
#: Tighter than the concurrent default (PRISM-games' 1e-6), for comparisons to 1e-8.
TIGHT = Convergence(epsilon=1e-10)


def reference_value(A: np.ndarray) -> float:
    """The column player's LP (min v, A y <= v, y a distribution): another formulation than the
    engine's, on entries scaled into [0, 1]."""
    low, span = A.min(), max(A.max() - A.min(), 1e-300)
    B = (A - low) / span
    m, k = B.shape
    res = linprog(np.r_[np.zeros(k), 1.0], A_ub=np.hstack([B, -np.ones((m, 1))]), b_ub=np.zeros(m),
                  A_eq=np.r_[np.ones(k), 0.0][None, :], b_eq=[1.0], bounds=[(0, None)] * k + [(None, None)],
                  method="highs")
    return float(res.x[-1]) * span + low


@pytest.mark.parametrize("shape", [(2, 2), (2, 5), (5, 2), (3, 3), (4, 5), (6, 3)])
def test_batch_values_match_the_reference_lp(shape):
    rng = np.random.default_rng(sum(shape))
    M = rng.integers(-4, 5, size=(60, *shape)).astype(float) + rng.random((60, *shape)) * 0.1
    expected = [reference_value(A) for A in M]
    cache = SupportCache.empty(len(M), *shape)
    assert batch_values(M, cache) == pytest.approx(expected, rel=1e-9, abs=1e-10)
    # the second call starts from the supports the first one found (the warm start)
    nudged = M + rng.random(M.shape) * 1e-4
    assert batch_values(nudged, cache) == pytest.approx([reference_value(A) for A in nudged], rel=1e-9, abs=1e-10)


@pytest.mark.parametrize("shape", [(3, 3), (4, 5)])
def test_optimal_strategies_remember_their_supports(shape, monkeypatch):
    """``remember``: the first call fills the cache (3 x 3 by trying supports, 4 x 5 by LP), the
    second, on nudged games, re-solves those supports and calls no LP; both give equilibria."""
    import scmgc.verify.matrix_games as mg

    rng = np.random.default_rng(7 + sum(shape))
    M = rng.integers(-4, 5, size=(40, *shape)).astype(float) + rng.random((40, *shape)) * 0.1
    cache = SupportCache.empty(len(M), *shape)
    x, y = optimal_strategies(M, cache, remember=True)
    mixed = M.max(axis=1).min(axis=1) > M.min(axis=2).max(axis=1)  # no pure saddle point
    assert mixed.sum() > 10 and cache.known[mixed].all()  # their supports remembered
    nudged = M + rng.random(M.shape) * 1e-6
    lp_calls = []
    monkeypatch.setattr(mg, "solve_matrix_games", lambda *a, **k: lp_calls.append(1) or pytest.fail("LP called"))
    x, y = optimal_strategies(nudged, cache, remember=True)
    earns = np.einsum("gi,gij->gj", x, nudged).min(axis=1)
    concedes = np.einsum("gij,gj->gi", nudged, y).max(axis=1)
    assert not lp_calls
    assert concedes - earns == pytest.approx(np.zeros(len(M)), abs=1e-9)  # an equilibrium
    assert earns == pytest.approx([reference_value(A) for A in nudged], rel=1e-9, abs=1e-10)


@pytest.mark.parametrize("game, value", [
    ([[1.0, -1.0], [-1.0, 1.0]], 0.0),  # matching pennies
    ([[0.0, 1.0], [1.0, 0.5]], 2 / 3),  # hide-or-run after one round: 1 / (2 - 1/2)
    ([[np.inf, 2.0], [np.inf, 3.0]], 3.0),  # the minimiser never plays the infinite column
    ([[np.inf, 2.0], [1.0, np.inf]], np.inf),  # no column avoids infinity
    ([[-np.inf, 2.0], [3.0, 0.0], [0.0, 1.0]], 0.75),  # the maximiser drops the row with -inf
])
def test_known_and_infinite_games(game, value):
    assert batch_values(np.array([game]))[0] == pytest.approx(value)


def load(name: str, **defines: str):
    game, _, _ = models.load_for_check(FIXTURES / f"{name}.prism", None, defines)
    return game, explore(game)


def values(name: str, props: list[str], convergence: Convergence | None = None, **defines: str):
    game, explored = load(name, **defines)
    results = check_explored(explored, parse_properties("\n".join(props), game),
                             *(() if convergence is None else (convergence,)))
    assert all(r.unsupported is None for r in results), [r.unsupported for r in results]
    return [r.value for r in results]


# hide-or-run: F<=k is k/(k+1) (the 2x2 game [[0, 1], [1, v]] has value 1/(2-v)); the value is 1
# but no strategy reaches home almost surely, so the expected time home is infinite.
HIDE_OR_RUN = [
    ('<<p1>> Pmax=? [ F "home" ]', 1.0),
    ('<<p1>> Pmax=? [ F<=4 "home" ]', 4 / 5),
    ('<<p1>> Pmax=? [ F<=9 "home" ]', 9 / 10),
    ('<<p1>> Pmax=? [ X "home" ]', 0.5),
    ('<<p2>> Pmin=? [ F "home" ]', 1.0),
    ('<<p2>> Pmax=? [ G !"home" ]', 0.0),
    ('<<p1>> R{"steps"}min=? [ F "home" ]', np.inf),
    ('<<p1>> R{"steps"}min=? [ C<=3 ]', 1.0),  # running at once leaves the hut surely
]


@pytest.mark.parametrize("prop, expected", HIDE_OR_RUN)
def test_hide_or_run(prop, expected):
    assert values("hide_or_run", [prop])[0] == pytest.approx(expected, rel=1e-9)


def test_hide_or_run_is_limit_sure_not_almost_sure():
    game, g = load("hide_or_run")
    ev = Evaluator(g)
    opt = ev._optimiser(parse_properties('<<p1>> Pmax=? [ F "home" ]', game)[0].formula)
    home, allowed = ev.truth(LabelRef("home")), np.ones(g.n_states, bool)
    groups = opt.groups()
    hut = g.initial[0]
    assert csg_qualitative.positive(g, groups, home, allowed)[hut]
    assert csg_qualitative.limit_sure(g, groups, home, allowed)[hut]
    assert not csg_qualitative.almost_sure(g, groups, home, allowed)[hut]


GRID = [
    '<<a>> Pmax=? [ !"crash" U "goalA" ]',
    '<<b>> Pmax=? [ F "crash" ]',
    '<<a>> R{"timeA"}min=? [ F "goalA" ]',
    '<<a>> Pmax=? [ !"crash" U<=6 "goalA" ]',
    '<<a>> Pmin=? [ G !"crash" ]',
    '<<b>> R{"crashes"}max=? [ C<=10 ]',
    '<<a>> Pmax=? [ G !"crash" ]',
    '<<b>> R{"crashes"}max=? [ C ]',
    '<<a>> R{"crashes"}min=? [ C ]',
    '<<b>> R{"timeA"}max=? [ F "goalA" ]',
    '<<a>> R{"timeA"}min=? [ F "goalB" ]',
]


@pytest.fixture(scope="module")
def grid_values():
    return dict(zip(GRID, values("grid_crossing", GRID, TIGHT)))


def test_grid_crossing_hand_values_and_dualities(grid_values):
    v = grid_values
    # a needs 3 forward moves that succeed with probability 0.8 each, whatever b does
    assert v['<<a>> R{"timeA"}min=? [ F "goalA" ]'] == pytest.approx(3 / 0.8, rel=1e-9)
    assert v['<<b>> R{"timeA"}max=? [ F "goalA" ]'] == pytest.approx(3 / 0.8, rel=1e-9)
    # b may steer sideways for ever and never reach its goal: a cannot force it
    assert v['<<a>> R{"timeA"}min=? [ F "goalB" ]'] == np.inf
    # G is the dual of F with the sides swapped; the game is determined (min = max)
    assert v['<<a>> Pmax=? [ G !"crash" ]'] == pytest.approx(1 - v['<<b>> Pmax=? [ F "crash" ]'], abs=1e-9)
    assert v['<<b>> R{"crashes"}max=? [ C ]'] == pytest.approx(v['<<a>> R{"crashes"}min=? [ C ]'], rel=1e-8)
    # the bounded until is below the unbounded one, and strictly between 0 and 1
    assert 0 < v['<<a>> Pmax=? [ !"crash" U<=6 "goalA" ]'] < v['<<a>> Pmax=? [ !"crash" U "goalA" ]'] < 1
    assert v['<<a>> Pmin=? [ G !"crash" ]'] == pytest.approx(0.5618650394, abs=1e-8)
    assert v['<<a>> Pmax=? [ !"crash" U "goalA" ]'] == pytest.approx(0.5459094681, abs=1e-8)


def test_grid_crossing_values_solve_the_bellman_equation_with_a_plain_lp():
    """The engine's state values of <<a>> Pmax [!crash U goalA] are a fixed point of the Bellman
    operator computed with one reference LP per state (no bulk shortcut, no supports)."""
    game, g = load("grid_crossing")
    prop = parse_properties('<<a>> Pmax=? [ !"crash" U "goalA" ]', game)[0].formula
    ev = Evaluator(g, TIGHT)
    x = ev.states(prop)
    opt = ev._optimiser(prop)
    q = g.matrix @ x
    goal, crash = ev.truth(LabelRef("goalA")), ev.truth(LabelRef("crash"))
    for states, grid, _, _ in opt._layout:
        for s, cells in zip(states, grid):
            if not goal[s] and not crash[s]:
                assert reference_value(q[cells]) == pytest.approx(x[s], abs=1e-8)


def test_blocks_are_solved_bottom_up():
    """Topological value iteration's blocks: every transition leads into its own block or an
    earlier one. In the grid crossing xa and yb never decrease: its levels are the 2N - 1 values
    of xa + yb (N = 4)."""
    _, g = load("grid_crossing")
    parts = topological.blocks(g.matrix, g.choice_state, np.ones(g.n_states, bool))
    block = np.full(g.n_states, -1)
    for i, states in enumerate(parts):
        block[states] = i
    source = np.repeat(g.choice_state, np.diff(g.trans_offsets))
    assert (block >= 0).all() and sum(map(len, parts)) == g.n_states
    assert (block[g.targets] <= block[source]).all()
    assert len(parts) == 7
    assert all(len(np.unique(g.states[p][:, [0, 3]].sum(axis=1))) == 1 for p in parts)


@pytest.mark.parametrize("downwards", [True, False], ids=["sink-0", "sink-last"])
def test_blocks_of_a_chain_deeper_than_the_level_rounds(downwards):
    """A chain of 300 states (each moves to the one below, 0 the sink; or to the one above, 299
    the sink, where the components' labels are not the states' numbers): too deep for the level
    relaxation, so the blocks are runs of components in topological order, still bottom-up."""
    import scipy.sparse as sp

    n = 300
    below = np.maximum(np.arange(n) - 1, 0) if downwards else np.minimum(np.arange(n) + 1, n - 1)
    P = sp.csr_matrix((np.ones(n), (np.arange(n), below)), shape=(n, n))
    parts = topological.blocks(P, np.arange(n), np.ones(n, bool))
    assert n // topological.MAX_LEVEL_ROUNDS > 1 and len(parts) > 1
    sinks_first = np.arange(n) if downwards else np.arange(n)[::-1]  # 0, 1, 2, ... or 299, 298, ...
    assert np.array_equal(np.concatenate([np.sort(p)[::1 if downwards else -1] for p in parts]), sinks_first)


@pytest.mark.parametrize("prop, mdp", [
    ('<<a>> Pmax=? [ !"crash" U "goalA" ]', '<<a,b>> Pmax=? [ !"crash" U "goalA" ]'),
    ('<<a>> Pmin=? [ F "crash" ]', '<<a,b>> Pmin=? [ F "crash" ]'),
    ('<<a>> Pmax=? [ G !"crash" ]', '<<a,b>> Pmax=? [ G !"crash" ]'),
    ('<<a>> R{"crashes"}min=? [ C ]', '<<a,b>> R{"crashes"}min=? [ C ]'),
    ('<<a>> R{"timeA"}min=? [ F "goalA" ]', '<<a,b>> R{"timeA"}min=? [ F "goalA" ]'),
])
def test_one_sided_csg_equals_the_mdp(prop, mdp):
    """With b reduced to one action the concurrent solver must give the MDP solver's value."""
    concurrent, merged = values("grid_crossing", [prop, mdp], TIGHT, b_steers="false")
    assert concurrent == pytest.approx(merged, rel=1e-8, abs=1e-10)


def test_epsilon_and_max_iters_reach_the_iteration():
    prop = '<<a>> R{"timeA"}min=? [ F "goalA" ]'
    tight, = values("grid_crossing", [prop], TIGHT)
    default, = values("grid_crossing", [prop])  # PRISM-games' relative 1e-6
    loose, = values("grid_crossing", [prop], Convergence(epsilon=1e-2))
    assert abs(tight - 3.75) < 1e-9 < abs(default - 3.75) < 1e-5 < abs(loose - 3.75) < 0.1
    game, g = load("grid_crossing")
    result, = check_explored(g, parse_properties(prop, game), Convergence(max_iters=3))
    assert result.value is None and "did not converge in 3 iterations" in result.unsupported


IDLE_OR_GO = """csg
player p1 m1 endplayer
player p2 m2 endplayer
module m1
	[idle] true -> true;
	[go] true -> true;
endmodule
module m2
	[sure] true -> true;
	[coin] true -> true;
endmodule
module w
	s : [0..1] init 0;
	[go,sure] s=0 -> (s'=1);
	[go,coin] s=0 -> 0.5 : (s'=1) + 0.5 : true;
endmodule
rewards "r"
	[go] s=0 : 1;
endrewards
"""


def test_reach_reward_with_a_zero_reward_cycle(tmp_path):
    """p1 may idle for free for ever, but R[F] counts never arriving as infinite: p1 must go (cost
    1 per try), p2 answers with the coin, so the expected cost is 2. Value iteration from 0 would
    stay at 0 (idling looks free); the engine starts from the value with zero rewards made small."""
    path = tmp_path / "idle_or_go.prism"
    path.write_text(IDLE_OR_GO)
    game, _, _ = models.load_for_check(path, None, {})
    g = explore(game)
    props = parse_properties('<<p1>> R{"r"}min=? [ F s=1 ]\n<<p2>> R{"r"}max=? [ F s=1 ]\n'
                             '<<p2>> R{"r"}min=? [ F s=1 ]', game)
    rmin, rmax, by_p2 = (r.value for r in check_explored(g, props, TIGHT))
    assert rmin == pytest.approx(2.0, rel=1e-9)
    assert rmax == pytest.approx(2.0, rel=1e-9)  # the same game from p2's side
    assert by_p2 == np.inf  # p2 minimising cannot make p1 go: p1 idles, s=1 is never reached


BIASED_ROUNDS = """csg
player p1 m1 endplayer
player p2 m2 endplayer
const int k;
module rounds
	r : [0..k+1] init 0;
	[] r<=k -> (r'=r+1);
	[] r=k+1 -> true;
endmodule
module m1
	[h1] r<k -> true;
	[t1] r<k -> true;
endmodule
module m2 = m1[h1=h2,t1=t2] endmodule
rewards "u"
	[h1,h2] true : 3;
	[h1,t2] true : -1;
	[t1,h2] true : -2;
	[t1,t2] true : 1;
endrewards
"""
# a loop of negative rewards p1 may take as often as it likes before reaching s=1: no value
NEGATIVE_LOOP = """csg
player p1 m1 endplayer
player p2 m2 endplayer
module m1
	[loop] true -> true;
	[go] true -> true;
endmodule
module m2
	[w] true -> true;
endmodule
module w
	s : [0..1] init 0;
	[go] s=0 -> (s'=1);
endmodule
rewards "r"
	[loop] s=0 : -1;
	[go] s=0 : 1;
endrewards
"""


def _check_text(tmp_path, text: str, props: str, defines: dict[str, str]):
    path = tmp_path / "model.prism"
    path.write_text(text)
    game, _, _ = models.load_for_check(path, None, defines)
    return check_explored(explore(game), parse_properties(props, game), TIGHT)


@pytest.mark.parametrize("k", [1, 3, 5])
def test_negative_rewards_over_rounds(tmp_path, k):
    """A biased matching-pennies game ([[3, -1], [-2, 1]], value (3 - 2) / 7) played for k rounds:
    R[F] with rewards of both signs is k / 7 from either side, as C<=k; the rounds are over for
    ever at r = k + 1, where the value of reaching r = k is infinite."""
    props = ('<<p1>> R{"u"}max=? [ F r=k ]\n<<p2>> R{"u"}min=? [ F r=k ]\n<<p1>> R{"u"}max=? [ C<=k ]\n'
             'filter(max, <<p1>> R{"u"}max=? [ F r=k ], r=k+1)')
    results = _check_text(tmp_path, BIASED_ROUNDS, props, {"k": str(k)})
    assert [r.unsupported for r in results] == [None] * 4
    p1, p2, bounded, after = (r.value for r in results)
    assert p1 == pytest.approx(k / 7, rel=1e-9) and p2 == pytest.approx(k / 7, rel=1e-9)
    assert bounded == pytest.approx(k / 7, rel=1e-9)
    assert after == np.inf


def test_rps2_rounds_as_prism_games_reads_it():
    """PRISM-games' rps2_rounds (utilities +-1 per round): rock-paper-scissors is fair, so each
    player's expected utility over k rounds is 0, and winning at least one of k rounds has
    probability 1 - (2/3)^k."""
    from scmgc.prism_import import load_model, read_properties
    from scmgc.verify import check

    fixture = Path(__file__).parent / "fixtures" / "prism_games_case_studies" / "rps2_rounds.prism"
    game = load_model(fixture)
    read = read_properties(Path(f"{fixture}.props").read_text(), game, "rps2_rounds.props", on_unsupported="collect")
    for k in (1, 3):
        values = [r.value for r in check(game, read.properties, {"k": k}).results]
        assert values[:2] == pytest.approx([1 - (2 / 3) ** k] * 2, rel=1e-9)
        assert values[2:] == pytest.approx([0.0, 0.0], abs=1e-9)


def test_negative_rewards_without_a_value_are_unsupported(tmp_path):
    result, = _check_text(tmp_path, NEGATIVE_LOOP, '<<p1>> R{"r"}min=? [ F s=1 ]', {})
    assert result.value is None and "negative rewards" in result.unsupported
