"""Checks of the generic (PRISM-like) layer: module renaming, variables, commands, players,
reward blocks and the ``init`` block."""

from __future__ import annotations

from dataclasses import replace

from scmgc.diagnostics import DiagnosticBag, did_you_mean
from scmgc.ir.expr import Expr, Ref
from scmgc.ir.game import PROBABILITY_TOLERANCE
from scmgc.sema.evaluate import Value, try_evaluate
from scmgc.sema.types import Checker, Where
from scmgc.syntax import ast as A


def expand_renamings(spec: A.Spec, bag: DiagnosticBag) -> tuple[list[A.ModuleDecl], dict[str, str]]:
    """Every module of the spec with ``module m2 = m1 [...]`` spelled out; also which source each
    renamed module came from (for the origin comments of its commands)."""
    modules: dict[str, A.ModuleDecl] = {}
    sources: dict[str, str] = {}
    out: list[A.ModuleDecl] = []
    formulas = {f.name: f.expr for f in spec.of_type(A.FormulaDecl)}
    for item in spec.of_type(A.ModuleDecl, A.RenamedModuleDecl):
        if isinstance(item, A.ModuleDecl):
            module = item
        else:
            source = modules.get(item.source)
            if source is None:
                bag.error(f"module `{item.name}` renames unknown module `{item.source}`", item.span,
                          hint=did_you_mean(item.source, modules) or "the renamed module must be declared above",
                          code="unknown-module")
                continue
            mapping: dict[str, str] = {}
            for old, new in item.renames:
                if old in mapping:
                    bag.error(f"`{old}` is renamed twice in module `{item.name}`", item.span, code="duplicate")
                mapping[old] = new
            module = rename_module(source, item.name, mapping, item.span, formulas)
            sources[item.name] = item.source
        if module.name in modules:
            bag.error(f"duplicate module `{module.name}`", item.span, hint="rename one of the modules", code="duplicate")
            continue
        modules[module.name] = module
        out.append(module)
    return out, sources


def rename_module(m: A.ModuleDecl, name: str, mapping: dict[str, str], span,
                  formulas: dict[str, Expr] | None = None) -> A.ModuleDecl:
    """``m`` with names replaced by ``mapping`` (variables, constants and actions).

    As in PRISM, formulas are expanded before renaming: a formula over ``m``'s variables reads
    the copy's variables in the renamed module. Only formulas that (transitively) mention a
    renamed name are expanded; the others mean the same either way and stay readable."""
    inline = _formulas_to_inline(formulas or {}, set(mapping))

    def ren(e: Expr) -> Expr:
        e = A.map_names(e, lambda n: inline.get(n.name) if isinstance(n, Ref) else None)
        return A.map_names(e, lambda n: Ref(mapping[n.name], n.span) if isinstance(n, Ref) and n.name in mapping else None)

    def ren_opt(e: Expr | None) -> Expr | None:
        return None if e is None else ren(e)

    variables = tuple(
        replace(v, name=mapping.get(v.name, v.name), init=ren_opt(v.init),
                type=v.type if isinstance(v.type, str) else A.IntRange(ren(v.type.lo), ren(v.type.hi)))
        for v in m.variables)
    commands = tuple(
        replace(c, actions=tuple(mapping.get(a, a) for a in c.actions), guard=ren(c.guard),
                updates=tuple(replace(u, probability=ren_opt(u.probability),
                                      assignments=tuple(replace(a, variable=mapping.get(a.variable, a.variable),
                                                                value=ren(a.value)) for a in u.assignments))
                              for u in c.updates))
        for c in m.commands)
    return A.ModuleDecl(name, variables, commands, span=span)


def _formulas_to_inline(formulas: dict[str, Expr], renamed: set[str]) -> dict[str, Expr]:
    """The formulas whose expansion mentions a name in ``renamed``, each fully expanded.
    A cyclic formula is left alone (the checker reports the cycle)."""
    expanded: dict[str, Expr | None] = {}

    def expand(name: str, chain: frozenset[str]) -> Expr | None:
        if name not in expanded:
            if name in chain:
                return None
            inner = {}
            for ref in A.name_refs(formulas[name]):
                if isinstance(ref, Ref) and ref.name in formulas:
                    inner[ref.name] = expand(ref.name, chain | {name})
            if any(v is None for v in inner.values()):
                expanded[name] = None
            else:
                expanded[name] = A.map_names(formulas[name],
                                             lambda n: inner.get(n.name) if isinstance(n, Ref) else None)
        return expanded[name]

    out = {}
    for name in formulas:
        e = expand(name, frozenset())
        if e is not None and (name in renamed or any(isinstance(r, Ref) and r.name in renamed for r in A.name_refs(e))):
            out[name] = e
    return out


