"""Well-formedness of a game IR, checked after lowering, after import and after every pass.

:func:`validate` collects every issue (severity, message, span) rather than stopping at the first,
as stormvogel does. It checks what any backend or the verifier relies on: names resolve, modules
write only their own variables (or globals), players partition the actions and modules, joint
labels appear only in CSGs and name one action per distinct player, literal probabilities make a
distribution, literal bounds and initial values are in range, and only PRISM's built-in functions
remain (warehouse predicates must have been expanded).
"""

from __future__ import annotations

from collections import Counter
from typing import Iterable

from scmgc.diagnostics import Diagnostic, DiagnosticBag, SpecError, Span, did_you_mean
from scmgc.ir.expr import PRISM_FUNCTIONS, Call, Expr, LabelRef, Lit, Primed, Ref
from scmgc.ir.game import MODEL_TYPES, PROBABILITY_TOLERANCE, BoolType, Game, IntType
from scmgc.ir.printer import print_expr
from scmgc.ir.props import CumulativeReward, InstantReward, ProbOp, RewardOp

BUILTIN_LABELS = ("init", "deadlock")


def validate(game: Game) -> list[Diagnostic]:
    """Every well-formedness issue of ``game`` (empty when valid)."""
    bag = DiagnosticBag()
    if game.model_type not in MODEL_TYPES:
        bag.error(f"unknown model type `{game.model_type}`", hint=f"one of {', '.join(MODEL_TYPES)}")
    _check_unique_names(game, bag)
    scalars = {c.name for c in game.constants} | {v.name for v in game.all_variables()} | {f.name for f in game.formulas}
    labels = {lab.name for lab in game.labels} | set(BUILTIN_LABELS)
    _check_variables(game, bag, scalars)
    _check_players(game, bag)
    _check_commands(game, bag, scalars)
    for f in game.formulas:
        _check_expr(f.expr, scalars, bag, f"formula `{f.name}`", f.span)
    for lab in game.labels:
        _check_expr(lab.expr, scalars, bag, f'label "{lab.name}"', lab.span)
    for r in game.rewards:
        for item in r.items:
            _check_expr(item.guard, scalars, bag, f'reward structure "{r.name}"', r.span)
            _check_expr(item.value, scalars, bag, f'reward structure "{r.name}"', r.span)
            _check_actions_known(item.actions or (), game, bag, f'reward structure "{r.name}"', r.span)
    if game.init is not None:
        _check_expr(game.init, scalars, bag, "init ... endinit", None)
    for prop in game.properties:
        _check_property(prop.formula, game, scalars, labels, bag, prop.span)
    return bag.items


def validate_or_raise(game: Game, after: str | None = None) -> Game:
    """``game`` if it is valid; otherwise a :class:`SpecError` (naming the pass that broke it)."""
    errors = [d for d in validate(game) if d.severity.value == "error"]
    if errors:
        if after is not None:
            errors = [Diagnostic(f"after pass `{after}`: {d.message}", d.span, d.severity, d.hint) for d in errors]
        raise SpecError(errors)
    return game


# --- helpers -------------------------------------------------------------------------------------


def _check_unique_names(game: Game, bag: DiagnosticBag) -> None:
    kinds: list[tuple[str, Iterable[tuple[str, Span | None]]]] = [
        ("name", [(c.name, c.span) for c in game.constants]
                 + [(v.name, v.span) for v in game.all_variables()]
                 + [(f.name, f.span) for f in game.formulas]),
        ("module", [(m.name, m.span) for m in game.modules]),
        ("player", [(p.name, p.span) for p in game.players]),
        ("label", [(lab.name, lab.span) for lab in game.labels]),
        ("reward structure", [(r.name, r.span) for r in game.rewards]),
    ]
    for kind, named in kinds:
        named = list(named)
        counts = Counter(n for n, _ in named)
        reported: set[str] = set()
        for name, span in named:
            if counts[name] > 1 and name not in reported:
                reported.add(name)
                bag.error(f"{kind} `{name}` is defined {counts[name]} times", span, hint="rename one of them")


def _check_variables(game: Game, bag: DiagnosticBag, scalars: set[str]) -> None:
    for v in game.all_variables():
        where = f"variable `{v.name}`"
        if isinstance(v.type, IntType):
            _check_expr(v.type.lo, scalars, bag, where, v.span)
            _check_expr(v.type.hi, scalars, bag, where, v.span)
            lo, hi = _literal(v.type.lo), _literal(v.type.hi)
            if lo is not None and hi is not None and lo > hi:
                bag.error(f"{where} has an empty range [{lo}..{hi}]", v.span, hint="the lower bound must not exceed the upper")
            init = _literal(v.init) if v.init is not None else None
            if init is not None and lo is not None and hi is not None and not lo <= init <= hi:
                bag.error(f"{where} starts at {init}, outside its range [{lo}..{hi}]", v.span)
        elif not isinstance(v.type, BoolType):
            bag.error(f"{where} has an unknown type {type(v.type).__name__}", v.span)
        if v.init is not None:
            _check_expr(v.init, scalars, bag, where, v.span)


