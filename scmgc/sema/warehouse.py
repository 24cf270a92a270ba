"""Building the warehouse domain model (:class:`scmgc.warehouse.model.Warehouse`) from the
warehouse declarations of a spec: layout and zones, robots, kinematics, players, shelves and
requests, costs, rewards, forbid rules and the abstraction; every problem is reported."""

from __future__ import annotations

from dataclasses import dataclass

from scmgc.diagnostics import DiagnosticBag, Span, SpecError, did_you_mean, spec_value, warn
from scmgc.ir.expr import FALSE, Call, Expr, Ref
from scmgc.sema.evaluate import Value, evaluate
from scmgc.sema.types import Checker, Where
from scmgc.syntax import ast as A
from scmgc.syntax.quantifiers import bind_robot, expand_quantifiers
from scmgc.warehouse import layout as L
from scmgc.warehouse.model import (
    ACTIONS, BUILTIN_PREDICATES, DROPPABLE, KEEPABLE, Abstraction, Coord, CostSpec, Forbid, Layout, Requests,
    RewardSpec, Robot, Warehouse,
)
from scmgc.warehouse.reachability import layout_warnings

HEADINGS = ("up", "down", "left", "right")
REWARD_SCOPES = ("individual", "global", "two_stage")
PARAMETRIC_ARGS = ("shelf_columns", "column_height", "shelf_rows")
#: Far beyond any model that can be explored; it keeps a typo from allocating a huge grid.
MAX_CELLS = 250_000


@dataclass
class _Ctx:
    checker: Checker
    values: dict[str, Value]
    bag: DiagnosticBag

    def const_int(self, e: Expr, what: str, least: int | None = None) -> int | None:
        try:
            v = evaluate(e, self.values)
        except SpecError as err:
            self.bag.error(f"the {what} must be a constant integer: {err.diagnostics[0].message}",
                           err.diagnostics[0].span or getattr(e, "span", None), code="not-constant")
            return None
        if not isinstance(v, int) or isinstance(v, bool):
            self.bag.error(f"the {what} must be an integer, not {spec_value(v)}", getattr(e, "span", None), code="type")
            return None
        if least is not None and v < least:
            self.bag.error(f"the {what} must be at least {least}, not {v}", getattr(e, "span", None), code="range")
            return None
        return v

    def const_number(self, e: Expr, what: str) -> float | None:
        try:
            v = evaluate(e, self.values)
        except SpecError as err:
            self.bag.error(f"the {what} must be a constant number: {err.diagnostics[0].message}",
                           err.diagnostics[0].span or getattr(e, "span", None), code="not-constant")
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.bag.error(f"the {what} must be a number, not {spec_value(v)}", getattr(e, "span", None), code="type")
            return None
        return float(v)


def has_warehouse(spec: A.Spec) -> bool:
    return bool(spec.of_type(A.LayoutGrid, A.LayoutParametric, A.RobotDecl))


def default_players(spec: A.Spec) -> list[str]:
    """Player names of the warehouse layer: the declared coalitions, else one per robot."""
    decls = spec.of_type(A.PlayerDecl)
    if decls:
        return [d.name for d in decls]
    return [r.name for r in spec.of_type(A.RobotDecl)]


def build_warehouse(spec: A.Spec, checker: Checker, values: dict[str, Value], bag: DiagnosticBag) -> Warehouse | None:
    ctx = _Ctx(checker, values, bag)
    layouts = spec.of_type(A.LayoutGrid, A.LayoutParametric)
    if not layouts:
        robots = spec.of_type(A.RobotDecl)
        bag.error("robots need a layout, but the spec declares none", robots[0].span if robots else spec.span,
                  hint='add `layout NAME = """ ... """` or `layout NAME = parametric(...)`', code="layout")
        return None
    for extra in layouts[1:]:
        bag.error("a spec has one layout, but this is a second one", extra.span,
                  hint=f"the first layout is at {layouts[0].span}", code="duplicate")
    zones = _zones(spec, ctx)
    layout = _layout(layouts[0], ctx)
    if layout is None:
        return None
    zones = _checked_zones(zones, layout, bag)
    try:
        layout = _with_zones(layouts[0], layout, zones, ctx)
    except SpecError as err:
        bag.extend(err.diagnostics)
        return None
    kinematics = _kinematics(spec, bag)
    robots = _robots(spec, layout, ctx)
    names = [r.name for r in robots]
    for diagnostic in layout_warnings(layout, tuple(robots)):
        warn(diagnostic)
    return Warehouse(
        layout=layout, robots=tuple(robots), kinematics=kinematics,
        players=_players(spec, names, bag), requests=_requests(spec, layout, ctx),
        costs=tuple(_costs(spec, ctx)), rewards=tuple(_rewards(spec, ctx)),
        forbids=tuple(_forbids(spec, names, kinematics, ctx)), abstraction=_abstraction(spec, kinematics, bag),
    )


