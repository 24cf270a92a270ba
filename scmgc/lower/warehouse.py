"""Lowering a :class:`~scmgc.warehouse.model.Warehouse` to game-IR pieces of a concurrent game (csg).

One module ``robot_<r>`` per robot owns ``<r>_x``, ``<r>_y``, ``<r>_load`` (and ``<r>_dir`` under
heading kinematics); its actions are ``<r>_<action>``. Robots move simultaneously and nothing
resolves their conflicts, so collisions stay visible: two robots in one cell is the state formula
``same_cell_<a>_<b>``, and a swap is recorded by a monitor module ``monitor_<a>_<b>`` whose boolean
``swap_<a>_<b>`` is true exactly in the state reached by a step in which ``a`` and ``b`` exchanged
cells. The label ``collision`` is their disjunction. docs/warehouse.md gives the full semantics,
the abstraction and why it is sound for safety.

The monitor has one command per joint action of its pair, so it needs nothing beyond the basic
CSG rule (a command ``[a,b]`` fires when the players chose ``a`` and ``b``). Two rules of
PRISM-games' CSG semantics (``simulator/Updater.java``) are needed only by forbid rules that name
other robots' actions (``does``): in one module, a command with joint label ``[a,b]`` overrides a
command ``[a]`` for the joint actions containing ``b``, and an action is offered when any
enabled command has it as its first label.

>>> from scmgc.warehouse.layout import parse_grid
>>> from scmgc.warehouse.model import Robot, Warehouse
>>> parts = lower_warehouse(Warehouse(parse_grid("...\\n.x.\\n.g."), (Robot("r1", (0, 0)), Robot("r2", (2, 0)))))
>>> [m.name for m in parts.modules], [len(m.commands) for m in parts.modules]
(['robot_r1', 'robot_r2', 'monitor_r1_r2'], [6, 6, 36])
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

from scmgc.diagnostics import Diagnostic, DiagnosticBag, Span, SpecError, did_you_mean
from scmgc.ir.expr import FALSE, TRUE, Binary, Expr, Lit, Ref, conj, disj, eq, free_names, neg
from scmgc.ir.game import (
    Assignment, BoolType, Cancellable, Command, Constant, Formula, Game, IntType, Label, Module, Player, RewardItem,
    RewardStructure, Update, Variable,
)
from scmgc.ir.props import Property
from scmgc.warehouse.model import ACTIONS, DROPPABLE, KEEPABLE, CostSpec, RewardSpec, Robot, Warehouse
from scmgc.warehouse.predicates import (
    HEADING_CODES, STEPS, action_label, assume_actions, cells_expr, does_atoms, expand_predicates, fold_bool,
    is_boolean, module_name, move_sources, robot_pairs, shelf_entries, swap_var, var,
)

#: rware's turns (``Agent.req_direction``): heading code → heading code.
LEFT_TURN = {0: 2, 2: 1, 1: 3, 3: 0}
RIGHT_TURN = {0: 3, 3: 1, 1: 2, 2: 0}
#: Abstraction vocabulary: what a model may keep, and what it always drops.
IDLE = "<idle>"  # pseudo-action of a robot that has no enabled action this step


@dataclass(frozen=True)
class WarehouseParts:
    """The game-IR pieces of a warehouse; :meth:`game` assembles them into a csg."""

    globals: tuple[Variable, ...]
    modules: tuple[Module, ...]
    players: tuple[Player, ...]
    formulas: tuple[Formula, ...]
    labels: tuple[Label, ...]
    rewards: tuple[RewardStructure, ...]
    #: The initial-states predicate, when robots start in a zone, at random or facing any way
    #: (then no variable has an ``init``); None when every variable has its own initial value.
    init: Expr | None = None
    notes: tuple[str, ...] = ()
    cancellable: tuple[Cancellable, ...] = ()

    def game(self, name: str, constants: tuple[Constant, ...] = (), formulas: tuple[Formula, ...] = (),
             labels: tuple[Label, ...] = (), properties: tuple[Property, ...] = ()) -> Game:
        """A csg of these parts plus the spec's own constants, formulas, labels and properties."""
        return Game(name, "csg", constants, self.globals, self.modules, self.players, self.formulas + formulas,
                    self.labels + labels, self.rewards, self.init, properties, self.notes, self.cancellable)


