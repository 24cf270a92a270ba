"""Warehouse lowering: commands, guards, monitors, costs, forbids, predicate expansion, and the
successor relation of small two-robot games under PRISM-games' CSG rules (a brute-force explorer
written here, independent of scmgc.verify)."""

from __future__ import annotations

import itertools
import operator

import pytest

from scmgc.diagnostics import Span, SpecError
from scmgc.ir.expr import Binary, Call, Expr, Ite, Lit, Ref, Unary, conj, eq
from scmgc.ir.game import Game
from scmgc.ir.printer import print_expr
from scmgc.warehouse.layout import parametric, parse_grid
from scmgc.lower.warehouse import lower_warehouse
from scmgc.warehouse.model import CostSpec, Forbid, RewardSpec, Robot, Warehouse
from scmgc.warehouse.predicates import expand_predicates

OPEN_3X3 = "...\n...\n..g"       # no shelves: loads stay 0
SHELF_3X3 = "...\n.x.\n.g."


def warehouse(grid: str = OPEN_3X3, starts=((0, 0), (2, 0)), kinematics="absolute", **kw) -> Warehouse:
    robots = tuple(Robot(f"r{i + 1}", s, "up" if kinematics == "heading" else None) for i, s in enumerate(starts))
    return Warehouse(parse_grid(grid), robots, kinematics, **kw)


def game(wh: Warehouse) -> Game:
    return lower_warehouse(wh).game("t")


def commands(g: Game, module: str, action: str) -> list:
    return [c for c in g.module(module).commands if c.actions and c.actions[0] == action]


# --- a brute-force CSG explorer (PRISM-games' Updater.calculateTransitionsCSG) -------------------