# --- layout -------------------------------------------------------------------------------------------


def _zones(spec: A.Spec, ctx: _Ctx) -> dict[str, tuple[list[Coord], Span | None]]:
    out: dict[str, tuple[list[Coord], Span | None]] = {}
    for z in spec.of_type(A.ZoneDecl):
        cells: list[Coord] = []
        for part in z.parts:
            a = _cell(part.start, ctx)
            b = _cell(part.end, ctx) if part.end is not None else a
            if a is None or b is None:
                continue
            if (abs(a[0] - b[0]) + 1) * (abs(a[1] - b[1]) + 1) > MAX_CELLS:
                ctx.bag.error(f"zone `{z.name}` spans more than {MAX_CELLS} cells", part.span or z.span, code="zone")
                continue
            for x in range(min(a[0], b[0]), max(a[0], b[0]) + 1):
                for y in range(min(a[1], b[1]), max(a[1], b[1]) + 1):
                    if (x, y) not in cells:
                        cells.append((x, y))
        if z.name in out:
            ctx.bag.error(f"duplicate zone `{z.name}`", z.span, code="duplicate")
        elif z.name in L.BUILTIN_ZONES:
            ctx.bag.error(f"zone `{z.name}` is built in", z.span,
                          hint=f"pick another name; {', '.join(L.BUILTIN_ZONES)} are predefined", code="duplicate")
        else:
            out[z.name] = (cells, z.span)
    return out


def _cell(c: A.Cell, ctx: _Ctx) -> Coord | None:
    x = ctx.const_int(c.x, "x coordinate of a cell")
    y = ctx.const_int(c.y, "y coordinate of a cell")
    return None if x is None or y is None else (x, y)


def _layout(decl: A.LayoutGrid | A.LayoutParametric, ctx: _Ctx) -> Layout | None:
    try:
        if isinstance(decl, A.LayoutGrid):
            return L.parse_grid(decl.text, decl.text_span)
        args: dict[str, int] = {}
        for name, expr in decl.args:
            if name not in PARAMETRIC_ARGS:
                ctx.bag.error(f"`parametric` has no argument `{name}`", getattr(expr, "span", None) or decl.span,
                              hint=did_you_mean(name, PARAMETRIC_ARGS) or f"arguments: {', '.join(PARAMETRIC_ARGS)}",
                              code="layout")
                continue
            if name in args:
                ctx.bag.error(f"`{name}` is given twice", getattr(expr, "span", None), code="duplicate")
            value = ctx.const_int(expr, f"layout's `{name}`", least=1)
            if value is not None:
                args[name] = value
        missing = [a for a in PARAMETRIC_ARGS if a not in args]
        if not missing:
            cells = (3 * args["shelf_columns"] + 1) * ((args["column_height"] + 1) * args["shelf_rows"] + 2)
            if cells > MAX_CELLS:
                ctx.bag.error(f"the layout would have {cells} cells; scmgc accepts at most {MAX_CELLS}", decl.span,
                              hint="rware's largest registered layout has 650 cells", code="layout")
                return None
        if missing:
            if not ctx.bag.errors:
                ctx.bag.error(f"`parametric` needs {', '.join(f'`{m}`' for m in missing)}", decl.span,
                              hint="e.g. rware-tiny: `parametric(shelf_columns=3, column_height=8, shelf_rows=1)`",
                              code="layout")
            return None
        return L.parametric(args["shelf_columns"], args["column_height"], args["shelf_rows"], span=decl.span)
    except SpecError as err:
        ctx.bag.extend(err.diagnostics)
        return None


def _checked_zones(zones: dict[str, tuple[list[Coord], Span | None]], layout: Layout,
                   bag: DiagnosticBag) -> dict[str, list[Coord]]:
    """The zones' cells, each bad zone reported once per kind of mistake (not once per cell)."""
    out: dict[str, list[Coord]] = {}
    for name, (cells, span) in zones.items():
        outside = [c for c in cells if not L.in_grid(layout, c)]
        walls = [c for c in cells if L.in_grid(layout, c) and c in layout.walls]
        if outside:
            bag.error(f"zone `{name}`: {_some_cells(outside, 'lies', 'lie')} outside the "
                      f"{layout.width}x{layout.height} grid", span,
                      hint=f"x ranges over 0..{layout.width - 1}, y over 0..{layout.height - 1}", code="zone")
        if walls:
            bag.error(f"zone `{name}`: {_some_cells(walls, 'is a wall', 'are walls')}", span, code="zone")
        good = [c for c in cells if c not in outside and c not in walls]
        if good:
            out[name] = good
    return out