def _check_players(game: Game, bag: DiagnosticBag) -> None:
    if game.model_type == "mdp":
        if game.players:
            bag.error("an mdp has no player blocks", game.players[0].span,
                      hint="drop the players, or make the model an smg/csg")
        return
    modules = {m.name for m in game.modules}
    actions = set(game.actions())
    owner_module: dict[str, str] = {}
    owner_action: dict[str, str] = {}
    for p in game.players:
        for m in p.modules:
            if m not in modules:
                bag.error(f"player `{p.name}` lists unknown module `{m}`", p.span, hint=did_you_mean(m, modules))
            elif m in owner_module:
                bag.error(f"module `{m}` belongs to players `{owner_module[m]}` and `{p.name}`", p.span)
            owner_module.setdefault(m, p.name)
        for a in p.actions:
            if a in owner_action:
                bag.error(f"action `{a}` belongs to players `{owner_action[a]}` and `{p.name}`", p.span)
            owner_action.setdefault(a, p.name)
    if game.players:
        for a in sorted(actions - set(owner_action)):
            # An action may also be controlled through a module the player owns (PRISM-games).
            users = {m.name for m in game.modules for c in m.commands if a in c.actions}
            if not users & set(owner_module):
                bag.error(f"action `{a}` belongs to no player", hint="list it in a player block, e.g. `player p [" + a + "] endplayer`")


def _check_commands(game: Game, bag: DiagnosticBag, scalars: set[str]) -> None:
    globals_ = {v.name for v in game.globals}
    variables = {v.name for v in game.all_variables()}
    clean_conditions, clean_values = set(), set()  # node objects found clean, per context (primes or not)
    for m in game.modules:
        own = {v.name for v in m.variables}
        for c in m.commands:
            where = f"command {_describe(c.actions)} of module `{m.name}`"
            span = c.span or m.span
            if len(c.actions) > 1:
                if game.model_type != "csg":
                    bag.error(f"{where}: joint labels like [{','.join(c.actions)}] exist only in csg models", span)
                owners = [game.player_of_action(a) for a in c.actions]
                names = [p.name for p in owners if p is not None]
                if len(set(names)) != len(names):
                    bag.error(f"{where}: a joint label names each player at most once", span)
            _check_actions_known(c.actions, game, bag, where, span)
            _check_expr(c.guard, scalars, bag, where, span, clean=clean_conditions)
            if not c.updates:
                bag.error(f"{where} has no update", span, hint="write `-> true` to stay in place")
            probs = []
            for u in c.updates:
                _check_expr(u.probability, scalars, bag, where, span, clean=clean_conditions)
                probs.append(_literal(u.probability))
                assigned = Counter(a.variable for a in u.assignments)
                for name, n in assigned.items():
                    if n > 1:
                        bag.error(f"{where} assigns `{name}` {n} times in one update", span)
                for a in u.assignments:
                    _check_expr(a.value, scalars, bag, where, span, primed=variables, clean=clean_values)
                    if a.variable not in own and a.variable not in globals_:
                        owner = game.owner_of(a.variable)
                        if owner is None:
                            bag.error(f"{where} assigns unknown variable `{a.variable}`", span,
                                      hint=did_you_mean(a.variable, own | globals_))
                        else:
                            bag.error(f"{where} assigns `{a.variable}`, which belongs to module `{owner}`", span,
                                      hint="a module may only write its own variables and globals")
            if probs and all(p is not None for p in probs):
                if any(p < 0 or p > 1 for p in probs) or abs(sum(probs) - 1) > PROBABILITY_TOLERANCE:
                    bag.error(f"{where}: probabilities {', '.join(map(str, probs))} do not sum to 1", span)


def _check_actions_known(actions: Iterable[str], game: Game, bag: DiagnosticBag, where: str, span: Span | None) -> None:
    if game.players and game.model_type == "csg":
        for a in actions:
            if game.player_of_action(a) is None and not any(
                a in c.actions for m in game.modules if any(m.name in p.modules for p in game.players) for c in m.commands
            ):
                bag.error(f"{where}: action `{a}` belongs to no player", span)


