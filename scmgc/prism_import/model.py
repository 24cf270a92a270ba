"""A PRISM-games model file → :class:`~scmgc.ir.game.Game`.

The declarations of a file come out of :class:`~scmgc.prism_import.transform.ToIR`; this module
puts them together the way PRISM does: module renaming (``module m2 = m1 [a=b] endmodule``,
which renames variables, actions and any other name of the module), constants given from
outside (``-const k=3``), the model type, and then the IR validator for everything else (names
resolve, modules write only their own variables, players partition actions). All problems of a
file are reported together.

>>> game = parse_model('''csg
... player p1 m1 endplayer
... player p2 m2 endplayer
... module m1 [a1] true -> true; [b1] true -> true; endmodule
... module m2 = m1 [a1=a2, b1=b2] endmodule
... ''', "two.prism")
>>> game.model_type, [m.name for m in game.modules], game.modules[1].commands[0].actions
('csg', ['m1', 'm2'], ('a2',))
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from scmgc.diagnostics import DiagnosticBag, Severity, SpecError, did_you_mean
from scmgc.ir.expr import Expr, Primed, Ref, free_names, substitute, transform
from scmgc.ir.game import (
    Assignment, Command, Constant, Formula, Game, IntType, Label, Module, Player, RewardStructure, Update, Variable,
)
from scmgc.ir.validate import validate
from scmgc.prism_import.parser import parse
from scmgc.prism_import.transform import MODEL_TYPE_NAMES, GlobalDecl, InitDecl, ModelTypeDecl, Renaming, ToIR


def load_model(path: str | Path, constants: dict[str, str] | None = None) -> Game:
    """The game of the PRISM-games model file at ``path``; ``constants`` defines (or overrides)
    constants, as PRISM's ``-const k=3``."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise SpecError(f"cannot read PRISM model `{path}`: {error.strerror}") from None
    return parse_model(text, str(path), constants)


def parse_model(text: str, file: str = "<string>", constants: dict[str, str] | None = None) -> Game:
    """The game of PRISM-games model ``text`` (``file`` names it in diagnostics)."""
    bag = DiagnosticBag()
    items = ToIR(file, bag).transform(parse(text, "model", file))
    game = _assemble(items, file, bag)
    if constants:
        game = define_constants(game, constants, file, bag)
    if not bag.errors:
        bag.extend(d for d in validate(game) if d.severity is Severity.ERROR)
    bag.raise_if_errors()
    return game


def model_name(file: str) -> str:
    """``models/rps2.prism`` → ``rps2`` (a name PRISM and file systems accept)."""
    stem = Path(file).name.split(".")[0]
    return stem if stem.isidentifier() else "model"


def define_constants(game: Game, values: dict[str, str], file: str, bag: DiagnosticBag) -> Game:
    """``game`` with the constants in ``values`` set (each value is PRISM expression text)."""
    known = {c.name: c for c in game.constants}
    for name in values:
        if name not in known:
            bag.error(f"no constant `{name}` to define", hint=did_you_mean(name, known) or
                      f"the model's constants: {', '.join(known) or 'none'}")
    defined = []
    for c in game.constants:
        if c.name in values:
            defined.append(replace(c, value=parse_value(values[c.name], f"<-const {c.name}>", bag)))
        else:
            defined.append(c)
    return replace(game, constants=tuple(defined))


def parse_value(text: str, file: str, bag: DiagnosticBag) -> Expr | None:
    """A constant's value given on the command line, e.g. ``3`` or ``0.5``."""
    try:
        return ToIR(file, bag).transform(parse(text, "expr", file))
    except SpecError as error:
        bag.extend(error.diagnostics)
        return None


