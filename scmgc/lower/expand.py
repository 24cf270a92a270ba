"""Front-end-only expression forms rewritten into plain IR before anything else sees them:
quantifiers over robots, label names used inside labels, unquoted label names in properties,
and (in the warehouse layer) predicates and robot attributes, via
:func:`scmgc.warehouse.predicates.expand_predicates`.

>>> from scmgc.ir.expr import Call, Ref
>>> from scmgc.ir.printer import print_expr
>>> from scmgc.syntax.ast import Quantifier
>>> from scmgc.syntax.quantifiers import expand_quantifiers
>>> q = Quantifier("any", "r", Call("at", (Ref("r"), Ref("goal"))))
>>> print_expr(expand_quantifiers(q, ("r1", "r2")))
'at(r1, goal) | at(r2, goal)'
"""

from __future__ import annotations

from typing import Mapping

from scmgc.ir.expr import Expr, LabelRef, Ref
from scmgc.syntax.ast import map_names
from scmgc.syntax.quantifiers import expand_quantifiers
from scmgc.warehouse.model import Warehouse


def inline_labels(e: Expr, labels: Mapping[str, Expr]) -> Expr:
    """Label names inside a label (``label safe = not collided``) replaced by their definitions:
    PRISM labels cannot refer to labels. ``labels`` must already be inlined themselves."""

    return map_names(e, lambda n: labels.get(n.name))


def quote_labels(e: Expr, labels: set[str]) -> Expr:
    """Unquoted label names in a property become ``"label"`` references, as PRISM writes them."""
    return map_names(e, lambda n: LabelRef(n.name, n.span) if isinstance(n, Ref) and n.name in labels else None)


def warehouse_expr(e: Expr, wh: Warehouse | None, bindings: dict[str, str] | None = None) -> Expr:
    """Quantifiers, then predicates and attributes, expanded (a generic spec has no robots).
    ``e`` may be a whole property: the rewriting passes through ``P`` and ``R`` operators."""
    if wh is None:
        return e
    from scmgc.warehouse.predicates import expand_predicates

    return expand_predicates(expand_quantifiers(e, tuple(r.name for r in wh.robots)), wh, bindings)
