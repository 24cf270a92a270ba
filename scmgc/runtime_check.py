"""Exact reductions of a runtime check (``scmgc check SPEC --init SNAPSHOT --horizon k``): answer a
property without the product of all robots where a condition, checked on the game, shows that the
answer is the product's; otherwise say why not, and the plain product answers it.

Both reductions answer ``Pmax=? [F<=k target]`` where (docs/verification.md, "Runtime verification
at scale", gives the argument)

- every player is in the coalition (``<<*>>``, all players by name, or none), and there is one
  initial state;
- the game meets the online shield's conditions (:func:`scmgc.shield.locality.step_tables`):
  warehouse robots whose steps read only their own variables, no slips, a stay action.

Then the coalition decides every move and nothing is random, so the value is 1 when some joint
path of at most k steps reaches the target and 0 otherwise, and the robots move independently:
each robot's reachable local states per step (from its own step table, all robots step by step,
stopping at the first step that decides) answer it.

- **robot pairs**: the target is the pairwise collision (one cell, or swapped cells). It is
  reachable exactly when, for some pair and some step t <= k, a cell is reachable by both robots
  at step t, or one robot can move c -> c' at step t while the other moves c' -> c.
- **single robots**: every disjunct of the target reads one robot's variables (the rware specs'
  ``loaded_at_goal``). It is reachable exactly when some robot can reach a local state where one
  of its disjuncts holds.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, replace

import numpy as np

from scmgc.analysis.semantics import inline
from scmgc.analysis.simplify import disjuncts
from scmgc.diagnostics import SpecError
from scmgc.ir.expr import Expr, LabelRef, free_names
from scmgc.ir.game import Game
from scmgc.ir.printer import print_expr
from scmgc.ir.props import Coalition, Eventually, ProbOp, Property, RewardOp
from scmgc.shield.locality import FALLBACK, RobotTables, StepTables, is_pairwise_collision, step_tables
from scmgc.verify.compile import ExprCompiler, constant_values

PAIRS = "robot pairs"
SINGLES = "single robots"


@dataclass(frozen=True)
class Reduced:
    """A property answered by a reduction: its exact ``value``, the robot-local states explored
    (each robot's states per step, summed), and a line saying what decided it."""

    value: float
    reduction: str
    states: int
    detail: str
    time_s: float


@dataclass(frozen=True)
class Refused:
    """Why no reduction applies to a property (the plain product answers it)."""

    reason: str


def reduce_property(game: Game, prop: Property) -> Reduced | Refused:
    """``prop``'s value on ``game`` (a runtime model: one initial state, bounded properties) by the
    first reduction whose conditions hold, or the reason none does."""
    start = time.perf_counter()
    try:
        k = _bounded_reachability(game, prop)
        target = inline(prop.formula.path.operand, game)
        robots = [p.modules[0].removeprefix("robot_") for p in game.players if len(p.modules) == 1]
        if is_pairwise_collision(target, game, robots):
            tables = step_tables(replace(game, properties=(replace(prop, tag="safety"),)))
            name, (value, states, detail) = PAIRS, _pairs_can_collide(tables, _initial_state(game), k)
        else:
            tables = step_tables(replace(game, properties=(_COLLISION_PROBE,)))
            sat = _robot_terms(game, tables, target)
            name, (value, states, detail) = SINGLES, _robots_can_reach(tables, sat, _initial_state(game), k)
    except SpecError as err:  # NotLocal: a condition of the tables; any other: the product reports it
        return Refused(str(err.diagnostics[0].message).removesuffix(f"; {FALLBACK}"))
    except _Outside as err:
        return Refused(str(err))
    return Reduced(value, name, states, detail, time.perf_counter() - start)


#: step_tables checks its conditions against a safety property; for a target other than the
#: collision, the lowering's own collision stands in (its conditions on the robots are the same).
_COLLISION_PROBE = Property(ProbOp(Eventually(LabelRef("collision")), Coalition(everyone=True), "max"),
                            "collision", "safety")


class _Outside(Exception):
    """A condition of the reduction that the property or the model does not meet."""


def _bounded_reachability(game: Game, prop: Property) -> int:
    """k of ``Pmax=? [F<=k bad]`` with every player in the coalition."""
    f = prop.formula
    if not (isinstance(f, ProbOp) and isinstance(f.path, Eventually) and f.path.bound is not None):
        raise _Outside("the property is not a probability of F<=k (what the runtime reductions answer)")
    if f.bound is not None or f.optimum != "max":
        raise _Outside("the property is not a Pmax=? query (the runtime reductions give the maximum's value)")
    players = [p.name for p in game.players]
    c = f.coalition
    named = {players[n - 1] if isinstance(n, int) and 0 < n <= len(players) else n for n in c.players} if c else set()
    if c is not None and not c.everyone and named != set(players):
        raise _Outside("the coalition is not every player: the others' choices oppose it, so no single path decides")
    try:
        k = ExprCompiler({}, constant_values(game)).evaluate(f.path.bound)
    except SpecError:
        raise _Outside("the step bound does not evaluate to a number") from None
    if isinstance(k, bool) or float(k) != int(k) or int(k) < 0:
        raise _Outside(f"the step bound {k} is not a non-negative integer")
    return int(k)


def _initial_state(game: Game) -> np.ndarray:
    """The one initial state (game variable order): a snapshot fixes it."""
    if game.init is not None or any(v.init is None for v in game.all_variables()):
        raise _Outside("the model has several initial states (a snapshot that does not fix every robot)")
    compiler = ExprCompiler({}, constant_values(game))
    return np.array([int(compiler.evaluate(v.init)) for v in game.all_variables()], np.int64)


def _pairs_can_collide(tables: StepTables, initial: np.ndarray, k: int) -> tuple[float, int, str]:
    """(value, local states explored, what decided it): step by step, each robot's reachable local
    states, cells and cell-to-cell moves; the first step at which some pair meets or swaps."""
    robots = tables.robots
    names = [r.player for r in robots]
    codes = [int(r.codes(initial[None, :])[0]) for r in robots]
    if min(codes) < 0:
        raise _Outside("a robot of the initial state is outside its variables' ranges")
    cells = [int(r.cell[c]) for r, c in zip(robots, codes)]
    for (i, a), (j, b) in itertools.combinations(enumerate(cells), 2):
        if a == b:
            return 1.0, len(robots), f"{names[i]} and {names[j]} share a cell in the snapshot"
    if initial[tables.swap_columns].any():
        return 1.0, len(robots), "a swap flag is set in the snapshot"
    layers = [np.array([c]) for c in codes]
    explored = len(robots)
    n_cells = max(int(r.cell.max()) for r in robots) + 1
    for t in range(1, k + 1):
        at, moves = [], []
        for n, r in enumerate(robots):
            src, dst = _successors(r, layers[n])
            layers[n] = np.unique(dst)
            explored += len(layers[n])
            at.append(np.unique(r.cell[layers[n]]))
            moved = r.cell[src] != r.cell[dst]
            moves.append(np.unique(r.cell[src[moved]] * n_cells + r.cell[dst[moved]]))
        for i, j in itertools.combinations(range(len(robots)), 2):
            if len(np.intersect1d(at[i], at[j], assume_unique=True)):
                return 1.0, explored, f"{names[i]} and {names[j]} can be in one cell at step {t}"
            back = (moves[j] % n_cells) * n_cells + moves[j] // n_cells
            if len(np.intersect1d(moves[i], back)):
                return 1.0, explored, f"{names[i]} and {names[j]} can swap cells at step {t}"
    return 0.0, explored, f"no pair of the {len(robots)} robots can collide within {_steps(k)}"


def _robot_terms(game: Game, tables: StepTables, target: Expr) -> list[np.ndarray]:
    """Per robot, its local states where a disjunct of ``target`` reading only that robot's
    variables holds; refused when a disjunct reads several robots (or none)."""
    constants = constant_values(game)
    own = [[tables.variables[c] for c in r.columns] for r in tables.robots]
    sat = [np.zeros(len(r.enabled), bool) for r in tables.robots]
    for term in disjuncts(target):
        if any(isinstance(n, (ProbOp, RewardOp, LabelRef)) for n in term.walk()):
            raise _Outside(f"the target's disjunct `{print_expr(term)}` is not a condition on the state's variables")
        names = free_names(term) - set(constants)
        owner = next((i for i, names_i in enumerate(own) if names and names <= set(names_i)), None)
        if owner is None:
            raise _Outside(f"the target's disjunct `{print_expr(term)}` does not read exactly one robot's variables "
                           "(neither the pairwise collision nor a condition on single robots)")
        r = tables.robots[owner]
        radix = r.highs - r.lows + 1
        local = r.lows + (np.arange(len(r.enabled))[:, None] // r.strides) % radix
        compiler = ExprCompiler({n: i for i, n in enumerate(own[owner])}, constants)
        sat[owner] |= np.broadcast_to(np.asarray(compiler.compile(term)(local), bool), sat[owner].shape)
    return sat


def _robots_can_reach(tables: StepTables, sat: list[np.ndarray], initial: np.ndarray, k: int) -> tuple[float, int, str]:
    """(value, local states explored, what decided it): step by step, each robot's reachable local
    states; the first step at which one of them is in its part of the target."""
    robots = tables.robots
    layers = [np.array([int(r.codes(initial[None, :])[0])]) for r in robots]
    if min(int(layer[0]) for layer in layers) < 0:
        raise _Outside("a robot of the initial state is outside its variables' ranges")
    explored = len(robots)
    for t in range(k + 1):
        if t:
            layers = [np.unique(_successors(r, layer)[1]) for r, layer in zip(robots, layers)]
            explored += sum(len(layer) for layer in layers)
        for r, layer, s in zip(robots, layers, sat):
            if s[layer].any():
                return 1.0, explored, (f"{r.player} can reach the target at step {t}" if t
                                       else f"{r.player} is in the target in the snapshot")
    return 0.0, explored, f"no robot of the {len(robots)} can reach the target within {_steps(k)}"


def _steps(k: int) -> str:
    return "1 step" if k == 1 else f"{k} steps"


def _successors(r: RobotTables, layer: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (local state, successor) pair of one step from the states of ``layer``."""
    rows, actions = np.nonzero(r.enabled[layer])
    return layer[rows], r.succ[layer[rows], actions]