OPS = {"+": operator.add, "-": operator.sub, "*": operator.mul, "=": operator.eq, "!=": operator.ne,
       "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}


def ev(e: Expr, s: dict, formulas: dict):
    if isinstance(e, Lit):
        return e.value
    if isinstance(e, Ref):
        return ev(formulas[e.name], s, formulas) if e.name in formulas else s[e.name]
    if isinstance(e, Unary):
        return (not ev(e.operand, s, formulas)) if e.op == "!" else -ev(e.operand, s, formulas)
    if isinstance(e, Ite):
        return ev(e.then if ev(e.cond, s, formulas) else e.else_, s, formulas)
    assert isinstance(e, Binary), e
    if e.op == "&":
        return ev(e.left, s, formulas) and ev(e.right, s, formulas)
    if e.op == "|":
        return ev(e.left, s, formulas) or ev(e.right, s, formulas)
    return OPS[e.op](ev(e.left, s, formulas), ev(e.right, s, formulas))


def successors(g: Game, s: dict) -> dict[tuple, list[dict]]:
    """Joint action (one label or None per player) → successor states, by PRISM-games' rules:
    players pick among the first labels of their enabled commands (idle if none)."""
    formulas = {f.name: f.expr for f in g.formulas}
    moves = [sorted({c.actions[0] for m in p.modules for c in g.module(m).commands if ev(c.guard, s, formulas)}) or [None]
             for p in g.players]
    return {joint: step(g, s, joint) for joint in itertools.product(*moves)}


def step(g: Game, s: dict, joint: tuple) -> list[dict]:
    """The successors of ``s`` under ``joint``: per module the enabled commands whose labels the
    joint action contains apply, a joint label overriding a shorter one with the same first label
    and any labelled command overriding an unlabelled one; updates combine as a product."""
    formulas = {f.name: f.expr for f in g.formulas}
    chosen = {a for a in joint if a is not None}
    dist = [(1.0, dict(s))]
    for m in g.modules:
        matching = [c for c in m.commands if set(c.actions) <= chosen and ev(c.guard, s, formulas)]
        winners = [c for c in matching if not any(
            o is not c and o.actions and (not c.actions or (o.actions[0] == c.actions[0] and len(o.actions) > len(c.actions)))
            for o in matching)]
        assert len(winners) <= 1, f"module {m.name}: several commands for {joint}"
        if any(p.modules == (m.name,) and a is not None for p, a in zip(g.players, joint)):
            assert len(winners) == 1, f"player module {m.name} has no command for {joint}"
        for c in winners:
            dist = [(p * ev(u.probability, s, formulas), {**t, **{a.variable: ev(a.value, s, formulas) for a in u.assignments}})
                    for p, t in dist for u in c.updates]
    return [t for p, t in dist if p > 0]


def initial_state(g: Game) -> dict:
    return {v.name: ev(v.init, {}, {}) for v in g.all_variables()}


def reachable(g: Game) -> list[dict]:
    key = lambda s: tuple(sorted(s.items()))  # noqa: E731
    start = initial_state(g)
    seen, todo = {key(start): start}, [start]
    while todo:
        for targets in successors(g, todo.pop()).values():
            for t in targets:
                if key(t) not in seen:
                    seen[key(t)] = t
                    todo.append(t)
    return list(seen.values())


def holds(g: Game, label: str, s: dict) -> bool:
    formulas = {f.name: f.expr for f in g.formulas}
    return ev(next(lab.expr for lab in g.labels if lab.name == label), s, formulas)


# --- commands and guards ----------------------------------------------------------------------------


COMMAND_COUNTS = [  # grid, kinematics, commands per robot module, commands of the swap monitor
    (OPEN_3X3, "absolute", 5, 5 * 5),   # no shelf: `load` is never possible and is left out
    (SHELF_3X3, "absolute", 6, 6 * 6),  # one command per joint action of the pair
    (OPEN_3X3, "heading", 15, 5 * 5),   # noop 1, forward 4+1, left 4, right 4, toggle_load 1 (no shelf)
    (SHELF_3X3, "heading", 17, 5 * 5),  # toggle_load: lift, put down, nothing
    ("x.x\n.x.\n..g", "absolute", 6, 6 * 6 + 2 * 6),  # a loaded robot at (1, 0) is stuck: idle resets
]


@pytest.mark.parametrize(("grid", "kinematics", "per_robot", "monitor"), COMMAND_COUNTS)
def test_command_counts(grid, kinematics, per_robot, monitor):
    g = game(warehouse(grid, kinematics=kinematics))
    assert [m.name for m in g.modules] == ["robot_r1", "robot_r2", "monitor_r1_r2"]
    assert [len(m.commands) for m in g.modules] == [per_robot, per_robot, monitor]


GUARDS = [  # action, guard, update (as PRISM text) on the 3x3 grid with a shelf in the middle
    ("r1_right", "r1_x <= 1 & (r1_load = 0 | !(r1_x = 0 & r1_y = 1))", "r1_x'=r1_x + 1"),
    ("r1_up", "r1_y >= 1 & (r1_load = 0 | !(r1_x = 1 & r1_y = 2))", "r1_y'=r1_y - 1"),
    ("r1_load", "r1_x = 1 & r1_y = 1 & r1_load < 1", "r1_load'=r1_load + 1"),
    ("r1_unload", "r1_load > 0 & (r1_x = 1 & r1_y >= 1)", "r1_load'=r1_load - 1"),
]


@pytest.mark.parametrize(("action", "guard", "update"), GUARDS, ids=[a for a, *_ in GUARDS])
def test_absolute_guards_and_updates(action, guard, update):
    (cmd,) = commands(game(warehouse(SHELF_3X3)), "robot_r1", action)
    assert print_expr(cmd.guard) == guard
    (u,) = cmd.updates
    assert f"{u.assignments[0].variable}'={print_expr(u.assignments[0].value)}" == update
    assert cmd.origin == f"robot r1, action {action[3:]}"


def test_east_border_has_no_right_and_loaded_robot_avoids_shelves():
    g = game(warehouse(SHELF_3X3))
    moves = lambda s: {j[0] for j in successors(g, s)}  # noqa: E731
    base = {**initial_state(g), "r2_x": 0, "r2_y": 2}
    assert moves({**base, "r1_x": 2, "r1_y": 0}) == {"r1_left", "r1_down"}
    assert "r1_right" in moves({**base, "r1_x": 0, "r1_y": 1})
    assert "r1_right" not in moves({**base, "r1_x": 0, "r1_y": 1, "r1_load": 1})
    assert moves({**base, "r1_x": 1, "r1_y": 1}) == {"r1_up", "r1_down", "r1_left", "r1_right", "r1_load"}


def test_heading_turns_follow_rware():
    g = game(warehouse(kinematics="heading"))
    turns = {(c.actions[0], print_expr(c.guard)): print_expr(c.updates[0].assignments[0].value)
             for c in g.module("robot_r1").commands if c.actions[0] in ("r1_left", "r1_right")}
    # rware: Direction UP=0 DOWN=1 LEFT=2 RIGHT=3; turning right goes UP → RIGHT → DOWN → LEFT.
    assert [turns[("r1_right", f"r1_dir = {d}")] for d in range(4)] == ["3", "2", "0", "1"]
    assert [turns[("r1_left", f"r1_dir = {d}")] for d in range(4)] == ["2", "3", "1", "0"]


# --- the concurrent game's successors ----------------------------------------------------------------


@pytest.mark.parametrize(("starts", "states", "same_cell", "swapped"), [
    (((0, 0), (2, 0)), 5 * 5 + 4 * 4, 9, 0),
    (((0, 0), (1, 0)), 5 * 4 + 4 * 5 + 24, 0, 24),
])
def test_state_count_open_3x3_absolute(starts, states, same_cell, swapped):
    # The paper's robots have no `wait`: each step both move one cell, so the colours of their cells
    # on a chessboard (5 even, 4 odd cells) both flip. Starting on equal colours they only ever
    # share colours (5*5 + 4*4 position pairs, the 9 shared cells among them, no swap: adjacent
    # cells differ in colour); starting on different colours they never share a cell, and each of
    # the 24 ordered adjacent pairs is also reached by a swap (flag true). Loads stay 0 (no shelf).
    reached = reachable(game(warehouse(starts=starts)))
    assert len(reached) == states
    assert sum(s["r1_x"] == s["r2_x"] and s["r1_y"] == s["r2_y"] for s in reached) == same_cell
    assert sum(s["swap_r1_r2"] for s in reached) == swapped


@pytest.mark.slow
def test_state_count_open_3x3_heading():
    # rware's robots can wait and turn: all 81 position pairs with all 4 x 4 headings, plus, for each
    # of the 24 ordered adjacent pairs, the one state right after a swap (headings then opposite).
    reached = reachable(game(warehouse(kinematics="heading")))
    assert len(reached) == 81 * 16 + 24
    assert sum(s["swap_r1_r2"] for s in reached) == 24


@pytest.mark.parametrize(("starts", "joint", "kind"), [
    (((0, 0), (1, 0)), ("r1_right", "r2_left"), "swap"),
    (((0, 0), (2, 0)), ("r1_right", "r2_left"), "same cell"),
])
def test_collision_reachable_in_one_step(starts, joint, kind):
    g = game(warehouse(starts=starts))
    s0 = initial_state(g)
    assert not holds(g, "collision", s0)
    succ = successors(g, s0)
    colliding = {j for j, ts in succ.items() if any(holds(g, "collision", t) for t in ts)}
    assert colliding == {joint}
    (t,) = succ[joint]
    assert t["swap_r1_r2"] == (kind == "swap")
    assert (t["r1_x"], t["r1_y"]) == (starts[1] if kind == "swap" else (1, 0))


def test_swap_flag_clears_on_the_next_step():
    g = game(warehouse(starts=((0, 0), (1, 0))))
    (t,) = successors(g, initial_state(g))[("r1_right", "r2_left")]
    flags = {j: ts[0]["swap_r1_r2"] for j, ts in successors(g, t).items()}
    assert len(flags) == 6 and [j for j, f in flags.items() if f] == [("r1_left", "r2_right")]  # only swapping back


def test_heading_swap_needs_facing_robots():
    g = game(warehouse(starts=((0, 0), (1, 0)), kinematics="heading"))
    s = {**initial_state(g), "r1_dir": 3, "r2_dir": 2}   # r1 faces right, r2 faces left
    succ = successors(g, s)
    assert len(succ) == 25
    assert [j for j, ts in succ.items() if ts[0]["swap_r1_r2"]] == [("r1_forward", "r2_forward")]
    (t,) = successors(g, {**s, "r2_dir": 0})[("r1_forward", "r2_forward")]  # r2 faces up: border, stays
    assert (t["r1_x"], t["r2_x"], t["swap_r1_r2"]) == (1, 1, False) and holds(g, "collision", t)


def test_idle_robot_resets_the_swap_flag():
    g = game(warehouse("x.x\n.x.\n..g", starts=((1, 0), (0, 1))))
    s = {**initial_state(g), "r1_load": 1, "swap_r1_r2": True}   # r1 loaded between shelves: stuck
    succ = successors(g, s)
    assert {j[0] for j in succ} == {None}
    assert all(not ts[0]["swap_r1_r2"] for ts in succ.values())
    # from (1, 0): left onto the shelf, load, right again -- and stuck; exploring checks that every
    # joint action of every reachable state has its commands (212 states, as scmgc.verify counts)
    reached = reachable(g)
    assert len(reached) == 212
    assert any((t["r1_x"], t["r1_y"], t["r1_load"]) == (1, 0, 1) for t in reached)


# --- forbids ------------------------------------------------------------------------------------------


def test_state_forbid_strengthens_the_guard():
    wh = warehouse(forbids=(Forbid("r1", "right", Call("adjacent", (Ref("r1"), Ref("r2")))),))
    (cmd,) = commands(game(wh), "robot_r1", "r1_right")
    assert print_expr(cmd.guard) == ("r1_x <= 1 & !(r1_x = r2_x & (r1_y + 1 = r2_y | r2_y + 1 = r1_y) | "
                                     "r1_y = r2_y & (r1_x + 1 = r2_x | r2_x + 1 = r1_x))")
    assert cmd.origin.endswith("; forbid")


def test_forbid_on_a_joint_action_cancels_the_move():
    wh = warehouse(starts=((0, 0), (1, 0)), forbids=(Forbid("r1", "right", Call("does", (Ref("r2"), Ref("left")))),))
    g = game(wh)
    assert [c.actions for c in commands(g, "robot_r1", "r1_right")] == [("r1_right",), ("r1_right", "r2_left")]
    succ = successors(g, initial_state(g))
    (t,) = succ[("r1_right", "r2_left")]
    # r1 stays, r2 moves into its cell: no swap, but a collision all the same
    assert (t["r1_x"], t["r2_x"], t["swap_r1_r2"]) == (0, 0, False) and holds(g, "collision", t)
    (t,) = succ[("r1_right", "r2_down")]
    assert (t["r1_x"], t["r2_x"], t["r2_y"]) == (1, 1, 1)


def test_forbid_with_state_and_action_parts():
    when = Binary("|", eq(Call("attr", (Ref("r2"), Ref("y"))), Lit(1)), Call("does", (Ref("r2"), Ref("left"))))
    g = game(warehouse(starts=((0, 0), (1, 0)), forbids=(Forbid("r1", "right", when),)))
    s0 = initial_state(g)
    (t,) = successors(g, s0)[("r1_right", "r2_left")]
    assert (t["r1_x"], t["r2_x"]) == (0, 0)                             # cancelled
    assert "r1_right" not in {j[0] for j in successors(g, {**s0, "r2_y": 1})}  # not available
    # Cancelled moves break the chessboard parity: all 81 position pairs are reached, and swaps of
    # the three kinds not cancelled (18 of the 24 ordered adjacent pairs); exploring checks that
    # every joint action of every state has exactly one command per robot.
    reached = reachable(g)
    assert (len(reached), sum(s["swap_r1_r2"] for s in reached)) == (81 + 18, 18)


@pytest.mark.parametrize(("forbid", "message"), [
    (Forbid("r3", "up", Lit(True)), "forbid: unknown robot `r3`"),
    (Forbid("r1", "jump", Lit(True)), "forbid: `jump` is not an action under absolute kinematics"),
    (Forbid("r1", "up", Call("does", (Ref("r2"), Ref("fly")))), "`fly` is not an action"),
])
def test_bad_forbids(forbid, message):
    with pytest.raises(SpecError, match=message):
        lower_warehouse(warehouse(forbids=(forbid,)))


# --- costs and rewards ------------------------------------------------------------------------------


def test_collision_cost_per_robot_and_total():
    cost = CostSpec("collision", Call("collision", (Ref("r"), Ref("others"))), 0.0)
    rewards = {r.name: r for r in game(warehouse(costs=(cost,))).rewards}
    assert list(rewards) == ["collision_r1", "collision_r2", "collision"]
    r1 = rewards["collision_r1"]
    assert (r1.kind, r1.limit, r1.agent) == ("cost", 0.0, "r1")
    (item,) = r1.items
    assert (print_expr(item.guard), item.value, item.actions) == ("r1_x = r2_x & r1_y = r2_y | swap_r1_r2", Lit(1), None)
    assert len(rewards["collision"].items) == 2 and rewards["collision"].agent is None


def test_wall_bump_cost_is_a_transition_reward_under_heading():
    cost = CostSpec("bump", Call("wall_bump", (Ref("r"),)), 2.0)
    (item,) = next(r for r in game(warehouse(kinematics="heading", costs=(cost,))).rewards if r.name == "bump_r2").items
    assert item.actions == ("r2_forward",)
    assert print_expr(item.guard) == "r2_dir = 0 & r2_y = 0 | r2_dir = 1 & r2_y = 2 | r2_dir = 2 & r2_x = 0 | r2_dir = 3 & r2_x = 2"


def test_delivery_reward_under_absolute_kinematics():
    reward = RewardSpec("delivery", Call("delivered", (Ref("r"),)), Lit(1))
    rewards = {r.name: r for r in game(warehouse(SHELF_3X3, rewards=(reward,))).rewards}
    (item,) = rewards["delivery_r1"].items
    assert (item.actions, print_expr(item.guard), rewards["delivery_r1"].kind) == (("r1_unload",), "r1_x = 1 & r1_y = 2", "reward")


def test_mixing_actions_and_swaps_is_rejected():
    expr = Binary("|", Call("wall_bump", (Ref("r"),)), Call("swap", (Ref("r"), Ref("others"))))
    with pytest.raises(SpecError, match="cannot mix"):
        lower_warehouse(warehouse(kinematics="heading", costs=(CostSpec("c", expr, 0.0),)))


# --- predicate expansion ------------------------------------------------------------------------------


TINY = Warehouse(parametric(3, 8, 1), (Robot("r1", (0, 0)), Robot("r2", (9, 0)), Robot("r3", (0, 10))))
EXPANSIONS = [
    (Call("at", (Ref("r1"), Ref("goal"))),
     conj(Binary(">=", Ref("r1_x"), Lit(4)), Binary("<=", Ref("r1_x"), Lit(5)), eq("r1_y", 10))),
    (Call("at", (Ref("r"), Ref("goal"))), conj(Binary(">=", Ref("r2_x"), Lit(4)), Binary("<=", Ref("r2_x"), Lit(5)), eq("r2_y", 10))),
    (Call("load", (Ref("r"),)), Ref("r2_load")),
    (Call("carrying", (Ref("r1"),)), Binary(">", Ref("r1_load"), Lit(0))),
    (Call("attr", (Ref("r"), Ref("y"))), Ref("r2_y")),
    (Call("swap", (Ref("r"), Ref("others"))), Binary("|", Ref("swap_r1_r2"), Ref("swap_r2_r3"))),
    (Call("same_cell", (Ref("r3"), Ref("r1"))), conj(eq("r3_x", Ref("r1_x")), eq("r3_y", Ref("r1_y")))),
    (Binary("+", Call("load", (Ref("r1"),)), Call("max", (Lit(1), Lit(2)))), Binary("+", Ref("r1_load"), Call("max", (Lit(1), Lit(2))))),
]


@pytest.mark.parametrize(("expr", "expected"), EXPANSIONS, ids=[print_expr(e) for _, e in EXPANSIONS])
def test_expand_predicates(expr, expected):
    assert expand_predicates(expr, TINY, {"r": "r2"}) == expected


def test_at_shelf_on_tiny_is_compact():
    # 32 shelf cells in two 2x8 blocks (the middle block is rware's queue): two range tests
    assert print_expr(expand_predicates(Call("at", (Ref("r1"), Ref("shelf"))), TINY)) == (
        "r1_x >= 1 & r1_x <= 2 & r1_y >= 1 & r1_y <= 8 | r1_x >= 7 & r1_x <= 8 & r1_y >= 1 & r1_y <= 8")


CALL = Span("w.scmg", 7, 9)
MISUSE = [
    (Call("at", (Ref("r9"), Ref("goal")), CALL), "`at`: `r9` is not a robot"),
    (Call("at", (Ref("r1"), Ref("dock")), CALL), "`at`: `dock` is not a zone"),
    (Call("same_cell", (Ref("r1"),), CALL), "`same_cell` takes 2 argument"),
    (Call("wall_bump", (Ref("r1"),), CALL), "`wall_bump` describes a step"),
    (Call("attr", (Ref("r1"), Ref("heading")), CALL), "robots have no heading under absolute kinematics"),
    (Call("attr", (Ref("r1"), Ref("speed")), CALL), "robots have no attribute `speed`"),
]


@pytest.mark.parametrize(("expr", "message"), MISUSE, ids=[m for _, m in MISUSE])
def test_expand_predicates_misuse(expr, message):
    with pytest.raises(SpecError) as err:
        expand_predicates(expr, TINY)
    (diag,) = err.value.diagnostics
    assert message in diag.message and diag.span == CALL


# --- players, starts, validity -----------------------------------------------------------------------


def test_players_take_names_from_the_spec():
    g = game(warehouse(players=(("player1", ("r1",)), ("player2", ("r2",)))))
    assert [(p.name, p.modules, len(p.actions)) for p in g.players] == [
        ("player1", ("robot_r1",), 5), ("player2", ("robot_r2",), 5)]


@pytest.mark.parametrize(("kw", "message"), [
    ({"players": (("team", ("r1", "r2")),)}, "player `team` controls 2 robots"),
    ({"players": (("p1", ("r1",)),)}, "robot `r2` belongs to no player"),
    ({"starts": ((0, 0), (0, 0))}, "both start at"),
    ({"starts": ((0, 0), (5, 0))}, "outside the 3x3 grid"),
])
def test_bad_warehouses(kw, message):
    with pytest.raises(SpecError, match=message):
        lower_warehouse(warehouse(**kw))


def test_random_start_uses_an_init_predicate():
    wh = Warehouse(parse_grid(SHELF_3X3), (Robot("r1", (0, 0)), Robot("r2", "random")))
    parts = lower_warehouse(wh)
    assert all(v.init is None for m in parts.modules for v in m.variables)
    assert print_expr(parts.init) == ("r1_x = 0 & r1_y = 0 & r1_load = 0 & !(r2_x = 1 & r2_y >= 1) & r2_load = 0 & "
                                      "!(r1_x = r2_x & r1_y = r2_y) & !swap_r1_r2")


@pytest.mark.parametrize("kinematics", ["absolute", "heading"])
def test_lowered_games_are_valid(kinematics):
    from scmgc.ir.validate import validate

    wh = Warehouse(parametric(3, 8, 1), (Robot("r1", (0, 0), "up"), Robot("r2", (9, 10), "left")), kinematics,
                   costs=(CostSpec("collision", Call("collision", (Ref("r"), Ref("others"))), 0.0),),
                   forbids=(Forbid("r1", "up" if kinematics == "absolute" else "forward",
                                   Call("does", (Ref("r2"), Ref("down" if kinematics == "absolute" else "noop")))),))
    assert validate(game(wh)) == []


# --- the abstraction against rware itself ----------------------------------------------------------


def test_model_over_approximates_rware_steps():
    """docs/warehouse.md's soundness claim, on random rware-tiny rollouts with four robots: from the
    abstract state, the model's step under the same joint action (rware's shelf-cancelled forwards
    and empty toggles read as noop) reaches rware's successor when rware's conflict resolver
    cancelled no move, and a collision state when it cancelled one."""
    rw = pytest.importorskip("rware.warehouse")
    import numpy as np

    env = rw.Warehouse(3, 8, 1, 4, 0, 1, 2, None, None, rw.RewardType.INDIVIDUAL)
    env.reset(seed=3)
    names = [f"r{i + 1}" for i in range(4)]
    robots = tuple(Robot(n, (int(a.x), int(a.y)), ("up", "down", "left", "right")[a.dir.value])
                   for n, a in zip(names, env.agents))
    g = game(Warehouse(parametric(3, 8, 1), robots, "heading"))
    flags = {v.name: False for m in g.modules if m.name.startswith("monitor_") for v in m.variables}
    action_names = ("noop", "forward", "left", "right", "toggle_load")

    def abstract() -> dict:
        out = dict(flags)
        for n, a in zip(names, env.agents):
            out.update({f"{n}_x": int(a.x), f"{n}_y": int(a.y), f"{n}_dir": a.dir.value,
                        f"{n}_load": int(a.carrying_shelf is not None)})
        return out

    rng = np.random.default_rng(0)
    clean = conflicts = relabelled = 0
    for _ in range(300):
        actions = [int(a) for a in rng.integers(0, 5, size=4)]
        shelves, agents = env.grid[1], env.grid[0]
        read_as = []
        for a, act in zip(env.agents, actions):
            a.req_action = rw.Action(act)  # as env.step does, to ask rware for its target
            tx, ty = a.req_location(env.grid_size)
            blocked = (act == 1 and a.carrying_shelf is not None and (tx, ty) != (a.x, a.y) and shelves[ty, tx]
                       and not (agents[ty, tx] and env.agents[agents[ty, tx] - 1].carrying_shelf))
            empty_toggle = act == 4 and a.carrying_shelf is None and not shelves[a.y, a.x] and not env.highways[a.y, a.x]
            read_as.append("noop" if blocked or empty_toggle else action_names[act])
            relabelled += bool(blocked or empty_toggle)
        targets = [a.req_location(env.grid_size) if r == "forward" else (a.x, a.y) for a, r in zip(env.agents, read_as)]
        before = abstract()
        env.step(actions)
        (after,) = step(g, before, tuple(f"{n}_{r}" for n, r in zip(names, read_as)))
        if all((a.x, a.y) == t for a, t in zip(env.agents, targets)):
            clean += 1
            assert {k: v for k, v in after.items() if k not in flags} == {k: v for k, v in abstract().items() if k not in flags}
            assert not holds(g, "collision", after)
        else:
            conflicts += 1
            assert holds(g, "collision", after)
    # seeded: 294 steps without and 6 with a cancelled move; 26 actions read as noop
    assert (clean, conflicts, relabelled) == (294, 6, 26)
