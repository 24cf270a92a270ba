"""Names PRISM-games would reject: a spec may not use a PRISM keyword for anything the backend
prints as a bare identifier (see :mod:`scmgc.ir.keywords`). One error per name, where it is
first declared, with a replacement to use.
"""

from __future__ import annotations

from typing import Iterator

from scmgc.diagnostics import DiagnosticBag, Span
from scmgc.ir.keywords import is_reserved
from scmgc.syntax import ast as A


def _declared_names(spec: A.Spec, modules: list[A.ModuleDecl]) -> Iterator[tuple[str, str, Span | None]]:
    """(what, name, span) of every name the PRISM backend emits verbatim."""
    for d in spec.of_type(A.ConstDecl):
        yield "a constant", d.name, d.span
    for g in spec.of_type(A.GlobalDecl):
        yield "a variable", g.variable.name, g.variable.span or g.span
    for f in spec.of_type(A.FormulaDecl):
        yield "a formula", f.name, f.span
    for p in spec.of_type(A.PlayerBlock, A.PlayerDecl):
        yield "a player", p.name, p.span
    for r in spec.of_type(A.RobotDecl):
        yield "a robot (the name of its player)", r.name, r.span
    for m in modules:
        yield "a module", m.name, m.span
        for v in m.variables:
            yield "a variable", v.name, v.span or m.span
        for c in m.commands:
            for action in c.actions:
                yield "an action", action, c.span or m.span


def check_reserved_names(spec: A.Spec, modules: list[A.ModuleDecl], bag: DiagnosticBag) -> None:
    seen: set[str] = set()
    for what, name, span in _declared_names(spec, modules):
        if is_reserved(name) and name not in seen:
            seen.add(name)
            bag.error(f"`{name}` is a reserved word of PRISM-games and cannot name {what}", span,
                      hint=f"rename it, e.g. `{name.lower()}_1`; the PRISM model would not load otherwise",
                      code="reserved")