def _some_cells(cells: list[Coord], one: str, many: str) -> str:
    """``cell (5, 2) lies`` / ``3 cells, (5, 2), (6, 2), (7, 2), lie`` / ``12 cells, (5, 2) ... (9, 4), lie``.

    >>> _some_cells([(5, 2), (6, 2)], "lies", "lie")
    '2 cells, (5, 2), (6, 2), lie'
    >>> _some_cells([(x, 0) for x in range(5, 12)], "is a wall", "are walls")
    '7 cells, (5, 0), (6, 0) ... (11, 0), are walls'
    """
    if len(cells) == 1:
        return f"cell {cells[0]} {one}"
    shown = ", ".join(map(str, cells)) if len(cells) <= 3 else f"{cells[0]}, {cells[1]} ... {cells[-1]}"
    return f"{len(cells)} cells, {shown}, {many}"


def _with_zones(decl, layout: Layout, zones: dict[str, list[Coord]], ctx: _Ctx) -> Layout:
    if not zones:
        return layout
    if isinstance(decl, A.LayoutGrid):
        return L.parse_grid(decl.text, decl.text_span, zones)
    args = {name: ctx.const_int(e, name) for name, e in decl.args}
    return L.parametric(args["shelf_columns"], args["column_height"], args["shelf_rows"], zones, decl.span)


# --- robots, kinematics, players -------------------------------------------------------------------------


def _kinematics(spec: A.Spec, bag: DiagnosticBag) -> str:
    decls = spec.of_type(A.KinematicsDecl)
    for extra in decls[1:]:
        bag.error("kinematics is declared twice", extra.span, code="duplicate")
    if not decls:
        return "absolute"
    name = decls[0].name
    if name not in ACTIONS:
        bag.error(f"unknown kinematics `{name}`", decls[0].span,
                  hint=did_you_mean(name, ACTIONS) or "`absolute` (up/down/left/right/load/unload, the paper) or "
                  "`heading` (noop/forward/left/right/toggle_load, rware)", code="kinematics")
        return "absolute"
    return name


def _robots(spec: A.Spec, layout: Layout, ctx: _Ctx) -> list[Robot]:
    robots: list[Robot] = []
    starts: dict[Coord, str] = {}
    for r in spec.of_type(A.RobotDecl):
        start: Coord | str = "random"
        if isinstance(r.start, A.Cell):
            cell = _cell(r.start, ctx)
            if cell is not None:
                start = cell
                span = r.start.span or r.span
                if not L.in_grid(layout, cell):
                    ctx.bag.error(f"robot `{r.name}` starts at {cell}, outside the {layout.width}x{layout.height} grid",
                                  span, hint=f"x ranges over 0..{layout.width - 1}, y over 0..{layout.height - 1}",
                                  code="robot-start")
                elif cell in layout.walls:
                    ctx.bag.error(f"robot `{r.name}` starts at {cell}, which is a wall", span, code="robot-start")
                elif cell in starts:
                    ctx.bag.error(f"robots `{starts[cell]}` and `{r.name}` both start at {cell}", span,
                                  hint="two robots cannot share a cell", code="robot-start")
                else:
                    starts[cell] = r.name
        elif isinstance(r.start, str):
            if r.start != "random" and layout.zone(r.start) is None:
                zones = [n for n, _ in layout.zones]
                ctx.bag.error(f"robot `{r.name}` starts in unknown zone `{r.start}`", r.span,
                              hint=did_you_mean(r.start, zones + ["random"]) or "give a cell `(x, y)`, a zone or `random`",
                              code="unknown-zone")
            start = r.start
        if r.facing is not None and r.facing not in HEADINGS:
            ctx.bag.error(f"robot `{r.name}` faces `{r.facing}`, which is not a heading", r.span,
                          hint=did_you_mean(r.facing, HEADINGS) or "headings: up, down, left, right", code="heading")
        capacity = 1 if r.capacity is None else ctx.const_int(r.capacity, f"capacity of robot `{r.name}`", least=1) or 1
        robots.append(Robot(r.name, start, r.facing if r.facing in HEADINGS else None, capacity, span=r.span))
    if not robots:
        ctx.bag.error("the warehouse has a layout but no robots", spec.span, hint="declare `robot r1 at (0, 0)`",
                      code="robot")
    return robots