def _assemble(items: list, file: str, bag: DiagnosticBag) -> Game:
    model_types = [i for i in items if isinstance(i, ModelTypeDecl)]
    model_type = "mdp"  # PRISM's default when a file declares none
    if len(model_types) > 1:
        bag.error("more than one model type", model_types[1].span, hint=f"keep `{model_types[0].name}`")
    if model_types:
        declared = model_types[0]
        if declared.name not in MODEL_TYPE_NAMES:
            bag.error(f"unsupported: model type `{declared.name}`", declared.span,
                      hint="scmgc imports mdp, smg and csg models", code="unsupported")
        else:
            model_type = MODEL_TYPE_NAMES[declared.name]
    formulas = _expanded_formulas([i for i in items if isinstance(i, Formula)], bag)
    modules: dict[str, Module] = {}
    for item in items:
        if isinstance(item, Module):
            modules[item.name] = item
    ordered: list[Module] = []
    for item in items:
        if isinstance(item, Module):
            ordered.append(item)
        elif isinstance(item, Renaming):
            renamed = _rename(item, modules, formulas, file, bag)
            if renamed is not None:
                modules.setdefault(renamed.name, renamed)
                ordered.append(renamed)
    inits = [i for i in items if isinstance(i, InitDecl)]
    if len(inits) > 1:
        bag.error("more than one `init ... endinit` block", inits[1].span)
    return Game(
        name=model_name(file),
        model_type=model_type,
        constants=tuple(i for i in items if isinstance(i, Constant)),
        globals=tuple(i.variable for i in items if isinstance(i, GlobalDecl)),
        modules=tuple(ordered),
        players=tuple(i for i in items if isinstance(i, Player)),
        formulas=tuple(i for i in items if isinstance(i, Formula)),
        labels=tuple(i for i in items if isinstance(i, Label)),
        rewards=tuple(i for i in items if isinstance(i, RewardStructure)),
        init=inits[0].expr if inits else None,
    )


def _expanded_formulas(formulas: list[Formula], bag: DiagnosticBag) -> dict[str, Expr]:
    """Each formula's definition with the formulas it uses expanded, transitively. A cycle is
    reported (PRISM rejects it too) and its formulas are left out."""
    defs = {f.name: f for f in formulas}
    done: dict[str, Expr] = {}

    def expand(name: str, chain: tuple[str, ...]) -> Expr | None:
        if name in done:
            return done[name]
        if name in chain:
            cycle = " -> ".join(chain[chain.index(name):] + (name,))
            bag.error(f"formula `{name}` is defined in terms of itself", defs[name].span, hint=f"the chain is {cycle}",
                      code="cycle")
            return None
        inner = {n: expand(n, chain + (name,)) for n in free_names(defs[name].expr) if n in defs}
        if any(v is None for v in inner.values()):
            return None
        done[name] = substitute(defs[name].expr, inner)  # type: ignore[arg-type]
        return done[name]

    for name in defs:
        expand(name, ())
    return done


def _rename(r: Renaming, modules: dict[str, Module], formulas: dict[str, Expr], file: str,
            bag: DiagnosticBag) -> Module | None:
    """PRISM's module renaming: every name of ``base`` in ``r.pairs`` is replaced (variables, which
    must all be renamed, actions, constants).

    As in PRISM (``ModulesFile.tidyUp``), formulas are expanded *before* renaming: a formula
    used in ``base`` over ``base``'s variables reads the renamed module's variables in the copy.
    Renaming the formula's name itself is therefore a no-op, as in PRISM."""
    base = modules.get(r.base)
    if base is None:
        bag.error(f"module `{r.name}` renames unknown module `{r.base}`", r.span, hint=did_you_mean(r.base, modules))
        return None
    mapping: dict[str, str] = {}
    for old, new in r.pairs:
        if old in mapping:
            bag.error(f"`{old}` is renamed twice in module `{r.name}`", r.span)
        mapping[old] = new
    for v in base.variables:
        if v.name not in mapping:
            bag.error(f"module `{r.name}` must rename variable `{v.name}` of module `{r.base}`", r.span,
                      hint=f"add `{v.name}={v.name}_{r.name}` (each module owns its variables)")
    refs = {old: Ref(new) for old, new in mapping.items() if old not in formulas}

    def sub(e: Expr) -> Expr:
        def rename(n: Expr) -> Expr | None:
            if isinstance(n, Primed):  # x' in an update's value: renamed with x
                return Primed(mapping[n.name], span=n.span) if n.name in mapping else None
            return refs.get(n.name) if isinstance(n, Ref) else None
        return transform(substitute(e, formulas), rename)

    def var(v: Variable) -> Variable:
        vtype = IntType(sub(v.type.lo), sub(v.type.hi)) if isinstance(v.type, IntType) else v.type
        return Variable(mapping.get(v.name, v.name), vtype, None if v.init is None else sub(v.init), span=r.span)

    def command(c: Command) -> Command:
        updates = tuple(
            Update(sub(u.probability), tuple(Assignment(mapping.get(a.variable, a.variable), sub(a.value))
                                             for a in u.assignments))
            for u in c.updates
        )
        origin = f"{file}:{r.span.line} (renaming of {r.base}, line {c.span.line})" if c.span else c.origin
        return Command(tuple(mapping.get(a, a) for a in c.actions), sub(c.guard), updates, origin=origin, span=r.span)

    return Module(r.name, tuple(var(v) for v in base.variables), tuple(command(c) for c in base.commands), span=r.span)