@dataclass(frozen=True)
class _Case:
    """One guarded effect of a robot action (a command before forbids are applied)."""

    guard: Expr
    updates: tuple[Update, ...]


STAY = (Update(Lit(1.0)),)


def lower_warehouse(wh: Warehouse) -> WarehouseParts:
    """The csg pieces of ``wh``; problems in the warehouse (bad starts, players, forbids, costs)
    are collected and raised together as one :class:`SpecError`."""
    forbids = _checked_forbids(wh)
    fixed = _has_fixed_init(wh)
    modules = [_robot_module(wh, r, forbids, fixed) for r in wh.robots]
    robot_modules = {m.name: m for m in modules}
    modules += [_monitor_module(wh, robot_modules[module_name(a)], robot_modules[module_name(b)], forbids, fixed)
                for a, b in robot_pairs(wh)]
    formulas, rewards = _formulas_and_rewards(wh)
    return WarehouseParts(
        globals=(),
        modules=tuple(modules),
        players=_players(wh, tuple(modules)),
        formulas=formulas,
        labels=(Label("collision", Ref("collision")),),
        rewards=tuple(rewards),
        init=None if fixed else _init_predicate(wh),
        notes=(_abstraction_note(wh),),
        cancellable=tuple(c for r in wh.robots for c in _cancellable(wh, r)),
    )


def warehouse_formulas(wh: Warehouse) -> tuple[Formula, ...]:
    """The formulas of :func:`lower_warehouse` (``collision``, ``r1_at_goal``, ...), after the same
    checks of the warehouse, its forbids, costs and rewards, without building the modules: what
    the warehouse env's evaluator of the spec's own expressions needs (the modules of 19 robots
    and their 171 pair monitors took most of its construction)."""
    _checked_forbids(wh)
    return _formulas_and_rewards(wh)[0]


def _checked_forbids(wh: Warehouse) -> dict[tuple[str, str], Expr]:
    """The warehouse checked (its problems raised together) and its forbid conditions."""
    bag = DiagnosticBag()
    _check_warehouse(wh, bag)
    bag.raise_if_errors()
    forbids = _forbid_conditions(wh, bag)
    bag.raise_if_errors()
    return forbids


def _formulas_and_rewards(wh: Warehouse) -> tuple[tuple[Formula, ...], list[RewardStructure]]:
    """The formulas users can name and the cost and reward structures (their problems raised together)."""
    bag = DiagnosticBag()
    formulas = _formulas(wh)
    bool_names = {swap_var(a, b) for a, b in robot_pairs(wh)} | {f.name for f in formulas}  # all conditions
    rewards: list[RewardStructure] = []
    for cost in wh.costs:
        rewards += _guarded(bag, lambda c=cost: _cost_structures(wh, c, bool_names))
    for reward in wh.rewards:
        rewards += _guarded(bag, lambda r=reward: _reward_structures(wh, r, bool_names))
    bag.raise_if_errors()
    return formulas, rewards


# --- checks --------------------------------------------------------------------------------------


