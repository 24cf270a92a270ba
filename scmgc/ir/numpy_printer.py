"""Printing IR expressions as vectorised numpy code over a state matrix (the gym backend's
expressions), with the semantics of :mod:`scmgc.ir.operators` (PRISM's).

A variable is a column of a matrix named by the caller (``S[:, 3]``; a boolean one compared with
0), a constant its folded value, a formula or label its body inlined. Operators print as numpy
calls, so the code is exact for arrays and scalars alike; the functions PRISM has beyond numpy's
(``floor`` returning an int, integer ``pow``, ``mod``) are called from the runtime module ``rt``
(:mod:`scmgc.envs.generated`), which takes them from the verifier's compiler.

Names never reach the code: columns are indices, constants are values (``repr``), so any name a
model may have is safe.

>>> from scmgc.ir.expr import Binary, Lit, Ref, Unary
>>> p = NumpyPrinter({"x": 0, "ok": 1}, constants={"k": 2}, booleans=frozenset({"ok"}))
>>> p.print(Binary("&", Binary("<", Ref("x"), Ref("k")), Unary("!", Ref("ok"))))
'np.logical_and(np.less(S[:, 0], 2), np.logical_not(np.not_equal(S[:, 1], 0)))'
"""

from __future__ import annotations

from functools import singledispatchmethod
from typing import Mapping

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.ir.expr import Binary, Call, Expr, Ite, LabelRef, Lit, Ref, Unary

BINARY = {
    "+": "np.add", "-": "np.subtract", "*": "np.multiply", "/": "np.true_divide",
    "=": "np.equal", "!=": "np.not_equal", "<": "np.less", "<=": "np.less_equal",
    ">": "np.greater", ">=": "np.greater_equal",
    "&": "np.logical_and", "|": "np.logical_or", "=>": "rt.implies", "<=>": "np.equal",
}
UNARY = {"!": "np.logical_not", "-": "np.negative"}
#: Calls: the runtime's implementation of each PRISM function (scmgc.ir.operators.CALLS).
CALLS = {"min": "rt.min", "max": "rt.max", "floor": "rt.floor", "ceil": "rt.ceil", "round": "rt.round",
         "pow": "rt.pow", "mod": "rt.mod", "log": "rt.log"}


class NumpyPrinter:
    """Prints expressions over the state matrix ``matrix`` (columns by variable name)."""

    def __init__(self, columns: Mapping[str, int], constants: Mapping[str, int | float | bool] | None = None,
                 formulas: Mapping[str, Expr] | None = None, labels: Mapping[str, Expr] | None = None,
                 booleans: frozenset[str] = frozenset(), matrix: str = "S"):
        if not matrix.isidentifier():
            raise ValueError(f"matrix name {matrix!r} is not an identifier")
        self.columns, self.constants = dict(columns), dict(constants or {})
        self.formulas, self.labels = dict(formulas or {}), dict(labels or {})
        self.booleans, self.matrix = booleans, matrix
        self._expanding: set[str] = set()

    def over(self, matrix: str) -> "NumpyPrinter":
        """The same printer over another matrix name."""
        return NumpyPrinter(self.columns, self.constants, self.formulas, self.labels, self.booleans, matrix)

    @singledispatchmethod
    def print(self, e: Expr) -> str:
        raise SpecError(Diagnostic(f"the gym backend cannot print the IR node {type(e).__name__} as numpy code",
                                   getattr(e, "span", None)))

    @print.register
    def _(self, e: Lit) -> str:
        return repr(e.value)

    @print.register
    def _(self, e: Ref) -> str:
        if e.name in self.columns:
            column = f"{self.matrix}[:, {self.columns[e.name]}]"
            return f"np.not_equal({column}, 0)" if e.name in self.booleans else column
        if e.name in self.constants:
            return repr(self.constants[e.name])
        if e.name in self.formulas:
            return self._inline("formula " + e.name, self.formulas[e.name], e)
        raise SpecError(Diagnostic(f"unknown name `{e.name}`", e.span, hint="declare it as a variable, constant or formula"))

    @print.register
    def _(self, e: LabelRef) -> str:
        if e.name not in self.labels:
            raise SpecError(Diagnostic(f'unknown label "{e.name}"', e.span))
        return self._inline("label " + e.name, self.labels[e.name], e)

    @print.register
    def _(self, e: Unary) -> str:
        return f"{UNARY[e.op]}({self.print(e.operand)})"

    @print.register
    def _(self, e: Binary) -> str:
        return f"{BINARY[e.op]}({self.print(e.left)}, {self.print(e.right)})"

    @print.register
    def _(self, e: Ite) -> str:
        return f"np.where({self.print(e.cond)}, {self.print(e.then)}, {self.print(e.else_)})"

    @print.register
    def _(self, e: Call) -> str:
        if e.func not in CALLS:
            raise SpecError(Diagnostic(f"unknown function `{e.func}`", e.span, hint=f"functions: {', '.join(CALLS)}"))
        return f"{CALLS[e.func]}({', '.join(self.print(a) for a in e.args)})"

    def _inline(self, key: str, body: Expr, at: Expr) -> str:
        if key in self._expanding:
            raise SpecError(Diagnostic(f"{key} is defined in terms of itself", getattr(at, "span", None)))
        self._expanding.add(key)
        try:
            return self.print(body)
        finally:
            self._expanding.discard(key)
