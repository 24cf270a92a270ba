"""When a shield can be a one-step check: the stay lemma, checked per game, and the per-robot step
tables it rests on (docs/shields.md gives the argument).

The lemma: if every robot has an action that is enabled everywhere, keeps it where it is and
that nothing cancels (rware's ``noop``), and the only bad states are the warehouse lowering's
pairwise collisions (two robots in one cell, or two robots that just swapped cells), then
every collision-free state is winning for the grand coalition's ``G !collision`` (all robots
staying is a safe step), so the maximally permissive shield allows exactly the joint actions
whose every outcome is collision-free: one step of the current state, pair by pair.

:func:`step_tables` checks each condition on the game IR and raises :class:`NotLocal`, naming the
one that fails, where it does not hold. Otherwise it returns per robot its step as tables over
the robot's own local states (its module's variables): enabled actions, successor, and the
successor when the real system cancels the action (:class:`scmgc.ir.game.Cancellable`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from scmgc.analysis.goals import safety_goals
from scmgc.analysis.semantics import inline
from scmgc.analysis.simplify import disjuncts
from scmgc.diagnostics import SpecError
from scmgc.ir.expr import Binary, Expr, Lit, Ref, conj, free_names
from scmgc.ir.game import BoolType, Game
from scmgc.verify.compile import ExprCompiler, constant_values
from scmgc.warehouse.predicates import module_name, swap_var, var

#: How the refusal ends: the reference shield is always there.
FALLBACK = "use the full-model shield (--shield-kind full)"


class NotLocal(SpecError):
    """The game is outside the conditions under which the online shield is exact and safe."""


@dataclass(frozen=True, eq=False)
class RobotTables:
    """One robot's step over its local states (codes of its own variables, mixed radix).

    ``columns``: its variables' columns in the game's variable order; ``enabled``/``succ``/
    ``real`` (n_local, n_actions): enabled, successor code, successor if the real system
    cancels the action (= ``succ`` where nothing cancels it; -1 where the action it becomes
    is not enabled: such an action is never allowed); ``cell`` (n_local,): ``y * width + x``
    (``width``: the range of x)."""

    player: str
    actions: tuple[str, ...]
    columns: np.ndarray
    lows: np.ndarray
    highs: np.ndarray
    strides: np.ndarray
    enabled: np.ndarray
    succ: np.ndarray
    real: np.ndarray
    cell: np.ndarray
    width: int
    stay: int

    def codes(self, S: np.ndarray) -> np.ndarray:
        """Local codes of the rows of ``S`` (game variable order); -1 where a value is out of range."""
        own = S[:, self.columns]
        inside = ((own >= self.lows) & (own <= self.highs)).all(axis=1)
        return np.where(inside, ((own - self.lows) * self.strides).sum(axis=1), -1)


@dataclass(frozen=True, eq=False)
class StepTables:
    robots: tuple[RobotTables, ...]
    #: Columns of the swap flags ``swap_<a>_<b>`` (any set: the state is a collision).
    swap_columns: np.ndarray
    variables: tuple[str, ...]
    properties: tuple[str, ...]
    width: int
    #: The farthest one step moves a robot (Manhattan): robots farther apart than twice this
    #: cannot collide in one step.
    reach: int


def step_tables(game: Game) -> StepTables:
    """The per-robot tables of ``game``, after checking every condition of the lemma."""
    if game.model_type != "csg":
        raise NotLocal(f"an online shield reads a csg's joint actions, not a {game.model_type}; {FALLBACK}")
    robots = _robots(game)
    properties = _collision_properties(game, robots)
    variables = tuple(v.name for v in game.all_variables())
    columns = {n: i for i, n in enumerate(variables)}
    constants = constant_values(game)
    tables = tuple(_robot_tables(game, p, robots[p], columns, constants) for p in robots)
    width = tables[0].width
    if any(len(t.columns) != len(tables[0].columns) for t in tables):
        raise NotLocal(f"the robots' modules have different variables; {FALLBACK}")
    if any(t.width != width for t in tables):
        raise NotLocal(f"the robots' x ranges differ: their cells are not one grid; {FALLBACK}")
    pairs = [swap_var(a, b) for a, b in itertools.combinations(robots, 2)]
    reach = max(_reach(t) for t in tables)
    return StepTables(tables, np.array([columns[s] for s in pairs], np.int64), variables, properties, width, reach)


# --- the conditions --------------------------------------------------------------------------------------


def _robots(game: Game) -> dict[str, str]:
    """player -> robot name: every player must be exactly one robot of the warehouse lowering
    (a player that is not a robot is an environment or an adversary the shield cannot steer)."""
    out = {}
    for p in game.players:
        robot = p.modules[0].removeprefix("robot_") if len(p.modules) == 1 else None
        if robot is None or tuple(p.modules) != (module_name(robot),):
            raise NotLocal(f"player {p.name} controls {', '.join(p.modules) or 'no module'}, not one warehouse robot: "
                           f"the online shield steers robots of a warehouse spec only (an adversary or environment "
                           f"player, or a generic module, is outside its argument); {FALLBACK}")
        out[p.name] = robot
    if len(out) < 2:
        raise NotLocal(f"the online shield is for two robots or more; {FALLBACK}")
    for m in game.modules:
        if not (m.name.startswith("robot_") or m.name.startswith("monitor_")):
            raise NotLocal(f"module {m.name} is neither a robot nor a collision monitor of the warehouse lowering; {FALLBACK}")
    return out


def _collision_properties(game: Game, robots: dict[str, str]) -> tuple[str, ...]:
    """The safety properties, each of which must call bad exactly the pairwise collisions."""
    goals = safety_goals(game)
    if not goals:
        raise SpecError("the model has no `safety` property, so a shield has nothing to enforce",
                        hint="tag the property a shield should keep, e.g. `safety S1: <<p1, p2>> Pmax=? [F collision]`")
    for g in goals:
        if not is_pairwise_collision(g.bad, game, list(robots.values())):
            raise NotLocal(f"safety property {g.property.name or '(unnamed)'} is not the pairwise collision invariant "
                           f"(two robots in one cell or swapping cells): the one-step argument covers that property "
                           f"only; {FALLBACK}")
    return tuple(g.property.name or "safety" for g in goals)


def is_pairwise_collision(bad: Expr, game: Game, robots: list[str]) -> bool:
    """Whether ``bad`` (formulas and labels inlined) is exactly the disjunction, over all pairs of
    ``robots``, of "in one cell" and the pair's swap flag: the lowering's ``collision``."""
    expected = set()
    for a, b in itertools.combinations(robots, 2):
        expected.add(conj(Binary("=", Ref(var(a, "x")), Ref(var(b, "x"))), Binary("=", Ref(var(a, "y")), Ref(var(b, "y")))))
        expected.add(Ref(swap_var(a, b)))
    return set(disjuncts(inline(bad, game))) == expected


def _robot_tables(game: Game, player_name: str, robot: str, columns: dict[str, int], constants) -> RobotTables:
    module = game.module(module_name(robot))
    player = next(p for p in game.players if p.name == player_name)
    actions = tuple(dict.fromkeys(tuple(player.actions) + tuple(c.actions[0] for c in module.commands)))
    own = [v.name for v in module.variables]
    if var(robot, "x") not in own or var(robot, "y") not in own:
        raise NotLocal(f"robot {robot} has no position variables {var(robot, 'x')}, {var(robot, 'y')}; {FALLBACK}")
    compiler = ExprCompiler({n: i for i, n in enumerate(own)}, constants,
                            {f.name: f.expr for f in game.formulas}, {lab.name: lab.expr for lab in game.labels},
                            booleans=frozenset(v.name for v in module.variables if isinstance(v.type, BoolType)))
    lows = np.array([0 if isinstance(v.type, BoolType) else int(compiler.evaluate(v.type.lo)) for v in module.variables])
    highs = np.array([1 if isinstance(v.type, BoolType) else int(compiler.evaluate(v.type.hi)) for v in module.variables])
    radix = highs - lows + 1
    strides = np.array([int(np.prod(radix[i + 1:])) for i in range(len(radix))], np.int64)
    local = np.array(list(itertools.product(*(range(lo, hi + 1) for lo, hi in zip(lows, highs)))), np.int64)
    n, k = len(local), len(actions)

    def local_only(e: Expr, what: str) -> None:
        foreign = free_names(inline(e, game)) - set(own) - set(constants)
        if foreign:
            raise NotLocal(f"robot {robot}'s {what} reads {', '.join(sorted(foreign))}, not only its own variables "
                           f"(a forbid rule naming another robot?): its step is not local; {FALLBACK}")

    enabled = np.zeros((n, k), bool)
    succ = np.full((n, k), -1, np.int64)
    for c in module.commands:
        if len(c.actions) != 1 or c.actions[0] not in actions:
            raise NotLocal(f"robot {robot} has a command on {', '.join(c.actions) or 'no action'}: only its own single "
                           f"actions are local; {FALLBACK}")
        local_only(c.guard, f"command `{c.actions[0]}`")
        if len(c.updates) != 1 or not _certain(c.updates[0].probability, compiler):
            raise NotLocal(f"robot {robot}'s action `{c.actions[0]}` has a probabilistic outcome (a slip): one step "
                           f"does not decide where the robot ends; {FALLBACK}")
        a = actions.index(c.actions[0])
        on = np.broadcast_to(np.asarray(compiler.compile(c.guard)(local), bool), (n,))
        if (on & enabled[:, a]).any():
            raise NotLocal(f"robot {robot}'s action `{c.actions[0]}` has two commands enabled in one state "
                           f"(a nondeterministic move); {FALLBACK}")
        nxt = local.copy()
        for asg in c.updates[0].assignments:
            local_only(asg.value, f"update of `{asg.variable}`")
            if asg.variable not in own:
                raise NotLocal(f"robot {robot} writes {asg.variable}, not its own variable; {FALLBACK}")
            nxt[:, own.index(asg.variable)] = np.broadcast_to(np.asarray(compiler.compile(asg.value)(local), np.int64), (n,))
        if ((nxt < lows) | (nxt > highs)).any(axis=1)[on].any():
            raise NotLocal(f"robot {robot}'s action `{c.actions[0]}` leaves its variables' ranges; {FALLBACK}")
        enabled[:, a] |= on
        succ[on, a] = ((nxt[on] - lows) * strides).sum(axis=1)
    codes = np.arange(n)
    stay = next((a for a in range(k) if enabled[:, a].all() and (succ[:, a] == codes).all()
                 and not any(c.action == actions[a] for c in game.cancellable)), None)
    if stay is None:
        raise NotLocal(f"robot {robot} has no action that is enabled in every state and keeps it where it is "
                       f"(rware's noop; absolute kinematics has none): the lemma that every collision-free state "
                       f"is winning does not hold; {FALLBACK}")
    real = np.where(enabled, succ, -1)
    for cancel in game.cancellable:
        if cancel.action not in actions:
            continue
        if cancel.becomes not in actions:
            raise NotLocal(f"cancellable `{cancel.action}` becomes `{cancel.becomes}`, not an action of robot {robot}; {FALLBACK}")
        local_only(cancel.when, f"cancellation of `{cancel.action}`")
        may = np.broadcast_to(np.asarray(compiler.compile(cancel.when)(local), bool), (n,))
        a, b = actions.index(cancel.action), actions.index(cancel.becomes)
        real[:, a] = np.where(may & enabled[:, a], np.where(enabled[:, b], succ[:, b], -1), real[:, a])
    x, y = local[:, own.index(var(robot, "x"))], local[:, own.index(var(robot, "y"))]
    width = int(highs[own.index(var(robot, "x"))]) + 1
    if (x < 0).any() or (y < 0).any():
        raise NotLocal(f"robot {robot}'s position has negative coordinates; {FALLBACK}")
    return RobotTables(player_name, actions, np.array([columns[v] for v in own], np.int64), lows, highs, strides,
                       enabled, succ, real, y * width + x, width, stay)


def _certain(p: Expr, compiler: ExprCompiler) -> bool:
    try:
        return isinstance(p, Lit) and float(p.value) == 1.0 or float(compiler.evaluate(p)) == 1.0
    except SpecError:
        return False


def _reach(t: RobotTables) -> int:
    """The farthest (Manhattan) any enabled action or its cancellation moves the robot."""
    width, moved = t.width, 0
    for table in (t.succ, t.real):
        on = table >= 0
        src = np.broadcast_to(t.cell[:, None], table.shape)[on]
        dst = t.cell[table[on]]
        moved = max(moved, int((np.abs(src % width - dst % width) + np.abs(src // width - dst // width)).max(initial=0)))
    return moved