def _check_warehouse(wh: Warehouse, bag: DiagnosticBag) -> None:
    lay = wh.layout
    if not wh.robots:
        bag.error("the warehouse has no robot", lay.span, hint="declare one, e.g. `robot r1 at (0, 0)`")
    names = [r.name for r in wh.robots]
    for name in sorted({n for n in names if names.count(n) > 1}):
        bag.error(f"robot `{name}` is declared {names.count(name)} times", wh.robots[names.index(name)].span)
    for r in wh.robots:
        if isinstance(r.start, tuple):
            if not (0 <= r.start[0] < lay.width and 0 <= r.start[1] < lay.height):
                bag.error(f"robot `{r.name}` starts at {r.start}, outside the {lay.width}x{lay.height} grid", r.span,
                          hint=f"x ranges over 0..{lay.width - 1}, y over 0..{lay.height - 1}")
            elif r.start in lay.walls:
                bag.error(f"robot `{r.name}` starts at {r.start}, which is a wall", r.span)
        elif r.start != "random" and lay.zone(r.start) is None:
            bag.error(f"robot `{r.name}` starts in unknown zone `{r.start}`", r.span,
                      hint=did_you_mean(r.start, dict(lay.zones)) or f"zones: {', '.join(dict(lay.zones))}, or `random`")
        if r.capacity < 1:
            bag.error(f"robot `{r.name}` has capacity {r.capacity}; it must carry at least one shelf", r.span)
        elif wh.kinematics == "heading" and r.capacity != 1:
            bag.error(f"robot `{r.name}` has capacity {r.capacity}, but rware's robots carry one shelf", r.span,
                      hint="use `capacity 1` with heading kinematics, or `kinematics absolute`")
    starts = [(r.start, r) for r in wh.robots if isinstance(r.start, tuple)]
    for i, (cell, r) in enumerate(starts):
        for other_cell, other in starts[:i]:
            if cell == other_cell:
                bag.error(f"robots `{other.name}` and `{r.name}` both start at {cell}", r.span,
                          hint="robots must start in distinct cells")
    _check_players(wh, bag)
    ab = wh.abstraction
    needed = {"position", "load"} | ({"heading"} if wh.kinematics == "heading" else set())
    for item in sorted(ab.keep - KEEPABLE):
        bag.error(f"the model cannot keep `{item}`", hint=f"it keeps {', '.join(sorted(KEEPABLE))} and drops requests")
    for item in sorted(needed - ab.keep):
        bag.error(f"the model cannot drop `{item}` yet", hint=f"keep {', '.join(sorted(needed))}")
    for item in sorted(ab.drop - DROPPABLE - KEEPABLE):
        bag.error(f"`drop {item}`: nothing of that name to drop", hint=f"droppable: {', '.join(sorted(DROPPABLE))}")


def _check_players(wh: Warehouse, bag: DiagnosticBag) -> None:
    robots = [r.name for r in wh.robots]
    owner: dict[str, str] = {}
    for player, members in wh.players:
        if len(members) != 1:
            bag.error(f"player `{player}` controls {len(members)} robots ({', '.join(members)}); in a concurrent game "
                      "each player picks one action per step",
                      hint="give each robot its own player and form the coalition in the property, e.g. `<<p1, p2>>`")
        for m in members:
            if m not in robots:
                bag.error(f"player `{player}`: unknown robot `{m}`", hint=did_you_mean(m, robots))
            elif m in owner:
                bag.error(f"robot `{m}` belongs to players `{owner[m]}` and `{player}`")
            owner.setdefault(m, player)
    if wh.players:
        for r in robots:
            if r not in owner:
                bag.error(f"robot `{r}` belongs to no player", hint=f"add `player {r} = {r}`")


def _guarded(bag: DiagnosticBag, build) -> list[RewardStructure]:
    """``build()``, with its SpecError's diagnostics moved into ``bag`` (so all problems are reported)."""
    try:
        return build()
    except SpecError as err:
        bag.extend(err.diagnostics)
        return []


# --- robot modules --------------------------------------------------------------------------------


def _robot_module(wh: Warehouse, robot: Robot, forbids: dict[tuple[str, str], Expr], fixed: bool) -> Module:
    lay, r = wh.layout, robot.name
    start = robot.start if isinstance(robot.start, tuple) else None
    variables = [
        Variable(var(r, "x"), IntType(Lit(0), Lit(lay.width - 1)), Lit(start[0]) if fixed and start else None, robot.span),
        Variable(var(r, "y"), IntType(Lit(0), Lit(lay.height - 1)), Lit(start[1]) if fixed and start else None, robot.span),
        Variable(var(r, "load"), IntType(Lit(0), Lit(robot.capacity)), Lit(0) if fixed else None, robot.span),
    ]
    if wh.kinematics == "heading":
        init = Lit(HEADING_CODES[robot.facing]) if fixed and robot.facing else None
        variables.append(Variable(var(r, "dir"), IntType(Lit(0), Lit(3)), init, robot.span))
    cases = _absolute_cases(wh, robot) if wh.kinematics == "absolute" else _heading_cases(wh, robot)
    commands: list[Command] = []
    where = f"{robot.span.file}:{robot.span.line} " if robot.span else ""
    for action in ACTIONS[wh.kinematics]:
        origin = f"{where}robot {r}, action {action}"
        for case in cases.get(action, ()):
            commands += _forbidden(wh, r, action, case, forbids.get((r, action)), origin)
    return Module(module_name(r), tuple(variables), tuple(commands), robot.span)