def _players(spec: A.Spec, robots: list[str], bag: DiagnosticBag) -> tuple[tuple[str, tuple[str, ...]], ...]:
    decls = spec.of_type(A.PlayerDecl)
    if not decls:
        return tuple((r, (r,)) for r in robots)
    owner: dict[str, str] = {}
    for d in decls:
        if len(d.robots) > 1:
            bag.error(f"player `{d.name}` controls {len(d.robots)} robots; in a concurrent game each player picks "
                      "one action per step", d.span,
                      hint="give each robot its own player and form the coalition in the property, e.g. `<<p1, p2>>`",
                      code="player")
        for r in d.robots:
            if r not in robots:
                bag.error(f"player `{d.name}` lists unknown robot `{r}`", d.span,
                          hint=did_you_mean(r, robots) or "declare the robot with `robot`", code="unknown-robot")
            elif r in owner:
                bag.error(f"robot `{r}` belongs to both player `{owner[r]}` and player `{d.name}`", d.span,
                          hint="every robot belongs to exactly one player", code="player")
            else:
                owner[r] = d.name
    for r in robots:
        if r not in owner:
            bag.error(f"robot `{r}` belongs to no player", decls[0].span,
                      hint=f"add it to a coalition, e.g. `player p_{r} = {r}`", code="player")
    return tuple((d.name, d.robots) for d in decls)


def _requests(spec: A.Spec, layout: Layout, ctx: _Ctx) -> Requests | None:
    shelves_decls = spec.of_type(A.ShelvesDecl)
    requests_decls = spec.of_type(A.RequestsDecl)
    shelves = None
    if shelves_decls:
        shelves = ctx.const_int(shelves_decls[0].count, "number of shelves", least=1)
        if shelves is not None and shelves > len(layout.shelves):
            ctx.bag.error(f"{shelves} shelves do not fit: the layout has {len(layout.shelves)} shelf cells",
                          shelves_decls[0].span, code="range")
    if not requests_decls:
        return None
    decl = requests_decls[0]
    size = ctx.const_int(decl.size, "request queue size", least=1)
    if decl.replacement is not None and decl.replacement != "uniform":
        ctx.bag.error(f"unknown request replacement `{decl.replacement}`", decl.span,
                      hint="requests are replaced `uniform`ly at random, as in rware", code="requests")
    available = shelves if shelves is not None else len(layout.shelves)
    if size is not None and size > available:
        ctx.bag.error(f"{size} requests at once, but only {available} shelves exist", decl.span,
                      hint="the request queue holds distinct shelves", code="range")
    return Requests(size or 1, "uniform", shelves)


# --- costs, rewards, forbids, abstraction ------------------------------------------------------------------


def _costs(spec: A.Spec, ctx: _Ctx) -> list[CostSpec]:
    out: list[CostSpec] = []
    for c in spec.of_type(A.CostDecl):
        param = c.param
        if c.expr is None:
            pred = BUILTIN_PREDICATES.get(c.name)
            if pred is None:
                ctx.bag.error(f"cost `{c.name}` has no definition and is not a built-in event", c.span,
                              hint=did_you_mean(c.name, BUILTIN_PREDICATES) or
                              "write `cost NAME(r) = expr limit c`, or use a built-in: collision, shelf_bump, wall_bump",
                              code="cost")
                continue
            param = param or "r"
            args: tuple[Expr, ...] = (Ref(param),) + ((Ref("others"),) if len(pred.params) == 2 else ())
            expr: Expr = Call(c.name, args, span=c.span)
        else:
            expr = c.expr
        robots = frozenset({param}) if param else frozenset()
        where = Where(f"cost `{c.name}`", transition=True, robots=robots)
        t = ctx.checker.type_of(expr, where)
        if t not in ("bool", "int", "double", "error"):
            ctx.bag.error(f"cost `{c.name}` must be a condition or a number, but it is {t}", c.span, code="type")
        limit = ctx.const_number(c.limit, f"limit of cost `{c.name}`")
        if limit is not None and limit < 0:
            ctx.bag.error(f"the limit of cost `{c.name}` is negative ({limit:g})", getattr(c.limit, "span", None),
                          hint="a cost limit c^i_j bounds an expected cost, so it is at least 0", code="range")
        out.append(CostSpec(c.name, expr, limit if limit is not None else 0.0, param, span=c.span))
    return out