def check_variable(v: A.VarDecl, checker: Checker, values: dict[str, Value], bag: DiagnosticBag,
                   has_init_block: bool) -> None:
    const = Where(f"range of `{v.name}`", constant=True)
    if isinstance(v.type, A.IntRange):
        checker.expect(v.type.lo, "int", const, v.span)
        checker.expect(v.type.hi, "int", const, v.span)
        lo, hi = try_evaluate(v.type.lo, values), try_evaluate(v.type.hi, values)
        if isinstance(lo, int) and isinstance(hi, int) and lo > hi:
            bag.error(f"empty range `[{lo}..{hi}]` for `{v.name}`", v.span,
                      hint="the lower bound must not exceed the upper bound", code="range")
            return
    if v.init is None:
        return
    if has_init_block:
        bag.error(f"`{v.name}` has an `init` value, but the spec also has an `init ... endinit` block", v.init.span
                  if hasattr(v.init, "span") else v.span,
                  hint="use either per-variable `init` values or one `init` block, as in PRISM", code="init")
    wanted = "bool" if v.type == "bool" else "int"
    t = checker.expect(v.init, wanted, Where(f"initial value of `{v.name}`", constant=True), v.span)
    init = try_evaluate(v.init, values)
    if isinstance(v.type, A.IntRange) and isinstance(init, int) and not isinstance(init, bool) and t == "int":
        lo, hi = try_evaluate(v.type.lo, values), try_evaluate(v.type.hi, values)
        if isinstance(lo, int) and isinstance(hi, int) and not lo <= init <= hi:
            bag.error(f"initial value {init} of `{v.name}` is outside its range [{lo}..{hi}]",
                      getattr(v.init, "span", None) or v.span, hint=f"pick a value between {lo} and {hi}", code="range")


def check_command(c: A.CommandDecl, module: A.ModuleDecl, checker: Checker, values: dict[str, Value],
                  bag: DiagnosticBag, global_vars: dict[str, A.VarDecl]) -> None:
    checker.expect(c.guard, "bool", Where("guard of a command"), c.span)
    local = {v.name: v for v in module.variables}
    total: float | None = 0.0
    for u in c.updates:
        if u.probability is not None:
            checker.expect(u.probability, "number", Where("probability of an update"), u.span)
            p = try_evaluate(u.probability, values)
            if isinstance(p, (int, float)) and not isinstance(p, bool):
                if not 0 <= p <= 1:
                    bag.error(f"probability {p} is outside [0, 1]", getattr(u.probability, "span", None) or u.span,
                              code="probability")
                if total is not None:
                    total += p
            else:
                total = None
        else:
            total = None if len(c.updates) > 1 else 1.0
        seen: set[str] = set()
        for a in u.assignments:
            if a.variable in seen:
                bag.error(f"`{a.variable}` is assigned twice in one update", a.span,
                          hint="each variable gets at most one new value per update", code="duplicate")
            seen.add(a.variable)
            var = local.get(a.variable) or global_vars.get(a.variable)
            if var is None:
                sym = checker.scope.idents.get(a.variable)
                if sym is not None and sym.kind == "var":
                    bag.error(f"module `{module.name}` cannot assign `{a.variable}`, a variable of module `{sym.owner}`",
                              a.span, hint="a module writes only its own variables and globals", code="ownership")
                else:
                    bag.error(f"assignment to unknown variable `{a.variable}`", a.span,
                              hint=did_you_mean(a.variable, list(local) + list(global_vars)), code="unknown-name")
                continue
            wanted = "bool" if var.type == "bool" else "int"
            checker.expect(a.value, wanted, Where(f"new value of `{a.variable}`"), a.span)
    if total is not None and abs(total - 1.0) > PROBABILITY_TOLERANCE:
        bag.error(f"the probabilities of this command sum to {total:g}, not 1", c.span,
                  hint="the updates of a command form one distribution", code="probability")


def check_players(blocks: list[A.PlayerBlock], modules: list[A.ModuleDecl], bag: DiagnosticBag) -> None:
    module_names = {m.name for m in modules}
    actions = {a for m in modules for c in m.commands for a in c.actions}
    owner: dict[tuple[str, str], str] = {}
    for block in blocks:
        for kind, name in block.members:
            known = module_names if kind == "module" else actions
            if name not in known:
                what = "module" if kind == "module" else "action"
                bag.error(f"player `{block.name}` lists unknown {what} `{name}`", block.span,
                          hint=did_you_mean(name, known) or f"declare the {what} first", code=f"unknown-{what}")
                continue
            other = owner.get((kind, name))
            if other is not None and other != block.name:
                bag.error(f"{kind} `{name}` belongs to both player `{other}` and player `{block.name}`", block.span,
                          hint="each module and action has exactly one player", code="player")
            owner[(kind, name)] = block.name


def check_rewards_block(block: A.RewardsBlock, checker: Checker, actions: set[str], bag: DiagnosticBag) -> None:
    for item in block.items:
        checker.expect(item.guard, "bool", Where(f'guard of a reward in "{block.name}"'), item.span)
        checker.expect(item.value, "number", Where(f'value of a reward in "{block.name}"'), item.span)
        for a in item.actions or ():
            if a not in actions:
                bag.error(f'reward structure "{block.name}" names unknown action `{a}`', item.span,
                          hint=did_you_mean(a, actions), code="unknown-action")