def _absolute_cases(wh: Warehouse, robot: Robot) -> dict[str, list[_Case]]:
    """The paper's robots: a move goes one cell if it stays in the grid, off walls, and (when
    loaded) off shelf cells; otherwise it is not available. Loading needs a shelf cell and spare
    capacity; unloading a load and a shelf or goal cell."""
    lay, r = wh.layout, robot.name
    load = Ref(var(r, "load"))
    cases: dict[str, list[_Case]] = {}
    for direction, (dx, dy) in STEPS.items():
        entries = shelf_entries(lay, direction)
        loaded_ok = disj(eq(load, 0), neg(cells_expr(lay, r, entries))) if entries else TRUE
        guard = conj(cells_expr(lay, r, move_sources(lay, direction)), loaded_ok)
        axis, delta = ("x", dx) if dx else ("y", dy)
        cases[direction] = [_Case(guard, (_step(var(r, axis), delta),))]
    cases["load"] = [_Case(conj(cells_expr(lay, r, lay.shelves), Binary("<", load, Lit(robot.capacity))),
                           (_step(var(r, "load"), 1),))]
    cases["unload"] = [_Case(conj(Binary(">", load, Lit(0)), cells_expr(lay, r, lay.shelves | set(lay.goals))),
                             (_step(var(r, "load"), -1),))]
    return {a: [c for c in cs if c.guard != FALSE] for a, cs in cases.items()}


def _heading_cases(wh: Warehouse, robot: Robot) -> dict[str, list[_Case]]:
    """rware's robots: every action is always available. ``forward`` moves one cell in the heading
    unless that leaves the grid or hits a wall (then it stays); ``left``/``right`` turn;
    ``toggle_load`` picks up the shelf of a shelf cell or puts the carried one down there.
    Where rware's outcome depends on shelf positions the model drops (a loaded robot entering a
    shelf cell; an empty robot lifting under a shelf cell), the model takes the move / the lift:
    rware's other outcome (cancelled) is exactly ``noop``'s."""
    lay, r = wh.layout, robot.name
    direction, load = Ref(var(r, "dir")), Ref(var(r, "load"))
    free = set(lay.cells())
    forward: list[_Case] = []
    blocked: list[Expr] = []
    for name, code in HEADING_CODES.items():
        sources = move_sources(lay, name)
        dx, dy = STEPS[name]
        axis, delta = ("x", dx) if dx else ("y", dy)
        if sources:
            forward.append(_Case(conj(eq(direction, code), cells_expr(lay, r, sources)), (_step(var(r, axis), delta),)))
        if sources != free:
            blocked.append(conj(eq(direction, code), cells_expr(lay, r, free - sources)))
    if blocked:
        forward.append(_Case(disj(*blocked), STAY))
    on_shelf = cells_expr(lay, r, lay.shelves)
    toggle = [_Case(conj(eq(load, 0), on_shelf), (_set(var(r, "load"), Lit(1)),)),
              _Case(conj(Binary(">", load, Lit(0)), on_shelf), (_set(var(r, "load"), Lit(0)),)),
              _Case(neg(on_shelf), STAY)]
    return {
        "noop": [_Case(TRUE, STAY)],
        "forward": forward,
        "left": [_Case(eq(direction, c), (_set(var(r, "dir"), Lit(LEFT_TURN[c])),)) for c in range(4)],
        "right": [_Case(eq(direction, c), (_set(var(r, "dir"), Lit(RIGHT_TURN[c])),)) for c in range(4)],
        "toggle_load": [c for c in toggle if c.guard != FALSE],
    }


def _cancellable(wh: Warehouse, robot: Robot) -> list[Cancellable]:
    """The two heading-kinematics actions whose rware outcome depends on where shelves stand (see
    :func:`_heading_cases`): the model takes them, rware may cancel them (then ``noop``'s effect)."""
    if wh.kinematics != "heading":
        return []
    lay, r = wh.layout, robot.name
    direction, load = Ref(var(r, "dir")), Ref(var(r, "load"))
    facing_shelf = disj(*(conj(eq(direction, code), cells_expr(lay, r, shelf_entries(lay, name)))
                          for name, code in HEADING_CODES.items()))
    out = [Cancellable(action_label(r, "forward"), conj(Binary(">", load, Lit(0)), facing_shelf), action_label(r, "noop")),
           Cancellable(action_label(r, "toggle_load"), conj(eq(load, 0), cells_expr(lay, r, lay.shelves)),
                       action_label(r, "noop"))]
    return [c for c in out if c.when != FALSE]


