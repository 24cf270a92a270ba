"""Expressions and properties as the spec language writes them (the DSL text that parses back to
the same AST): the PRISM printer's text, with the spec's own forms put back, ``r1.x`` for a
robot attribute and ``any r: ...`` / ``all r: ...`` for quantifiers.

>>> from scmgc.syntax.parser import parse_expression
>>> print_spec_expr(parse_expression("r1.x = 2 & (any r: at(r, goal)) | !(r2.load > 0)"))
'r1.x = 2 & (any r: at(r, goal)) | !(r2.load > 0)'
"""

from __future__ import annotations

from scmgc.ir.expr import Call, Expr, Ref, transform
from scmgc.ir.printer import print_expr
from scmgc.syntax.ast import Quantifier


def print_spec_expr(e: Expr) -> str:
    """DSL text of ``e``; a quantifier inside a larger expression is parenthesised (it extends to
    the end of the expression otherwise)."""
    if isinstance(e, Quantifier):
        return f"{e.head}: {print_spec_expr(e.body)}"
    quantified: dict[str, str] = {}

    def spec_form(node: Expr) -> Expr | None:
        if isinstance(node, Call) and node.func == "attr" and all(isinstance(a, Ref) for a in node.args):
            return Ref(f"{node.args[0].name}.{node.args[1].name}")
        if isinstance(node, Quantifier):
            key = f"\x00{len(quantified)}\x00"
            quantified[key] = f"({node.head}: {print_spec_expr(node.body)})"
            return Ref(key)
        return None

    text = print_expr(transform(e, spec_form))
    for key, value in reversed(quantified.items()):  # outer ones hold the inner ones
        text = text.replace(key, value)
    return text
