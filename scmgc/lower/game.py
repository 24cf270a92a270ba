"""Lowering a checked spec to the game IR: the generic layer directly, the warehouse layer via
:func:`scmgc.lower.warehouse.lower_warehouse`, then labels, properties and forbid rules.

A forbid rule on a generic module strengthens the guard of each of that module's commands
labelled with the action (``guard & !(when)``); a forbid rule on a robot is lowered by the
warehouse layer the same way (or with joint commands where it mentions other robots' actions).
"""

from __future__ import annotations

from dataclasses import replace
from graphlib import TopologicalSorter

from scmgc.diagnostics import SpecError
from scmgc.ir.expr import Expr, Lit, conj, depth, neg
from scmgc.ir.game import (
    Assignment, BoolType, Command, Formula, Game, IntType, Label, Module, Player, RewardItem, RewardStructure,
    Update, Variable,
)
from scmgc.ir.props import Property
from scmgc.lower.expand import inline_labels, quote_labels, warehouse_expr
from scmgc.sema.check import CheckedSpec
from scmgc.syntax import ast as A

#: The deepest a label may be once the labels it uses are inlined (later stages recurse on it).
MAX_INLINED_DEPTH = 200


def lower_spec(spec: CheckedSpec) -> Game:
    """The csg of ``spec`` (not yet validated; :func:`scmgc.frontend.load_game` validates)."""
    wh = spec.warehouse
    parts = None
    if wh is not None:
        from scmgc.lower.warehouse import lower_warehouse

        parts = lower_warehouse(wh)

    modules = tuple(_module(m, spec) for m in spec.modules)
    modules = tuple(_apply_forbids(m, spec.module_forbids, wh) for m in modules)
    players = tuple(Player(b.name, tuple(n for k, n in b.members if k == "module"),
                           tuple(n for k, n in b.members if k == "action"), b.span) for b in spec.players)
    formulas = tuple(Formula(f.name, warehouse_expr(f.expr, wh), f.span) for f in spec.formulas)
    labels = _labels(spec)
    rewards = tuple(_rewards_block(b) for b in spec.rewards)
    label_names = {lab.name for lab in labels} | ({lab.name for lab in parts.labels} if parts else set())
    properties = tuple(
        Property(quote_labels(warehouse_expr(p.formula, wh), label_names), p.name,
                 None if p.tag == "property" else p.tag, p.expect, p.span)  # type: ignore[arg-type]
        for p in spec.properties)
    init = spec.init
    notes = (f"targets: {', '.join(spec.targets)}",)
    game = Game(
        name=spec.name.replace("-", "_"), model_type="csg", constants=spec.constants,
        globals=tuple(_variable(v) for v in spec.globals), modules=modules, players=players, formulas=formulas,
        labels=labels, rewards=rewards, init=init, properties=properties, notes=notes,
    )
    if parts is None:
        return game
    both = [i for i in (parts.init, init) if i is not None]
    return replace(
        game,
        globals=parts.globals + game.globals, modules=parts.modules + game.modules,
        players=parts.players + game.players, formulas=parts.formulas + game.formulas,
        labels=parts.labels + game.labels, rewards=parts.rewards + game.rewards,
        init=conj(*both) if both else None, notes=parts.notes + game.notes, cancellable=parts.cancellable,
    )


def _variable(v: A.VarDecl) -> Variable:
    vtype = BoolType() if v.type == "bool" else IntType(v.type.lo, v.type.hi)  # type: ignore[union-attr]
    return Variable(v.name, vtype, v.init, v.span)


def _module(m: A.ModuleDecl, spec: CheckedSpec) -> Module:
    source = spec.renamed_from.get(m.name)
    what = f"module {m.name}" + (f" ({source} renamed)" if source else "")
    commands = []
    for c in m.commands:
        line = f"{c.span.file}:{c.span.line} " if c.span else ""
        action = f", action {', '.join(c.actions)}" if c.actions else ""
        updates = tuple(Update(u.probability if u.probability is not None else Lit(1.0),
                               tuple(Assignment(a.variable, a.value) for a in u.assignments)) for u in c.updates)
        commands.append(Command(c.actions, c.guard, updates, f"{line}{what}{action}", c.span))
    return Module(m.name, tuple(_variable(v) for v in m.variables), tuple(commands), m.span)


def _apply_forbids(m: Module, forbids: tuple[A.ForbidDecl, ...], wh) -> Module:
    mine = [f for f in forbids if f.robot == m.name]
    if not mine:
        return m
    commands = []
    for c in m.commands:
        for f in mine:
            if f.action in c.actions:
                note = f"forbid {f.robot}.{f.action}" + (f" ({f.comment})" if f.comment else "")
                when = warehouse_expr(f.when, wh)
                c = replace(c, guard=conj(c.guard, neg(when)), origin=f"{c.origin}; {note}")
        commands.append(c)
    return replace(m, commands=tuple(commands))


def _labels(spec: CheckedSpec) -> tuple[Label, ...]:
    """Labels in order, each with label names inside it inlined and warehouse forms expanded."""
    pending = {lab.name: lab for lab in spec.labels}
    # Dependencies first, without recursion: a chain of a thousand labels is still a chain.
    order = TopologicalSorter({name: {n.name for n in A.name_refs(lab.expr) if n.name in pending} - {name}
                               for name, lab in pending.items()}).static_order()
    done: dict[str, Expr] = {}
    for name in order:
        lab = pending[name]
        done[name] = warehouse_expr(inline_labels(lab.expr, done), spec.warehouse)
        if depth(done[name]) > MAX_INLINED_DEPTH:
            raise SpecError(f"label `{name}` nests more than {MAX_INLINED_DEPTH} levels deep once the labels it "
                            "uses are inlined", lab.span,
                            hint="PRISM labels cannot refer to labels, so scmgc inlines them; use fewer layers")
    return tuple(Label(lab.name, done[lab.name], lab.span) for lab in spec.labels)


def _rewards_block(b: A.RewardsBlock) -> RewardStructure:
    return RewardStructure(b.name, tuple(RewardItem(i.guard, i.value, i.actions) for i in b.items), span=b.span)


