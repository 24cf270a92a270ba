"""Semantic analysis: every check of a parsed spec, collected, then one :class:`CheckedSpec`.

The order matters only for what each step needs: constants first (with ``-D`` overrides; ranges,
cells and limits are evaluated with them), then renamed modules spelled out, then the symbol
table, formula types, the generic layer, the warehouse layer, labels, properties and forbid
rules. Nothing stops at the first problem; :class:`SpecError` carries all of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from scmgc.diagnostics import DiagnosticBag, Span, SpecError, did_you_mean, spec_value
from scmgc.ir.expr import Expr, Lit, Ref
from scmgc.ir.game import MODEL_TYPES, Constant
from scmgc.ir import props as P
from scmgc.sema import generic as G
from scmgc.sema.evaluate import Value, evaluate
from scmgc.sema.reserved import check_reserved_names
from scmgc.sema.train_blocks import TrainBlocks, check_train_blocks
from scmgc.sema.types import Checker, Scope, Symbol, Where
from scmgc.sema.warehouse import build_warehouse, default_players, has_warehouse
from scmgc.syntax import ast as A
from scmgc.warehouse.model import Warehouse


@dataclass(frozen=True)
class CheckedSpec:
    """A spec that passed every check: what lowering needs, resolved."""

    name: str
    file: str
    targets: tuple[str, ...]
    constants: tuple[Constant, ...]
    values: dict[str, Value]
    globals: tuple[A.VarDecl, ...] = ()
    modules: tuple[A.ModuleDecl, ...] = ()
    renamed_from: dict[str, str] = field(default_factory=dict)
    init: Expr | None = None
    players: tuple[A.PlayerBlock, ...] = ()
    formulas: tuple[A.FormulaDecl, ...] = ()
    labels: tuple[A.LabelDecl, ...] = ()
    rewards: tuple[A.RewardsBlock, ...] = ()
    properties: tuple[A.PropertyDecl, ...] = ()
    module_forbids: tuple[A.ForbidDecl, ...] = ()
    warehouse: Warehouse | None = None
    #: ``train`` blocks: the default one and each algorithm's (read them with ``train.settings(algo)``).
    train: TrainBlocks = TrainBlocks()


def check_spec(spec: A.Spec, defines: dict[str, str] | None = None) -> CheckedSpec:
    """Check ``spec``; raise :class:`SpecError` with every problem found."""
    bag = DiagnosticBag()
    if spec.name is None:
        bag.error("the spec has no `scmg NAME` header", Span(spec.file, 1, 1) if spec.span is None else spec.span,
                  hint="start the spec with `scmg my_warehouse`", code="header")
    targets = _targets(spec, bag)
    constants, values = _constants(spec, defines or {}, bag)
    modules, renamed_from = G.expand_renamings(spec, bag)
    scope = Scope(warehouse=has_warehouse(spec))
    _declare(spec, modules, scope, constants, bag)
    check_reserved_names(spec, modules, bag)
    checker = Checker(scope, bag)
    _formula_types(spec, checker, bag)

    globals_ = tuple(g.variable for g in spec.of_type(A.GlobalDecl))
    init_blocks = spec.of_type(A.InitDecl)
    for extra in init_blocks[1:]:
        bag.error("a second `init ... endinit` block", extra.span, code="duplicate")
    for v in globals_ + tuple(v for m in modules for v in m.variables):
        G.check_variable(v, checker, values, bag, bool(init_blocks))
    global_vars = {v.name: v for v in globals_}
    for m in modules:
        for c in m.commands:
            G.check_command(c, m, checker, values, bag, global_vars)
    if init_blocks:
        checker.expect(init_blocks[0].expr, "bool", Where("init block"), init_blocks[0].span)
    blocks = spec.of_type(A.PlayerBlock)
    G.check_players(blocks, modules, bag)
    actions = {a for m in modules for c in m.commands for a in c.actions}
    for block in spec.of_type(A.RewardsBlock):
        G.check_rewards_block(block, checker, actions, bag)

    warehouse = build_warehouse(spec, checker, values, bag) if scope.warehouse else None
    for label in spec.of_type(A.LabelDecl):
        checker.expect(label.expr, "bool", Where(f"label `{label.name}`", labels=True), label.span)
    _label_cycles(spec, bag)
    for prop in spec.of_type(A.PropertyDecl):
        _check_property(prop, checker, bag)
    _check_property_names(spec, bag)
    module_forbids = _module_forbids(spec, modules, scope, checker, bag)
    train = check_train_blocks(spec, bag)
    bag.raise_if_errors()
    return CheckedSpec(
        name=spec.name or "spec", file=spec.file, targets=targets, constants=tuple(constants), values=values,
        globals=globals_, modules=tuple(modules), renamed_from=renamed_from,
        init=init_blocks[0].expr if init_blocks else None, players=tuple(blocks),
        formulas=tuple(spec.of_type(A.FormulaDecl)), labels=tuple(spec.of_type(A.LabelDecl)),
        rewards=tuple(spec.of_type(A.RewardsBlock)), properties=tuple(spec.of_type(A.PropertyDecl)),
        module_forbids=tuple(module_forbids), warehouse=warehouse, train=train,
    )


def declared_targets(spec: A.Spec) -> tuple[str, ...]:
    """The model types the spec says it compiles for (``csg`` when it says nothing)."""
    bag = DiagnosticBag()
    out = _targets(spec, bag)
    bag.raise_if_errors()
    return out


# --- steps -------------------------------------------------------------------------------------------


def _targets(spec: A.Spec, bag: DiagnosticBag) -> tuple[str, ...]:
    decls = spec.of_type(A.TargetsDecl)
    for extra in decls[1:]:
        bag.error("`targets` is declared twice", extra.span, code="duplicate")
    if not decls:
        return ("csg",)
    out: list[str] = []
    for name in decls[0].names:
        if name not in MODEL_TYPES:
            bag.error(f"unknown model type `{name}`", decls[0].span,
                      hint=did_you_mean(name, MODEL_TYPES) or f"model types: {', '.join(MODEL_TYPES)}", code="targets")
        elif name in out:
            bag.error(f"model type `{name}` is listed twice", decls[0].span, code="duplicate")
        else:
            out.append(name)
    return tuple(out) or ("csg",)


def _parse_define(text: str, ctype: str | None) -> Value | None:
    t = text.strip()
    if ctype in (None, "bool") and t in ("true", "false"):
        return t == "true"
    if ctype in (None, "int"):
        try:
            return int(t)
        except ValueError:
            if ctype == "int":
                return None
    if ctype in (None, "double"):
        try:
            return float(t)
        except ValueError:
            return None
    return None


def _constants(spec: A.Spec, defines: dict[str, str], bag: DiagnosticBag) -> tuple[list[Constant], dict[str, Value]]:
    values: dict[str, Value] = {}
    out: list[Constant] = []
    decls = spec.of_type(A.ConstDecl)
    declared = {d.name for d in decls}
    for name in defines:
        if name not in declared:
            bag.error(f"`-D {name}=...` names no constant of the spec", None,
                      hint=did_you_mean(name, declared) or "only declared constants can be set with -D", code="define")
    seen: set[str] = set()
    for d in decls:
        if d.name in seen:
            continue  # reported as a duplicate with the symbol table
        seen.add(d.name)
        value: Value | None = None
        if d.name in defines:
            value = _parse_define(defines[d.name], d.type)
            if value is None:
                bag.error(f"`-D {d.name}={defines[d.name]}` is not a valid {d.type or 'value'}", d.span,
                          hint=f"`{d.name}` is declared {d.type or 'without a type'} here", code="define")
                continue
        elif d.value is not None:
            try:
                value = evaluate(d.value, values)
            except SpecError as err:
                diag = err.diagnostics[0]
                hint = None
                if diag.message.endswith("is not a constant here"):
                    name = diag.message.split("`")[1]
                    hint = did_you_mean(name, values) or "constants can only use constants declared above them"
                bag.error(f"the value of constant `{d.name}` is not constant: {diag.message}",
                          diag.span or d.span, hint=hint, code="not-constant")
                continue
        else:
            bag.error(f"constant `{d.name}` has no value", d.span,
                      hint=f"give it one here (`const {d.type or 'int'} {d.name} = ...`) or on the command line "
                      f"(`-D {d.name}=...`)", code="undefined-constant")
            continue
        ctype = d.type or ("bool" if isinstance(value, bool) else "int" if isinstance(value, int) else "double")
        if ctype == "int" and (isinstance(value, bool) or not isinstance(value, int)):
            bag.error(f"constant `{d.name}` is declared int, but its value is {spec_value(value)}", d.span, code="type")
            continue
        if ctype == "bool" and not isinstance(value, bool):
            bag.error(f"constant `{d.name}` is declared bool, but its value is {spec_value(value)}", d.span, code="type")
            continue
        if isinstance(value, float) and not math.isfinite(value):
            bag.error(f"constant `{d.name}` is not a finite number", d.span, code="range")
            continue
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 2**31 - 1:
            bag.error(f"constant `{d.name}` = {value} does not fit PRISM's 32-bit integers", d.span, code="range")
            continue
        if ctype == "double":
            if isinstance(value, bool):
                bag.error(f"constant `{d.name}` is declared double, but its value is {spec_value(value)}", d.span, code="type")
                continue
            value = float(value)
        values[d.name] = value
        out.append(Constant(d.name, ctype, Lit(value), span=d.span))  # type: ignore[arg-type]
    return out, values


def _declare(spec: A.Spec, modules: list[A.ModuleDecl], scope: Scope, constants: list[Constant],
             bag: DiagnosticBag) -> None:
    typed = {c.name: c.type for c in constants}
    if scope.warehouse:
        for name in warehouse_formulas(list(dict.fromkeys(r.name for r in spec.of_type(A.RobotDecl)))):
            scope.idents[name] = Symbol(name, "builtin", "bool")
        scope.labels["collision"] = Symbol("collision", "builtin", "bool")
    for d in spec.of_type(A.ConstDecl):
        scope.declare(scope.idents, Symbol(d.name, "const", typed.get(d.name, "error"), d.span), bag, "name")
    for g in spec.of_type(A.GlobalDecl):
        v = g.variable
        scope.declare(scope.idents, Symbol(v.name, "var", "bool" if v.type == "bool" else "int", v.span), bag, "name")
    for m in modules:
        for v in m.variables:
            scope.declare(scope.idents, Symbol(v.name, "var", "bool" if v.type == "bool" else "int", v.span, m.name),
                          bag, "name")
    for f in spec.of_type(A.FormulaDecl):
        scope.declare(scope.idents, Symbol(f.name, "formula", "error", f.span), bag, "name")
    for label in spec.of_type(A.LabelDecl):
        scope.declare(scope.labels, Symbol(label.name, "label", "bool", label.span), bag, "label")
    for r in spec.of_type(A.RobotDecl):
        scope.declare(scope.robots, Symbol(r.name, "robot", "robot", r.span), bag, "robot")
    for z in spec.of_type(A.ZoneDecl):
        scope.zones.setdefault(z.name, Symbol(z.name, "zone", "zone", z.span))
    players: dict[str, Span | None] = {}
    for p in spec.of_type(A.PlayerBlock, A.PlayerDecl):
        if p.name in players:
            bag.error(f"duplicate player `{p.name}`", p.span, hint="rename one of the players", code="duplicate")
        players[p.name] = p.span
    scope.players = [p.name for p in spec.of_type(A.PlayerBlock)]
    if scope.warehouse:
        scope.players = default_players(spec) + scope.players
    rewards: dict[str, Span | None] = {}
    for r in spec.of_type(A.RewardsBlock, A.CostDecl, A.RewardDecl):
        if r.name in rewards:
            bag.error(f"duplicate reward or cost `{r.name}`", r.span, hint="rename one of them", code="duplicate")
        rewards[r.name] = r.span
    scope.rewards = list(rewards)
    for r in spec.of_type(A.CostDecl, A.RewardDecl):
        if r.param is not None or isinstance(r, A.CostDecl) and r.expr is None:
            scope.rewards += [f"{r.name}_{robot}" for robot in scope.robots]


def warehouse_formulas(robots: list[str]) -> list[str]:
    """Formulas the warehouse lowering declares (:func:`scmgc.lower.warehouse._formulas`), usable
    by name in labels, properties and costs."""
    pairs = [(a, b) for i, a in enumerate(robots) for b in robots[i + 1:]]
    out = [f"{kind}_{a}_{b}" for a, b in pairs for kind in ("same_cell", "collision")]
    out += [f"{r}_{what}" for r in robots for what in ("collided", "carrying", "at_goal")]
    return out + ["collision"]


def _formula_types(spec: A.Spec, checker: Checker, bag: DiagnosticBag) -> None:
    """Type each formula once, in dependency order; a formula that uses itself is reported."""
    formulas = {f.name: f for f in spec.of_type(A.FormulaDecl)}
    state: dict[str, str] = {}  # name -> "visiting" | "done"

    def visit(name: str, chain: tuple[str, ...]) -> None:
        if state.get(name) == "done":
            return
        if state.get(name) == "visiting":
            bag.error(f"formula `{name}` is defined in terms of itself", formulas[name].span,
                      hint="the chain is " + " -> ".join(chain + (name,)), code="cycle")
            checker.formula_types[name] = "error"
            return
        state[name] = "visiting"
        f = formulas[name]
        for ref in A.name_refs(f.expr):
            if isinstance(ref, Ref) and ref.name in formulas:
                visit(ref.name, chain + (name,))
        if checker.formula_types.get(name) != "error":
            checker.formula_types[name] = checker.type_of(f.expr, Where(f"formula `{name}`"))
        state[name] = "done"

    for name in formulas:
        visit(name, ())


def _label_cycles(spec: A.Spec, bag: DiagnosticBag) -> None:
    labels = {label.name: label for label in spec.of_type(A.LabelDecl)}

    def refs(e: Expr) -> set[str]:
        return {n.name for n in A.name_refs(e) if n.name in labels}

    for name, label in labels.items():
        seen, todo = set(), list(refs(label.expr))
        while todo:
            nxt = todo.pop()
            if nxt == name:
                bag.error(f"label `{name}` is defined in terms of itself", label.span, code="cycle")
                break
            if nxt not in seen:
                seen.add(nxt)
                todo.extend(refs(labels[nxt].expr))


def _check_property(prop: A.PropertyDecl, checker: Checker, bag: DiagnosticBag) -> None:
    where = Where(f"property {prop.name or ''}".strip(), labels=True, operators=True)
    t = checker.type_of(prop.formula, where)
    if t == "error":
        return
    if t not in ("bool", "double", "int"):
        bag.error(f"a property must be a state formula, but this is {t}", prop.span, code="type")
        return
    query = isinstance(prop.formula, (P.ProbOp, P.RewardOp)) and prop.formula.bound is None
    if prop.expect is None:
        return
    if isinstance(prop.expect, bool):
        if t != "bool":
            bag.error(f"property {prop.name or ''} is a query, so `expect` must be a number, not "
                      f"{str(prop.expect).lower()}".replace("  ", " "), prop.span,
                      hint="queries (`=?`) compute a value; bounds (`>=0.9`) are true or false", code="expect")
    else:
        if t == "bool":
            bag.error(f"property {prop.name or ''} is true or false, so `expect` must be `true` or `false`"
                      .replace("  ", " "), prop.span,
                      hint="write `expect true`, or make the property a query with `=?`", code="expect")
        elif query and isinstance(prop.formula, P.ProbOp) and not 0 <= prop.expect <= 1:
            bag.error(f"property {prop.name or ''} is a probability, so `expect {prop.expect:g}` cannot hold"
                      .replace("  ", " "), prop.span, hint="probabilities lie in [0, 1]", code="expect")


def _check_property_names(spec: A.Spec, bag: DiagnosticBag) -> None:
    seen: dict[str, Span | None] = {}
    for prop in spec.of_type(A.PropertyDecl):
        if prop.name is None:
            continue
        if prop.name in seen:
            bag.error(f"duplicate property name `{prop.name}`", prop.span,
                      hint=f"the first is at {seen[prop.name]}", code="duplicate")
        seen[prop.name] = prop.span


def _module_forbids(spec: A.Spec, modules: list[A.ModuleDecl], scope: Scope, checker: Checker,
                    bag: DiagnosticBag) -> list[A.ForbidDecl]:
    by_name = {m.name: m for m in modules}
    out = []
    for f in spec.of_type(A.ForbidDecl):
        if f.robot in scope.robots or (f.for_all and scope.robots):
            continue  # the warehouse layer's
        if f.for_all:
            bag.error(f"`forbid all {f.robot}:` ranges over robots, but the spec declares none", f.span,
                      hint="quantified forbid rules belong to the warehouse layer: declare robots with `robot`, "
                      "or forbid one module's action (`forbid m.a when ...`)", code="quantifier")
            continue
        module = by_name.get(f.robot)
        if module is None:
            bag.error(f"forbid rule names unknown robot or module `{f.robot}`", f.span,
                      hint=did_you_mean(f.robot, list(scope.robots) + list(by_name))
                      or "forbid rules name a robot (`r1.up`) or a module and one of its actions", code="unknown-robot")
            continue
        actions = {a for c in module.commands for a in c.actions}
        if f.action not in actions:
            bag.error(f"module `{f.robot}` has no action `{f.action}`", f.span,
                      hint=did_you_mean(f.action, actions) or f"its actions: {', '.join(sorted(actions)) or 'none'}",
                      code="unknown-action")
            continue
        checker.expect(f.when, "bool", Where("condition of a forbid rule"), f.span)
        out.append(f)
    return out
