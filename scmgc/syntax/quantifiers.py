"""Quantifiers over robots (``any r: ...``, ``all s != r: ...``) expanded into plain
expressions, and a robot variable bound to a robot (``forbid all r: ...``, one rule per robot).
The front end's, below the lowering: the checker expands a quantified forbid rule's condition so
every consumer of the warehouse's forbid rules sees plain ones.
"""

from __future__ import annotations

from dataclasses import replace

from scmgc.ir.expr import Expr, Ref, conj, disj, transform
from scmgc.syntax.ast import Quantifier, map_names


def expand_quantifiers(e: Expr, robots: tuple[str, ...]) -> Expr:
    """``any r: body`` -> ``body[r1/r] | body[r2/r] | ...``; ``all`` with ``&``; innermost first,
    except that a quantifier over the robots related to an enclosing one's variable (``any s !=
    r:``) is expanded with the enclosing one, once ``r`` names a robot.

    >>> from scmgc.syntax.parser import parse_expression
    >>> from scmgc.ir.printer import print_expr
    >>> print_expr(expand_quantifiers(parse_expression("any r: any s < r: r.x = s.x"), ("r1", "r2", "r3")))
    'attr(r2, x) = attr(r1, x) | (attr(r3, x) = attr(r1, x) | attr(r3, x) = attr(r2, x))'
    """

    def rewrite(n: Expr) -> Expr | None:
        if not isinstance(n, Quantifier) or (n.other is not None and n.other not in robots):
            return None
        chosen = [r for r in robots if related(r, n.relation, n.other, robots)]
        parts = [expand_quantifiers(bind_robot(n.body, n.var, r), robots) for r in chosen]
        return disj(*parts) if n.kind == "any" else conj(*parts)

    return transform(e, rewrite)


def related(robot: str, relation: str | None, other: str | None, robots: tuple[str, ...]) -> bool:
    """Whether a quantifier ``... relation other:`` ranges over ``robot`` (declaration order)."""
    if relation is None or other is None:
        return True
    if relation == "!=":
        return robot != other
    order = robots.index(robot) - robots.index(other)
    return order < 0 if relation == "<" else order > 0


def bind_robot(e: Expr, var: str, robot: str) -> Expr:
    """``e`` with the robot variable ``var`` replaced by ``robot``, also in the quantifiers related
    to it (``any s != var:``).

    >>> from scmgc.ir.expr import Binary, Call
    >>> from scmgc.ir.printer import print_expr
    >>> q = Quantifier("any", "s", Binary("=", Call("attr", (Ref("s"), Ref("x"))), Call("attr", (Ref("r"), Ref("x")))),
    ...                relation="!=", other="r")
    >>> print_expr(bind_robot(q, "r", "r2"))
    '(any s != r2: attr(s, x) = attr(r2, x))'
    """
    named = map_names(e, lambda ref: Ref(robot, ref.span) if isinstance(ref, Ref) and ref.name == var else None)
    return transform(named, lambda n: replace(n, other=robot) if isinstance(n, Quantifier) and n.other == var else None)