def _step(name: str, delta: int) -> Update:
    return _set(name, Binary("+" if delta > 0 else "-", Ref(name), Lit(abs(delta))))


def _set(name: str, value: Expr) -> Update:
    return Update(Lit(1.0), (Assignment(name, value),))


# --- forbids -------------------------------------------------------------------------------------


def _forbid_conditions(wh: Warehouse, bag: DiagnosticBag) -> dict[tuple[str, str], Expr]:
    """``(robot, action)`` → when it is forbidden (the disjunction of its forbid rules, expanded)."""
    robots = [r.name for r in wh.robots]
    actions = ACTIONS[wh.kinematics]
    out: dict[tuple[str, str], Expr] = {}
    for f in wh.forbids:
        if f.robot not in robots:
            bag.error(f"forbid: unknown robot `{f.robot}`", f.span, hint=did_you_mean(f.robot, robots))
            continue
        if f.action not in actions:
            bag.error(f"forbid: `{f.action}` is not an action under {wh.kinematics} kinematics", f.span,
                      hint=did_you_mean(f.action, actions) or f"actions: {', '.join(actions)}")
            continue
        try:
            cond = expand_predicates(f.when, wh, step=True)
        except SpecError as err:
            bag.extend(err.diagnostics)
            continue
        key = (f.robot, f.action)
        out[key] = disj(out[key], cond) if key in out else cond
    return out


def _forbidden(wh: Warehouse, robot: str, action: str, case: _Case, when: Expr | None, origin: str) -> list[Command]:
    """The commands of one case under its forbid condition.

    The part of the condition that holds whatever the other robots do (a state condition)
    strengthens the guard: there the action is not available. The part about other robots'
    simultaneous actions (``does(r2, down)``) cannot remove the action from the robot's choices,
    because in a concurrent game a player's choices cannot depend on what the others pick at the
    same time. Instead, joint commands ``[r1_up, r2_down]`` override ``[r1_up]`` and cancel the
    move (the robot stays) in the joint actions the condition forbids."""
    label = action_label(robot, action)
    if when is None:
        return [Command((label,), case.guard, case.updates, origin)]
    when = assume_actions(when, {robot: action})
    origin = f"{origin}; forbid"
    others = _mentioned(when, exclude=(robot,))
    regardless = assume_actions(when, {o: IDLE for o in others})  # the part about states only
    guard = conj(case.guard, neg(regardless))
    commands = [Command((label,), guard, case.updates, origin)]
    for combo in _combos(wh, others) if others else ():
        cond = assume_actions(when, dict(zip(others, combo)))
        if cond in (FALSE, regardless):
            continue  # the plain command covers this joint action
        labels = (label,) + tuple(action_label(o, a) for o, a in zip(others, combo))
        if cond != TRUE:
            commands.append(Command(labels, conj(guard, neg(cond)), case.updates, origin))
        commands.append(Command(labels, conj(guard, cond), STAY, f"{origin} (cancelled)"))
    return [c for c in commands if c.guard != FALSE]


def _mentioned(e: Expr, exclude: tuple[str, ...] = ()) -> list[str]:
    """Robots whose actions ``e`` asks about, in first-mention order."""
    return list(dict.fromkeys(r for r, _ in does_atoms(e) if r not in exclude))


def _combos(wh: Warehouse, robots: list[str]) -> list[tuple[str, ...]]:
    """Every joint choice of ``robots`` among the actions their modules offer."""
    return list(itertools.product(*(_offered(wh, r) for r in robots)))


@functools.lru_cache(maxsize=64)
def _offered(wh: Warehouse, robot: str) -> tuple[str, ...]:
    """The actions robot ``robot`` has commands for (``load`` is absent from a layout without shelves)."""
    r = next(x for x in wh.robots if x.name == robot)
    cases = _absolute_cases(wh, r) if wh.kinematics == "absolute" else _heading_cases(wh, r)
    return tuple(a for a in ACTIONS[wh.kinematics] if cases.get(a))


# --- swap monitors --------------------------------------------------------------------------------


