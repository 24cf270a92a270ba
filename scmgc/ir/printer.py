"""Printing IR expressions and properties in PRISM-games syntax, with minimal parentheses.

>>> from scmgc.ir.expr import Binary, Lit, Ref, Unary
>>> print_expr(Binary("&", Binary("|", Ref("a"), Ref("b")), Unary("!", Binary("=", Ref("x"), Lit(1)))))
'(a | b) & !(x = 1)'

Printing is total for IR nodes: a node type without a handler raises ``TypeError`` naming it,
never prints something PRISM would read differently.
"""

from __future__ import annotations

from functools import singledispatch

from scmgc.ir.expr import (
    BINARY_PRECEDENCE, ITE_PRECEDENCE, UNARY_PRECEDENCE, Binary, Call, Expr, Ite, LabelRef, Lit, Primed, Ref, Unary,
)
from scmgc.ir import props as P

ATOM = 100


def print_expr(e: Expr) -> str:
    """PRISM text of ``e``."""
    return _print(e)[0]


def precedence(e: Expr) -> int:
    """How tightly ``e`` binds as printed (see :data:`scmgc.ir.expr.BINARY_PRECEDENCE`; atoms 100)."""
    return _print(e)[1]


def _wrap(e: Expr, context: int, strict: bool = False) -> str:
    text, prec = _print(e)
    return f"({text})" if prec < context or (strict and prec == context) else text


@singledispatch
def _print(e: Expr) -> tuple[str, int]:
    raise TypeError(f"no PRISM printer for IR node {type(e).__name__}")


def register(printer):
    """Adds ``printer`` (a function of one node type, annotated, returning (text, precedence)) to
    the printer's dispatch: how a layer above the IR prints its own nodes (the spec syntax's
    quantifiers) without reaching into this module."""
    return _print.register(printer)


@_print.register
def _(e: Lit) -> tuple[str, int]:
    if isinstance(e.value, bool):
        return ("true" if e.value else "false"), ATOM
    if isinstance(e.value, float):
        text = repr(e.value)
        if text in ("inf", "-inf", "nan"):
            raise TypeError(f"PRISM has no literal for {text}")
        return text, (ATOM if e.value >= 0 else UNARY_PRECEDENCE["-"])
    return str(e.value), (ATOM if e.value >= 0 else UNARY_PRECEDENCE["-"])


@_print.register
def _(e: Ref) -> tuple[str, int]:
    return e.name, ATOM


@_print.register
def _(e: Primed) -> tuple[str, int]:
    return f"{e.name}'", ATOM


@_print.register
def _(e: LabelRef) -> tuple[str, int]:
    return f'"{e.name}"', ATOM


@_print.register
def _(e: Unary) -> tuple[str, int]:
    prec = UNARY_PRECEDENCE[e.op]
    # `!x = 1` already means `!(x = 1)` in PRISM, but nobody should have to know that; and
    # `!(P<0.5 [ F a ])` reads (and parses, in Storm too) better than `!P<0.5 [ F a ]`.
    if e.op == "!" and isinstance(e.operand, (P.ProbOp, P.RewardOp, P.Filter)):
        return f"!({print_expr(e.operand)})", prec
    return f"{e.op}{_wrap(e.operand, ATOM if e.op == '!' else prec)}", prec


@_print.register
def _(e: Binary) -> tuple[str, int]:
    prec = BINARY_PRECEDENCE[e.op]
    relational = prec in (BINARY_PRECEDENCE["="], BINARY_PRECEDENCE["<"])
    right_assoc = e.op == "=>"
    if relational or right_assoc:
        left = _wrap(e.left, prec, strict=True)
        right = _wrap(e.right, prec, strict=relational or not right_assoc)
        return f"{left} {e.op} {right}", prec
    # A left-leaning chain of one operator (`a & b & ... & z`: the init of many robots, pairwise
    # distinct cells) is walked in a loop, not recursed into: hundreds of links exhaust the stack.
    # The text is the recursion's: the leftmost operand bare at this precedence, the others strict.
    op, rights = e.op, []
    while isinstance(e, Binary) and e.op == op:
        rights.append(e.right)
        e = e.left
    parts = [_wrap(e, prec)] + [_wrap(r, prec, strict=True) for r in reversed(rights)]
    return f" {op} ".join(parts), prec