def _check_expr(e: Expr, scalars: set[str], bag: DiagnosticBag, where: str, span: Span | None,
                labels: set[str] | None = None, primed: set[str] | None = None, clean: set[int] | None = None) -> None:
    """``primed``: the variables ``x'`` may name here (None: no primes allowed, as outside the
    value of an update). ``clean``: ids of node objects already found clean in this context,
    with all below them (a refined spec's guards share their forbid conditions); ``e``'s nodes
    join it when it is clean, and a problem is reported at each of its places, as without it."""
    if clean is not None and _clean(e, scalars, labels, primed, clean):
        return
    for node in e.walk():
        problem = _problem(node, scalars, labels, primed, where)
        if problem is not None:
            message, hint = problem
            bag.error(message, getattr(node, "span", None) or span, hint=hint)


def _clean(e: Expr, scalars: set[str], labels: set[str] | None, primed: set[str] | None, clean: set[int]) -> bool:
    """Whether no node of ``e`` has a problem (each node object read once); if so, they join ``clean``."""
    seen, todo = [], [e]
    while todo:
        node = todo.pop()
        if id(node) in clean:
            continue
        if _problem(node, scalars, labels, primed, "") is not None:
            return False
        seen.append(id(node))
        todo.extend(node.children())
    clean.update(seen)
    return True


def _problem(node: Expr, scalars: set[str], labels: set[str] | None, primed: set[str] | None,
             where: str) -> tuple[str, str | None] | None:
    """What is wrong with one node (message, hint), or None."""
    if isinstance(node, Primed) and primed is None:
        return (f"{where}: `{node.name}'` (a successor value) is allowed only inside an update's value",
                f"write `{node.name}` for the current value")
    if isinstance(node, Primed) and node.name not in primed:
        return f"{where}: `{node.name}'` primes an unknown variable", did_you_mean(node.name, primed)
    if isinstance(node, Ref) and node.name not in scalars:
        return f"{where}: unknown name `{node.name}`", did_you_mean(node.name, scalars)
    if isinstance(node, Call) and node.func not in PRISM_FUNCTIONS:
        return (f"{where}: `{node.func}(...)` is not a PRISM function",
                f"PRISM has {', '.join(PRISM_FUNCTIONS)}; warehouse predicates must be expanded by lowering")
    if isinstance(node, LabelRef) and labels is None:
        return f'{where}: label "{node.name}" can only be used in properties', None
    if isinstance(node, LabelRef) and node.name not in labels:
        return f'{where}: unknown label "{node.name}"', did_you_mean(node.name, labels)
    return None


def _check_property(formula: Expr, game: Game, scalars: set[str], labels: set[str], bag: DiagnosticBag,
                    span: Span | None) -> None:
    where = f"property {print_expr(formula)}"
    players = [p.name for p in game.players]
    rewards = [r.name for r in game.rewards]
    for node in formula.walk():
        if isinstance(node, (ProbOp, RewardOp)) and node.coalition is not None and not node.coalition.everyone:
            for member in node.coalition.players:
                if isinstance(member, int):
                    if not 1 <= member <= len(players):
                        bag.error(f"{where}: player index {member} out of range 1..{len(players)}", node.span or span)
                elif member not in players:
                    bag.error(f"{where}: unknown player `{member}`", node.span or span, hint=did_you_mean(member, players))
        if isinstance(node, RewardOp):
            if isinstance(node.reward, str) and node.reward not in rewards:
                bag.error(f'{where}: unknown reward structure "{node.reward}"', node.span or span,
                          hint=did_you_mean(node.reward, rewards))
            elif isinstance(node.reward, int) and not 1 <= node.reward <= len(rewards):
                bag.error(f"{where}: reward index {node.reward} out of range 1..{len(rewards)}", node.span or span)
            elif node.reward is None and not rewards:
                bag.error(f"{where}: the model has no reward structure", node.span or span)
    leaves = [n for n in formula.walk() if not n.children() and not isinstance(n, (CumulativeReward, InstantReward))]
    for leaf in leaves:
        _check_expr(leaf, scalars, bag, where, span, labels)


def _literal(e: Expr | None) -> int | float | bool | None:
    """The value of a literal (``-3`` included), or None for anything else."""
    from scmgc.ir.expr import Unary

    if isinstance(e, Lit):
        return e.value
    if isinstance(e, Unary) and e.op == "-" and isinstance(e.operand, Lit):
        return -e.operand.value
    return None


def _describe(actions: tuple[str, ...]) -> str:
    return f"[{','.join(actions)}]"