def _swap_moves(wh: Warehouse, a: str, b: str) -> list[tuple[str, str, Expr]]:
    """``(a's action, b's action, where that joint move exchanges their cells)``."""
    ax, ay, bx, by = (Ref(var(a, "x")), Ref(var(a, "y")), Ref(var(b, "x")), Ref(var(b, "y")))

    def next_to(u: Ref, v: Ref) -> Expr:  # u + 1 = v
        return eq(Binary("+", u, Lit(1)), v)

    east, west = conj(eq(ay, by), next_to(ax, bx)), conj(eq(ay, by), next_to(bx, ax))
    south, north = conj(eq(ax, bx), next_to(ay, by)), conj(eq(ax, bx), next_to(by, ay))  # b below / above a
    if wh.kinematics == "absolute":
        return [("right", "left", east), ("left", "right", west), ("down", "up", south), ("up", "down", north)]
    h = HEADING_CODES
    da, db = Ref(var(a, "dir")), Ref(var(b, "dir"))
    facing = disj(conj(eq(da, h["right"]), eq(db, h["left"]), east), conj(eq(da, h["left"]), eq(db, h["right"]), west),
                  conj(eq(da, h["down"]), eq(db, h["up"]), south), conj(eq(da, h["up"]), eq(db, h["down"]), north))
    return [("forward", "forward", facing)]


def _monitor_module(wh: Warehouse, a: Module, b: Module, forbids: dict[tuple[str, str], Expr], fixed: bool) -> Module:
    """``swap_<a>_<b>``: true exactly after a step in which robots ``a`` and ``b`` exchanged cells.

    One command per joint action of the pair sets the flag (to the swap geometry for opposite
    moves, else false); where one robot can have no enabled action, commands on the other's
    actions alone reset the flag when it idles. Only a forbid on a swap move that mentions a third
    robot's action needs joint labels of three robots, overriding the pair's command."""
    ra, rb = a.name.removeprefix("robot_"), b.name.removeprefix("robot_")
    flag = swap_var(ra, rb)
    origin = f"collision monitor {ra}/{rb}"
    swaps = {(ma, mb): geometry for ma, mb, geometry in _swap_moves(wh, ra, rb)}
    commands: list[Command] = []
    for la, lb in itertools.product(_first_labels(a), _first_labels(b)):
        ma, mb = la.removeprefix(f"{ra}_"), lb.removeprefix(f"{rb}_")
        geometry = swaps.get((ma, mb), FALSE)
        cancel_a = assume_actions(forbids.get((ra, ma), FALSE), {ra: ma, rb: mb}) if geometry != FALSE else FALSE
        cancel_b = assume_actions(forbids.get((rb, mb), FALSE), {ra: ma, rb: mb}) if geometry != FALSE else FALSE
        extras = _mentioned(disj(cancel_a, cancel_b))
        for combo in [()] + (_combos(wh, extras) if extras else []):
            chosen = dict(zip(extras, combo)) if combo else {e: IDLE for e in extras}
            swapped = fold_bool(conj(geometry, neg(assume_actions(cancel_a, chosen)), neg(assume_actions(cancel_b, chosen))))
            labels = (la, lb) + tuple(action_label(e, x) for e, x in zip(extras, combo))
            commands.append(Command(labels, TRUE, (_set(flag, swapped),), f"{origin}: {ma}/{mb}"))
    for idle, other in ((a, b), (b, a)):
        if _can_idle(wh, idle, forbids):
            stuck = neg(disj(*(c.guard for c in idle.commands)))
            commands += [Command((label,), stuck, (_set(flag, FALSE),), f"{origin}: {idle.name} idles")
                         for label in _first_labels(other)]
    return Module(f"monitor_{ra}_{rb}", (Variable(flag, BoolType(), FALSE if fixed else None),), tuple(commands))


def _first_labels(module: Module) -> list[str]:
    """The actions a robot module offers, in command order."""
    return list(dict.fromkeys(c.actions[0] for c in module.commands))