def _rewards(spec: A.Spec, ctx: _Ctx) -> list[RewardSpec]:
    discounts = spec.of_type(A.DiscountDecl)
    discount = 0.99
    if discounts:
        d = ctx.const_number(discounts[0].value, "discount")
        if d is not None and not 0 < d <= 1:
            ctx.bag.error(f"the discount must lie in (0, 1], not {d:g}", discounts[0].span, code="range")
        elif d is not None:
            discount = d
    out: list[RewardSpec] = []
    for r in spec.of_type(A.RewardDecl):
        robots = frozenset({r.param}) if r.param else frozenset()
        where = Where(f"reward `{r.name}`", transition=True, robots=robots)
        ctx.checker.expect(r.condition, "bool", where, r.span)
        ctx.checker.expect(r.value, "number", Where(f"value of reward `{r.name}`", robots=robots), r.span)
        scope = r.scope or "individual"
        if scope not in REWARD_SCOPES:
            ctx.bag.error(f"unknown reward scope `{scope}`", r.span,
                          hint=did_you_mean(scope, REWARD_SCOPES) or "individual, global or two_stage", code="reward")
            scope = "individual"
        out.append(RewardSpec(r.name, r.condition, r.value, scope, r.param, discount, span=r.span))  # type: ignore[arg-type]
    return out


def _forbids(spec: A.Spec, robots: list[str], kinematics: str, ctx: _Ctx) -> list[Forbid]:
    out = []
    for f in spec.of_type(A.ForbidDecl):
        if f.robot not in robots and not f.for_all:
            continue  # a generic module's forbid; checked with the generic layer
        who = f"robot `{f.robot}`" if not f.for_all else "a robot"
        if f.for_all and f.robot in robots:
            ctx.bag.error(f"`forbid all {f.robot}:` uses the robot's name `{f.robot}` as its variable", f.span,
                          hint=f"name the variable otherwise: `forbid all r: r.{f.action} when ...`", code="shadowing")
            continue
        if f.action not in ACTIONS[kinematics]:
            ctx.bag.error(f"{who} has no action `{f.action}` under {kinematics} kinematics", f.span,
                          hint=did_you_mean(f.action, ACTIONS[kinematics]) or f"actions: {', '.join(ACTIONS[kinematics])}",
                          code="unknown-action")
        bound = frozenset({f.robot}) if f.for_all else frozenset()
        ctx.checker.expect(f.when, "bool", Where("condition of a forbid rule", transition=True, does=True, robots=bound),
                           f.span)
        # a quantified rule is one rule per robot, and quantifiers are expanded here: every
        # consumer of the warehouse's forbid rules (lowering, envs, emitters) sees plain ones
        for robot in robots if f.for_all else [f.robot]:
            when = expand_quantifiers(bind_robot(f.when, f.robot, robot) if f.for_all else f.when, tuple(robots))
            if f.for_all and when == FALSE:
                continue  # forbids nothing (`any s < r1:` ranges over no robot): as if not written
            out.append(Forbid(robot, f.action, when, f.comment, span=f.span))
    return out


def _abstraction(spec: A.Spec, kinematics: str, bag: DiagnosticBag) -> Abstraction:
    """The model block, checked against what the warehouse lowering can keep and drop."""
    decls = spec.of_type(A.AbstractionDecl)
    if not decls:
        return Abstraction()
    for extra in decls[1:]:
        bag.error("the model block is given twice", extra.span, code="duplicate")
    d = decls[0]
    known = sorted(KEEPABLE | DROPPABLE)
    for part in d.keep + d.drop:
        if part not in known:
            bag.error(f"unknown model part `{part}`", d.span,
                      hint=did_you_mean(part, known) or f"parts: {', '.join(known)}", code="abstraction")
    for part in d.keep:
        if part in DROPPABLE:
            bag.error(f"the model cannot keep `{part}`", d.span,
                      hint=f"it keeps {', '.join(sorted(KEEPABLE))}; {', '.join(sorted(DROPPABLE))} become nondeterminism",
                      code="abstraction")
    needed = {"position", "load"} | ({"heading"} if kinematics == "heading" else set())
    for part in sorted(needed - set(d.keep)):
        bag.error(f"the model must keep `{part}`", d.span,
                  hint=f"under {kinematics} kinematics keep {', '.join(sorted(needed))}", code="abstraction")
    return Abstraction(frozenset(d.keep), frozenset(d.drop))
