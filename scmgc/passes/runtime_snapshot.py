"""Runtime models: instantiate a game from a snapshot of the running system (the paper's
"modeling at runtime"), and bound its properties to the next k steps ("verification at runtime").

A snapshot is JSON, either the model's own form::

    {"robots": {"r1": {"x": 4, "y": 10, "load": 0, "heading": "up"}, ...},
     "variables": {"any_model_variable": 3}}

or, as is, what the warehouse env's ``snapshot()`` writes (docs/environment-warehouse.md)::

    {"step": 12, "robots": {"r1": {"x": 4, "y": 10, "heading": "up", "carrying": 3}, ...},
     "shelves": [[1, 1], ...], "requests": [3, 7]}

Robot attributes map to the warehouse lowering's variables (``r1_x``, ``r1_y``, ``r1_load``,
``r1_dir``; ``carrying`` gives ``r1_load``: 0 for null, else 1); ``variables`` sets any variable
by name. What the model drops is ignored: ``step``, ``shelves``, ``requests``, which shelf a robot
carries, and ``heading`` where the model has no ``r_dir`` (absolute kinematics). Variables the
snapshot does not mention keep their initial values; in a model whose initial states are a
predicate (robots starting at random), a snapshot that fixes every robot replaces the predicate,
the swap monitors starting false. Neither function is a registered pass: both take an argument.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from scmgc.diagnostics import DiagnosticBag, SpecError, brief, did_you_mean
from scmgc.ir.expr import Expr, Lit, transform
from scmgc.ir.game import BoolType, Game, IntType, Variable
from scmgc.ir.props import CumulativeReward, Eventually, Globally, Until

HEADINGS = {"up": 0, "down": 1, "left": 2, "right": 3}
ROBOT_ATTRIBUTES = {"x": "{robot}_x", "y": "{robot}_y", "load": "{robot}_load", "heading": "{robot}_dir",
                    "carrying": "{robot}_load"}
#: Keys of a warehouse env snapshot that no model keeps.
ENV_ONLY_KEYS = ("step", "shelves", "requests")


#: A snapshot file larger than this is refused unread (a warehouse's snapshot is a few KB).
MAX_SNAPSHOT_BYTES = 1_000_000


class Assignment(dict):
    """``{variable: value}`` from a snapshot; ``optional`` names the variables a model may lack
    (a heading under absolute kinematics), which are then dropped rather than errors; ``sources``
    names the snapshot key each variable came from (``robots.r1.x``), for messages; ``carried``
    each robot's ``carrying`` shelf index (checked against the spec's shelves where it is known);
    ``where`` the file (or None), which every message names."""

    optional: frozenset[str] = frozenset()
    sources: dict[str, str] = {}
    carried: dict[str, int] = {}
    where: str | None = None


def load_snapshot(path: Path) -> Assignment:
    """The variable assignment a snapshot file describes."""
    try:
        size = Path(path).stat().st_size
        if size > MAX_SNAPSHOT_BYTES:
            raise SpecError(f"{path}: snapshot is {size:,} bytes; scmgc reads snapshots of at most "
                            f"{MAX_SNAPSHOT_BYTES:,} bytes")
        data = json.loads(Path(path).read_text(encoding="utf-8"), object_pairs_hook=_no_duplicate_keys)
    except OSError as err:
        raise SpecError(f"cannot read snapshot `{path}`: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise SpecError(f"{path}: snapshot is not UTF-8 text (byte {err.start})") from None
    except RecursionError:
        raise SpecError(f"{path}: snapshot nests too deep to be a snapshot") from None
    except json.JSONDecodeError as err:
        raise SpecError(f"{path}:{err.lineno}:{err.colno}: snapshot is not valid JSON: {err.msg}") from None
    except _DuplicateKey as err:
        raise SpecError(f"{path}: snapshot gives the key {brief(err.args[0])} twice in one object",
                        hint="a later value would silently replace the earlier one") from None
    return snapshot_assignment(data, str(path))


class _DuplicateKey(ValueError):
    pass


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set[str] = set()
        raise _DuplicateKey(next(k for k, _ in pairs if k in seen or seen.add(k)))
    return out


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _env_only_errors(data: dict, bag: DiagnosticBag, prefix: str) -> None:
    """The keys the model drops are still typed (a warehouse env snapshot's own shapes)."""
    if "step" in data and not (_is_int(data["step"]) and data["step"] >= 0):
        bag.error(f"{prefix}`step` must be a non-negative integer, not {brief(data['step'])}")
    if "shelves" in data and not (isinstance(data["shelves"], list) and all(
            isinstance(c, list) and len(c) == 2 and all(_is_int(v) for v in c) for c in data["shelves"])):
        bag.error(f"{prefix}`shelves` must list [x, y] cells of integers, not {brief(data['shelves'])}")
    if "requests" in data and not (isinstance(data["requests"], list)
                                   and all(_is_int(r) and r >= 0 for r in data["requests"])):
        bag.error(f"{prefix}`requests` must list shelf indices (non-negative integers), not {brief(data['requests'])}")


def snapshot_assignment(data: Any, where: str | None = None) -> Assignment:
    """``{"robots": ..., "variables": ...}`` (or an env snapshot) → ``{variable: value}``. Every
    mistake of its shape is reported at once, each naming its key (``robots.r1.carrying``); the
    values are checked against a model by :func:`complete_assignment`.

    >>> snapshot_assignment({"robots": {"r1": {"x": 2, "heading": "left"}}, "variables": {"t": 1}})
    {'r1_x': 2, 'r1_dir': 2, 't': 1}
    >>> snapshot_assignment({"step": 4, "robots": {"r1": {"x": 2, "y": 0, "heading": "up", "carrying": 7}},
    ...                      "shelves": [[2, 0]], "requests": [0]})
    {'r1_x': 2, 'r1_y': 0, 'r1_dir': 0, 'r1_load': 1}
    """
    prefix = f"{where}: " if where else ""
    if not isinstance(data, dict) or set(data) - {"robots", "variables", *ENV_ONLY_KEYS}:
        raise SpecError(f'{prefix}a snapshot is an object with keys "robots" and/or "variables" '
                        f'(or a warehouse env snapshot: "step", "robots", "shelves", "requests")')
    bag = DiagnosticBag()
    out = Assignment()
    optional: set[str] = set()
    keys: dict[str, str] = {}
    carried: dict[str, int] = {}
    robots = data.get("robots") or {}
    if not isinstance(robots, dict):
        bag.error(f"{prefix}`robots` must map robot names to their attributes, not {brief(robots)}")
        robots = {}
    for robot, attrs in robots.items():
        if not isinstance(attrs, dict):
            bag.error(f"{prefix}`robots.{robot[:40]}` must map attributes (x, y, load, heading, carrying) to values, "
                      f"not {brief(attrs)}")
            continue
        for attr, value in attrs.items():
            key = f"robots.{robot[:40]}.{attr[:40]}"
            if attr not in ROBOT_ATTRIBUTES:
                bag.error(f"{prefix}robot `{robot[:40]}` has no attribute `{attr[:40]}`",
                          hint=did_you_mean(attr, ROBOT_ATTRIBUTES) or "attributes: x, y, load, heading, carrying")
                continue
            if attr == "heading":
                if not isinstance(value, str) or value not in HEADINGS:
                    shown = f"`{value[:40]}`" if isinstance(value, str) else brief(value)
                    bag.error(f"{prefix}unknown heading {shown} of robot `{robot[:40]}` (`{key}`)",
                              hint="one of up, down, left, right")
                    continue
                value = HEADINGS[value]
                optional.add(ROBOT_ATTRIBUTES[attr].format(robot=robot))
            if attr == "carrying":
                if value is not None and not (_is_int(value) and value >= 0):
                    bag.error(f"{prefix}`{key}` is null or the index of the carried shelf (an integer >= 0), "
                              f"not {brief(value)}")
                    continue
                if value is not None:
                    carried[robot] = value
                if "load" in attrs:
                    continue  # an explicit load says more than whether a shelf is carried
                value = int(value is not None)
            name = ROBOT_ATTRIBUTES[attr].format(robot=robot)
            out[name], keys[name] = value, key
    variables = data.get("variables") or {}
    if not isinstance(variables, dict):
        bag.error(f"{prefix}`variables` must map model variable names to values, not {brief(variables)}")
        variables = {}
    out.update(variables)
    keys.update({name: f"variables.{name[:40]}" for name in variables})
    _env_only_errors(data, bag, prefix)
    bag.raise_if_errors()
    out.optional = frozenset(optional)
    out.sources = keys
    out.carried = carried
    out.where = where
    return out


def instantiate(game: Game, assignment: dict[str, int | bool]) -> Game:
    """``game`` started in the snapshot's state: each named variable's ``init`` replaced (an
    ``init`` predicate replaced too, when the snapshot fixes every variable but swap monitors)."""
    assignment = complete_assignment(game, assignment)

    def set_init(v: Variable) -> Variable:
        if v.name not in assignment:
            return v
        value = assignment[v.name]
        return replace(v, init=Lit(bool(value) if isinstance(v.type, BoolType) else int(value)))

    return replace(
        game,
        init=None,
        globals=tuple(set_init(v) for v in game.globals),
        modules=tuple(replace(m, variables=tuple(set_init(v) for v in m.variables)) for m in game.modules),
    )


def complete_assignment(game: Game, assignment: dict[str, int | bool]) -> dict[str, int | bool]:
    """``assignment`` checked against ``game``'s variables: optional names the game lacks
    dropped; for a game with an ``init`` predicate, swap monitors default to false and every
    other variable must be given."""
    optional = getattr(assignment, "optional", frozenset())
    keys = getattr(assignment, "sources", {})
    where = getattr(assignment, "where", None)
    prefix = f"{where}: " if where else ""
    variables = game.all_variables()
    by_name = {v.name: v for v in variables}
    ranges = _ranges(game)
    bag = DiagnosticBag()
    out: dict[str, int | bool] = {}
    for name, value in assignment.items():
        key = keys.get(name, name)
        var = by_name.get(name)
        if var is None:
            if name not in optional:
                bag.error(f"{prefix}snapshot sets `{key}`, but `{name[:40]}` is not a variable of the model",
                          hint=did_you_mean(name, by_name))
        elif isinstance(var.type, BoolType):
            if value not in (True, False) or not isinstance(value, (bool, int)):
                bag.error(f"{prefix}snapshot key `{key}`: `{name}` is a boolean variable, not {brief(value)}",
                          hint="give true or false")
            else:
                out[name] = bool(value)
        elif isinstance(value, bool) or not isinstance(value, int):
            lo, hi = ranges.get(name, ("?", "?"))
            bag.error(f"{prefix}snapshot key `{key}`: `{name}` is an integer variable in [{lo}..{hi}], not {brief(value)}",
                      hint="give an integer (a robot's load is a count of shelves)" if name.endswith("_load") else None)
        elif name in ranges and not ranges[name][0] <= value <= ranges[name][1]:
            lo, hi = ranges[name]
            bag.error(f"{prefix}snapshot key `{key}`: {brief(value)} is outside the range [{lo}..{hi}] of `{name}`")
        else:
            out[name] = value
    bag.raise_if_errors()
    if game.init is not None:
        for v in variables:
            if v.name not in out and v.name.startswith("swap_") and isinstance(v.type, BoolType):
                out[v.name] = False
        missing = [v.name for v in variables if v.name not in out]
        if missing:
            raise SpecError(f"{prefix}the model's initial states are an `init` predicate; a snapshot must then give every "
                            f"variable, but it leaves out {', '.join(missing)}",
                            hint="give every robot's x, y, load (and heading), e.g. a warehouse env's snapshot()")
    return out


def _ranges(game: Game) -> dict[str, tuple[int, int]]:
    """Each integer variable's range, where its bounds evaluate (constants all defined)."""
    from scmgc.verify.compile import ExprCompiler, constant_values

    try:
        evaluate = ExprCompiler({}, constant_values(game)).evaluate
    except SpecError:
        return {}
    out = {}
    for v in game.all_variables():
        if isinstance(v.type, IntType):
            try:
                out[v.name] = (int(evaluate(v.type.lo)), int(evaluate(v.type.hi)))
            except (SpecError, TypeError, ValueError):
                continue
    return out


def robot_cell_errors(warehouse, assignment: Assignment) -> list:
    """The snapshot against the spec's warehouse: a diagnostic for every robot the spec lacks,
    every robot standing on a wall cell, and every ``carrying`` index past the spec's shelves."""
    keys = getattr(assignment, "sources", {})
    where = getattr(assignment, "where", None)
    prefix = f"{where}: " if where else ""
    names = [r.name for r in warehouse.robots]
    bag = DiagnosticBag()
    for robot in dict.fromkeys(k.split(".")[1] for k in keys.values() if k.startswith("robots.")):
        if robot not in names:
            bag.error(f"{prefix}snapshot key `robots.{robot}`: `{robot}` is not a robot of the spec "
                      f"(robots: {', '.join(names)})", hint=did_you_mean(robot, names))
    for robot in warehouse.robots:
        x, y = assignment.get(f"{robot.name}_x"), assignment.get(f"{robot.name}_y")
        if isinstance(x, int) and isinstance(y, int) and (x, y) in warehouse.layout.walls:
            bag.error(f"{prefix}snapshot keys `{keys.get(robot.name + '_x', robot.name + '_x')}`, "
                      f"`{keys.get(robot.name + '_y', robot.name + '_y')}`: robot `{robot.name}` stands on the wall "
                      f"cell ({x}, {y})", hint="a robot stands on a corridor, shelf or goal cell")
    shelves = len(warehouse.layout.shelves)
    for robot, index in getattr(assignment, "carried", {}).items():
        if robot in names and index >= shelves:
            bag.error(f"{prefix}snapshot key `robots.{robot}.carrying`: shelf {index} does not exist; the layout "
                      f"has {shelves} shelves", hint=f"null or a shelf index in 0..{shelves - 1}" if shelves
                      else "null: the layout has no shelf")
    return bag.errors


def bound_horizon(game: Game, horizon: int) -> Game:
    """Every unbounded ``F``, ``G``, ``U`` and ``C`` in the properties bounded by ``horizon`` steps:
    what can happen in the next k steps from the snapshot."""
    if horizon < 0:
        raise SpecError(f"--horizon must be a non-negative number of steps, not {horizon}")
    k = Lit(horizon)

    def bound(node: Expr) -> Expr | None:
        if isinstance(node, (Eventually, Globally, Until, CumulativeReward)) and node.bound is None:
            return replace(node, bound=k)
        return None

    props = tuple(replace(p, formula=transform(p.formula, bound)) for p in game.properties)
    return replace(game, properties=props)


def at_runtime(game: Game, snapshot: Path | None, horizon: int | None, warehouse=None) -> Game:
    """The runtime model the CLI checks for ``--init SNAPSHOT --horizon k`` (``warehouse``: the
    spec's warehouse layer, whose walls no robot of the snapshot may stand on)."""
    if snapshot is not None:
        assignment = load_snapshot(snapshot)
        walls = robot_cell_errors(warehouse, assignment) if warehouse is not None else []
        if warehouse is not None:  # a robot the spec lacks is reported once, not again per attribute
            robots = {r.name for r in warehouse.robots}
            for name in [n for n, key in assignment.sources.items()
                         if key.startswith("robots.") and key.split(".")[1] not in robots]:
                assignment.pop(name, None)
        try:  # every mistake of the snapshot at once: the wall cells with the variables' checks
            game = instantiate(game, assignment)
        except SpecError as err:
            raise SpecError(walls + list(err.diagnostics)) from None
        if walls:
            raise SpecError(walls)
    if horizon is not None:
        game = bound_horizon(game, horizon)
    return game