def _can_idle(wh: Warehouse, module: Module, forbids: dict[tuple[str, str], Expr]) -> bool:
    """Whether the robot may have no enabled action: heading robots always have ``noop``; an
    absolute robot is stuck where no move, load or unload is possible. Forbids may take any away."""
    robot = module.name.removeprefix("robot_")
    if any(r == robot for r, _ in forbids):
        return True
    if wh.kinematics == "heading":
        return False
    lay = wh.layout
    capacity = next(r.capacity for r in wh.robots if r.name == robot)
    moves = {d: (move_sources(lay, d), shelf_entries(lay, d)) for d in STEPS}
    # Only whether the load is 0, between, or full matters below: three loads stand for all of
    # them, so a capacity of 2**31 - 1 costs what a capacity of 2 does.
    for cell in lay.cells():
        for load in sorted({0, min(1, capacity), capacity}):
            movable = any(cell in src and (load == 0 or cell not in entries) for src, entries in moves.values())
            loadable = cell in lay.shelves and load < capacity
            unloadable = load > 0 and (cell in lay.shelves or cell in lay.goals)
            if not (movable or loadable or unloadable):
                return True
    return False


# --- players, formulas, initial states ------------------------------------------------------------


def robot_agents(game: Game, wh: Warehouse) -> tuple[str, ...] | None:
    """The robot each of ``game``'s players moves, in player order: the envs' agent names (both
    envs name agents by robot). None when the game's players are not the warehouse's (a derived
    mdp's single agent, a smg's)."""
    owned = {player: robots[0] for player, robots in wh.players} if wh.players else {r.name: r.name for r in wh.robots}
    names = tuple(owned.get(p.name) for p in game.players)
    return names if game.model_type == "csg" and names and None not in names else None


def _players(wh: Warehouse, modules: tuple[Module, ...]) -> tuple[Player, ...]:
    groups = wh.players or tuple((r.name, (r.name,)) for r in wh.robots)
    by_name = {m.name: m for m in modules}
    players = []
    for name, (robot,) in groups:
        module = by_name[module_name(robot)]
        actions = tuple(dict.fromkeys(c.actions[0] for c in module.commands))
        players.append(Player(name, (module.name,), actions))
    return tuple(players)


def _formulas(wh: Warehouse) -> tuple[Formula, ...]:
    """Names users can write in labels and properties (``collision``, ``r1_at_goal``, ...)."""
    lay = wh.layout
    out: list[Formula] = []
    for a, b in robot_pairs(wh):
        out.append(Formula(f"same_cell_{a}_{b}", conj(eq(var(a, "x"), Ref(var(b, "x"))), eq(var(a, "y"), Ref(var(b, "y"))))))
        out.append(Formula(f"collision_{a}_{b}", disj(Ref(f"same_cell_{a}_{b}"), Ref(swap_var(a, b)))))
    for r in wh.robots:
        mine = [f"collision_{a}_{b}" for a, b in robot_pairs(wh) if r.name in (a, b)]
        out.append(Formula(f"{r.name}_collided", disj(*map(Ref, mine))))
        out.append(Formula(f"{r.name}_carrying", Binary(">", Ref(var(r.name, "load")), Lit(0))))
        out.append(Formula(f"{r.name}_at_goal", cells_expr(lay, r.name, set(lay.goals))))
    out.append(Formula("collision", disj(*(Ref(f"collision_{a}_{b}") for a, b in robot_pairs(wh)))))
    return tuple(out)


def _has_fixed_init(wh: Warehouse) -> bool:
    """Whether every variable has one initial value (else the game needs an init predicate)."""
    return all(isinstance(r.start, tuple) and (wh.kinematics != "heading" or r.facing is not None) for r in wh.robots)


def _init_predicate(wh: Warehouse) -> Expr:
    """Starts in a zone / anywhere on a corridor, any heading unless given, pairwise distinct cells."""
    lay = wh.layout
    parts: list[Expr] = []
    for r in wh.robots:
        if isinstance(r.start, tuple):
            parts += [eq(var(r.name, "x"), r.start[0]), eq(var(r.name, "y"), r.start[1])]
        else:
            zone = lay.zone("corridor" if r.start == "random" else r.start)
            parts.append(cells_expr(lay, r.name, zone or frozenset()))
        parts.append(eq(var(r.name, "load"), 0))
        if wh.kinematics == "heading" and r.facing is not None:
            parts.append(eq(var(r.name, "dir"), HEADING_CODES[r.facing]))
    for a, b in robot_pairs(wh):
        parts.append(neg(conj(eq(var(a, "x"), Ref(var(b, "x"))), eq(var(a, "y"), Ref(var(b, "y"))))))
        parts.append(neg(Ref(swap_var(a, b))))
    return conj(*parts)