@_print.register
def _(e: Ite) -> tuple[str, int]:
    return (f"{_wrap(e.cond, ITE_PRECEDENCE + 1)} ? {_wrap(e.then, ITE_PRECEDENCE + 1)} : "
            f"{_wrap(e.else_, ITE_PRECEDENCE)}"), ITE_PRECEDENCE


@_print.register
def _(e: Call) -> tuple[str, int]:
    return f"{e.func}({', '.join(print_expr(a) for a in e.args)})", ATOM


# --- properties ----------------------------------------------------------------------------------


def _coalition(c: P.Coalition | None) -> str:
    if c is None:
        return ""
    if c.everyone:
        return "<<*>> "
    return "<<" + ", ".join(str(p) for p in c.players) + ">> "


def _query(optimum: str | None, bound: P.Bound | None) -> str:
    """``max=?``, ``>=0.5``, or — both set, Storm's syntax — ``max>=0.5``."""
    if bound is not None:
        return f"{optimum or ''}{bound.op}{print_expr(bound.value)}"
    return f"{optimum or ''}=?"


#: Operands of temporal operators print bare down to `!` (`F x = 2`, `G !a`), parenthesised below
#: (`F (a & b)`), as PRISM's own examples write them.
PATH_OPERAND = UNARY_PRECEDENCE["!"]


def _step(bound: Expr | None) -> str:
    return "" if bound is None else f"<={_wrap(bound, ATOM)}"


@_print.register
def _(e: P.Next) -> tuple[str, int]:
    return f"X {_wrap(e.operand, PATH_OPERAND)}", ITE_PRECEDENCE


@_print.register
def _(e: P.Until) -> tuple[str, int]:
    return f"{_wrap(e.left, PATH_OPERAND)} U{_step(e.bound)} {_wrap(e.right, PATH_OPERAND)}", ITE_PRECEDENCE


@_print.register
def _(e: P.Eventually) -> tuple[str, int]:
    return f"F{_step(e.bound)} {_wrap(e.operand, PATH_OPERAND)}", ITE_PRECEDENCE


@_print.register
def _(e: P.Globally) -> tuple[str, int]:
    return f"G{_step(e.bound)} {_wrap(e.operand, PATH_OPERAND)}", ITE_PRECEDENCE


@_print.register
def _(e: P.ReachReward) -> tuple[str, int]:
    suffix = {"inf": "", "zero": "0", "cumul": "c"}[e.variant]
    return f"F{suffix} {_wrap(e.target, PATH_OPERAND)}", ITE_PRECEDENCE


@_print.register
def _(e: P.CumulativeReward) -> tuple[str, int]:
    return f"C{_step(e.bound)}", ITE_PRECEDENCE


@_print.register
def _(e: P.InstantReward) -> tuple[str, int]:
    return f"I={_wrap(e.step, ATOM)}", ITE_PRECEDENCE


@_print.register
def _(e: P.ProbOp) -> tuple[str, int]:
    return f"{_coalition(e.coalition)}P{_query(e.optimum, e.bound)} [ {print_expr(e.path)} ]", ATOM


@_print.register
def _(e: P.RewardOp) -> tuple[str, int]:
    if e.reward is None:
        ref = ""
    elif isinstance(e.reward, int):
        ref = f"{{{e.reward}}}"
    else:
        ref = f'{{"{e.reward}"}}'
    return f"{_coalition(e.coalition)}R{ref}{_query(e.optimum, e.bound)} [ {print_expr(e.objective)} ]", ATOM


@_print.register
def _(e: P.Filter) -> tuple[str, int]:
    states = "" if e.states is None else f", {print_expr(e.states)}"
    return f"filter({e.op}, {print_expr(e.operand)}{states})", ATOM


def print_property(prop: P.Property) -> str:
    """``"name": formula`` (PRISM's named-property syntax) or just the formula."""
    text = print_expr(prop.formula)
    return f'"{prop.name}": {text}' if prop.name else text