def _abstraction_note(wh: Warehouse) -> str:
    kept = "position, heading, load" if wh.kinematics == "heading" else "position, load"
    dropped = "requests, shelf positions" if wh.kinematics == "heading" else "requests"
    return (f"abstraction: keeps {kept}; drops {dropped} (as nondeterminism: the model over-approximates "
            f"the environment, sound for safety); kinematics {wh.kinematics}; collisions are not resolved")


# --- costs and rewards ----------------------------------------------------------------------------


def _cost_structures(wh: Warehouse, cost: CostSpec, bool_names: set[str]) -> list[RewardStructure]:
    """``cost name(r) = expr limit c``: one cost structure ``name_<robot>`` per robot (agent,
    limit), plus ``name``, their sum; a global cost (no parameter) is one structure ``name``."""
    if cost.param is None:
        items = _items(wh, cost.expr, None, {}, bool_names, cost.span)
        return [RewardStructure(cost.name, items, "cost", cost.limit, None, cost.span)]
    per_robot = [RewardStructure(f"{cost.name}_{r.name}", _items(wh, cost.expr, None, {cost.param: r.name}, bool_names, cost.span),
                                 "cost", cost.limit, r.name, cost.span) for r in wh.robots]
    total = RewardStructure(cost.name, tuple(i for s in per_robot for i in s.items), "cost", None, None, cost.span)
    return per_robot + [total]


def _reward_structures(wh: Warehouse, reward: RewardSpec, bool_names: set[str]) -> list[RewardStructure]:
    """``reward name = cond : value``: ``name_<robot>`` per robot (``global`` scope: every robot
    earns every robot's rewards) plus ``name``, the team's total."""
    if reward.param is None:
        items = _items(wh, reward.condition, reward.value, {}, bool_names, reward.span)
        return [RewardStructure(reward.name, items, "reward", None, None, reward.span)]
    earned = {r.name: _items(wh, reward.condition, reward.value, {reward.param: r.name}, bool_names, reward.span)
              for r in wh.robots}
    out = []
    for r in wh.robots:
        items = tuple(i for e in earned.values() for i in e) if reward.scope == "global" else earned[r.name]
        out.append(RewardStructure(f"{reward.name}_{r.name}", items, "reward", None, r.name, reward.span))
    out.append(RewardStructure(reward.name, tuple(i for e in earned.values() for i in e), "reward", None, None, reward.span))
    return out


def _items(wh: Warehouse, cond: Expr, value: Expr | None, bindings: dict[str, str], bool_names: set[str],
           span: Span | None) -> tuple[RewardItem, ...]:
    """Reward items for "``cond`` holds, earn ``value``" (``value`` None: ``cond`` is the cost itself,
    a condition worth 1 or a number). A condition about the step's actions becomes transition items
    ``[r1_a] guard : value`` (joint labels when several robots' actions matter), evaluated in the
    state where the step starts; any other condition a state item."""
    e = expand_predicates(cond, wh, bindings, step=True)
    if value is None:
        value, e = (Lit(1), e) if is_boolean(e, bool_names) else (e, TRUE)
    else:
        value = expand_predicates(value, wh, bindings)
    if does_atoms(value):
        raise SpecError(Diagnostic("an amount cannot depend on the actions of a step", span,
                                   hint="put the action test in the condition: `reward name = cond : value`"))
    atoms = does_atoms(e)
    if not atoms:
        return (RewardItem(e, value),)
    if free_names(e) & {swap_var(a, b) for a, b in robot_pairs(wh)}:
        raise SpecError(_mix_diag(span))
    robots = list(dict.fromkeys(r for r, _ in atoms))
    items = []
    for combo in _combos(wh, robots):
        guard = assume_actions(e, dict(zip(robots, combo)))
        if guard != FALSE:
            items.append(RewardItem(guard, value, tuple(action_label(r, a) for r, a in zip(robots, combo))))
    return tuple(items)


def _mix_diag(span: Span | None) -> Diagnostic:
    return Diagnostic("a cost or reward condition cannot mix the actions of a step (`wall_bump`, `shelf_bump`, "
                      "`delivered`, `does`) with `swap`/`collision`, which describe the step that led into a state",
                      span, hint="split it into two costs, one about actions and one about collisions")


__all__ = ["WarehouseParts", "lower_warehouse", "expand_predicates"]
