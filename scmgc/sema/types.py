"""Names and types of spec expressions: the symbol table and the expression checker.

Types are ``int``, ``double``, ``bool`` (PRISM's), plus ``robot``, ``robots`` and ``zone`` for
the arguments of warehouse predicates, and ``error`` after a reported problem (so one mistake
gives one diagnostic, not a cascade). What an expression may use depends on where it stands
(:class:`Where`): properties may use ``P``/``R`` operators and labels, costs and rewards may use
predicates that depend on the joint action (``swap``, ``delivered``), forbid rules may use
``does(r, action)``, ranges and limits must be constant.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from scmgc.diagnostics import DiagnosticBag, Span, did_you_mean
from scmgc.ir import props as P
from scmgc.ir.expr import PRISM_FUNCTIONS, Binary, Call, Expr, Ite, LabelRef, Lit, Ref, Unary
from scmgc.syntax.ast import Quantifier
from scmgc.warehouse.model import BUILTIN_PREDICATES
from scmgc.warehouse.predicates import STEP_PREDICATES

NUMERIC = ("int", "double")
ROBOT_ATTRIBUTES = ("x", "y", "load", "heading")
BUILTIN_ZONES = ("goal", "shelf", "corridor")
BUILTIN_LABELS = ("init", "deadlock")


@dataclass(frozen=True)
class Symbol:
    """A declared name: ``kind`` is const, var, formula, label, robot, zone, module, player, reward."""

    name: str
    kind: str
    type: str = "error"
    span: Span | None = None
    owner: str | None = None  # the module of a variable (None: global)


@dataclass(frozen=True)
class Where:
    """What an expression at this place may use."""

    what: str  # shown in messages: "guard", "label `safe`", ...
    constant: bool = False
    labels: bool = False
    operators: bool = False  # P and R
    transition: bool = False  # predicates about this step's actions (delivered, shelf_bump, ...)
    does: bool = False
    robots: frozenset[str] = frozenset()  # robot parameters and quantifier variables in scope


@dataclass
class Scope:
    """Every declared name of the spec, by namespace."""

    idents: dict[str, Symbol] = field(default_factory=dict)  # constants, variables, formulas
    labels: dict[str, Symbol] = field(default_factory=dict)
    robots: dict[str, Symbol] = field(default_factory=dict)
    zones: dict[str, Symbol] = field(default_factory=dict)
    players: list[str] = field(default_factory=list)
    rewards: list[str] = field(default_factory=list)
    warehouse: bool = False

    def declare(self, table: dict[str, Symbol], sym: Symbol, bag: DiagnosticBag, what: str) -> bool:
        old = table.get(sym.name)
        if old is not None and old.kind == "builtin":
            bag.error(f"`{sym.name}` is built into the warehouse layer and cannot be declared again", sym.span,
                      hint=f"use the built-in `{sym.name}` or pick another name", code="duplicate")
            return False
        if old is not None:
            where = f" (first declared at {old.span})" if old.span else ""
            bag.error(f"duplicate {what} `{sym.name}`{where}", sym.span,
                      hint="every name is declared once; rename one of them", code="duplicate")
            return False
        table[sym.name] = sym
        return True


class Checker:
    """Types expressions against a :class:`Scope`, reporting every problem into ``bag``."""

    def __init__(self, scope: Scope, bag: DiagnosticBag, formula_types: dict[str, str] | None = None):
        self.scope = scope
        self.bag = bag
        self.formula_types = formula_types if formula_types is not None else {}

    # --- entry points ---

    def expect(self, e: Expr, wanted: str, where: Where, span: Span | None = None) -> str:
        """Type ``e`` and report if it is not ``wanted`` (``"bool"``, ``"int"``, or ``"number"``)."""
        t = self.type_of(e, where)
        ok = t == "error" or t == wanted or (wanted == "number" and t in NUMERIC) or (wanted == "double" and t in NUMERIC)
        if not ok:
            shown = {"number": "a number"}.get(wanted, f"{'an' if wanted == 'int' else 'a'} {wanted}")
            self.bag.error(f"type error: the {where.what} must be {shown}, but this is {_article(t)}",
                           _span(e) or span, hint=_type_hint(wanted, t), code="type")
        return t

    def type_of(self, e: Expr, where: Where) -> str:
        handler = getattr(self, f"_t_{type(e).__name__}", None)
        if handler is None:
            self.bag.error(f"{type(e).__name__} cannot appear in a {where.what}", _span(e), code="unsupported")
            return "error"
        return handler(e, where)

    # --- nodes ---

    def _t_Lit(self, e: Lit, where: Where) -> str:
        if isinstance(e.value, bool):
            return "bool"
        return "int" if isinstance(e.value, int) else "double"

    def _t_Ref(self, e: Ref, where: Where) -> str:
        name = e.name
        if name in where.robots or name in self.scope.robots:
            return "robot"
        if name in ("others", "all") and self.scope.warehouse:
            return "robots"
        sym = self.scope.idents.get(name)
        if sym is not None:
            if where.constant and sym.kind != "const":
                self.bag.error(f"`{name}` is a {_kind_text(sym.kind)}, but the {where.what} must be constant",
                               e.span, hint="only constants (and literals) may appear here", code="not-constant")
                return "error"
            if sym.kind == "formula":
                return self.formula_types.get(name, "error")
            return sym.type
        if name in self.scope.labels:
            if where.labels:
                return "bool"
            self.bag.error(f"label `{name}` cannot be used in a {where.what}", e.span,
                           hint="labels are for properties and other labels; use a formula in model expressions",
                           code="label-use")
            return "error"
        if name in self.scope.zones or name in BUILTIN_ZONES and self.scope.warehouse:
            return "zone"
        candidates = list(self.scope.idents) + (list(self.scope.labels) if where.labels else []) + list(where.robots)
        if where.robots or self.scope.warehouse:
            candidates += list(self.scope.robots)
        self.bag.error(f"unknown name `{name}`", e.span,
                       hint=did_you_mean(name, candidates) or "declare it as a constant, variable, formula or label",
                       code="unknown-name")
        return "error"

    def _t_LabelRef(self, e: LabelRef, where: Where) -> str:
        if not where.labels:
            self.bag.error(f'a quoted label "{e.name}" cannot be used in a {where.what}', e.span,
                           hint="quoted labels belong in properties", code="label-use")
            return "error"
        if e.name not in self.scope.labels and e.name not in BUILTIN_LABELS:
            self.bag.error(f'unknown label "{e.name}"', e.span,
                           hint=did_you_mean(e.name, list(self.scope.labels) + list(BUILTIN_LABELS))
                           or "declare it with `label`", code="unknown-label")
            return "error"
        return "bool"

    def _t_Unary(self, e: Unary, where: Where) -> str:
        t = self.type_of(e.operand, where)
        if t == "error":
            return t
        if e.op == "!":
            if t != "bool":
                self._op_error("!", "a bool", t, e)
                return "error"
            return "bool"
        if t not in NUMERIC:
            self._op_error("-", "a number", t, e)
            return "error"
        return t

    def _t_Binary(self, e: Binary, where: Where) -> str:
        a, b = self.type_of(e.left, where), self.type_of(e.right, where)
        if "error" in (a, b):
            return "error"
        op = e.op
        if op in ("&", "|", "=>", "<=>"):
            if a != "bool" or b != "bool":
                self._op_error(op, "bool operands", a if a != "bool" else b, e)
                return "error"
            return "bool"
        if op in ("=", "!="):
            if (a in NUMERIC) != (b in NUMERIC) or (a not in NUMERIC and a != b):
                self.bag.error(f"type error: `{op}` compares {_article(a)} with {_article(b)}", e.span,
                               hint="both sides of a comparison must be numbers, or both bools", code="type")
                return "error"
            return "bool"
        if a not in NUMERIC or b not in NUMERIC:
            self._op_error(op, "numbers", a if a not in NUMERIC else b, e)
            return "error"
        if op in ("<", "<=", ">", ">="):
            return "bool"
        if op == "/":
            return "double"
        return "int" if a == b == "int" else "double"

    def _t_Ite(self, e: Ite, where: Where) -> str:
        self.expect(e.cond, "bool", replace(where, what=f"condition of `? :` in a {where.what}"))
        a, b = self.type_of(e.then, where), self.type_of(e.else_, where)
        if "error" in (a, b):
            return "error"
        if a in NUMERIC and b in NUMERIC:
            return "int" if a == b == "int" else "double"
        if a != b:
            self.bag.error(f"type error: the branches of `? :` are {_article(a)} and {_article(b)}", e.span,
                           code="type")
            return "error"
        return a

    def _t_Quantifier(self, e: Quantifier, where: Where) -> str:
        if not self.scope.robots:
            self.bag.error(f"`{e.kind} {e.var}:` ranges over robots, but the spec declares none", e.span,
                           hint="quantifiers belong to the warehouse layer: declare robots with `robot`",
                           code="quantifier")
            return "error"
        if e.other is not None and e.other not in where.robots and e.other not in self.scope.robots:
            self.bag.error(f"`{e.head}:` compares with `{e.other}`, which is no robot", e.span,
                           hint=did_you_mean(e.other, list(self.scope.robots) + list(where.robots))
                           or "write a robot or the variable of an enclosing quantifier: `any r: any s != r: ...`",
                           code="unknown-robot")
            return "error"
        inner = replace(where, robots=where.robots | {e.var})
        self.expect(e.body, "bool", replace(inner, what=f"body of `{e.head}:`"))
        return "bool"

    def _t_Call(self, e: Call, where: Where) -> str:
        if e.func == "attr":
            return self._attribute(e, where)
        if e.func in PRISM_FUNCTIONS:
            return self._prism_function(e, where)
        if e.func == "does":
            return self._does(e, where)
        if e.func == "filter":
            self.bag.error("`filter(...)` is not supported in specs", e.span,
                           hint="write the property without a filter; it is checked in the initial state", code="unsupported")
            return "error"
        pred = BUILTIN_PREDICATES.get(e.func)
        if pred is None:
            self.bag.error(f"unknown function `{e.func}`", e.span,
                           hint=did_you_mean(e.func, list(PRISM_FUNCTIONS) + list(BUILTIN_PREDICATES) + ["does"])
                           or "PRISM functions: min, max, floor, ceil, round, pow, mod, log", code="unknown-function")
            return "error"
        if not self.scope.warehouse:
            self.bag.error(f"predicate `{e.func}` needs the warehouse layer (a layout and robots)", e.span,
                           hint="in the generic layer, write the condition over module variables", code="predicate")
            return "error"
        if e.func in STEP_PREDICATES and not where.transition:
            self.bag.error(f"`{e.func}` depends on the joint action and cannot be used in a {where.what}", e.span,
                           hint="use it in a `cost`, `reward` or `forbid`; in labels use state predicates such as `same_cell`",
                           code="predicate")
            return "error"
        if len(e.args) != len(pred.params):
            self.bag.error(f"`{e.func}` takes {len(pred.params)} argument(s) ({', '.join(pred.params)}), "
                           f"got {len(e.args)}", e.span, hint=pred.doc, code="arity")
            return "error"
        for arg, kind in zip(e.args, pred.params):
            self._predicate_arg(e.func, arg, kind, where)
        return "int" if e.func == "load" else "bool"

    def _predicate_arg(self, func: str, arg: Expr, kind: str, where: Where) -> None:
        t = self.type_of(arg, where)
        if t == "error":
            return
        ok = {"robot": ("robot",), "robots": ("robot", "robots"), "zone": ("zone",), "int": ("int",)}[kind]
        if t not in ok:
            wanted = {"robot": "a robot", "robots": "a robot, `others` or `all`", "zone": "a zone", "int": "an int"}[kind]
            names = list(self.scope.robots) if kind.startswith("robot") else list(self.scope.zones) + list(BUILTIN_ZONES)
            name = arg.name if isinstance(arg, Ref) else ""
            self.bag.error(f"argument of `{func}` must be {wanted}, but this is {_article(t)}", _span(arg),
                           hint=did_you_mean(name, names) if name else None, code="type")

    def _attribute(self, e: Call, where: Where) -> str:
        base, attr = e.args
        assert isinstance(base, Ref) and isinstance(attr, Ref)
        if base.name not in self.scope.robots and base.name not in where.robots:
            self.bag.error(f"`{base.name}.{attr.name}`: `{base.name}` is not a robot", base.span,
                           hint=did_you_mean(base.name, list(self.scope.robots) + list(where.robots))
                           or "attributes `.x`, `.y`, `.load`, `.heading` belong to robots", code="unknown-robot")
            return "error"
        if attr.name not in ROBOT_ATTRIBUTES:
            self.bag.error(f"robots have no attribute `{attr.name}`", attr.span,
                           hint=did_you_mean(attr.name, ROBOT_ATTRIBUTES) or "attributes: x, y, load, heading",
                           code="unknown-attribute")
            return "error"
        return "int"

    def _does(self, e: Call, where: Where) -> str:
        if not where.does:
            self.bag.error(f"`does(robot, action)` can only be used in a forbid rule, not in a {where.what}",
                           e.span, code="does")
            return "error"
        if len(e.args) != 2 or not all(isinstance(a, Ref) for a in e.args):
            self.bag.error("`does` takes a robot and an action: `does(r2, up)`", e.span, code="arity")
            return "error"
        robot = e.args[0].name  # type: ignore[union-attr]
        if robot not in self.scope.robots:
            self.bag.error(f"unknown robot `{robot}`", e.args[0].span,  # type: ignore[union-attr]
                           hint=did_you_mean(robot, self.scope.robots), code="unknown-robot")
            return "error"
        return "bool"

    def _prism_function(self, e: Call, where: Where) -> str:
        arity = PRISM_FUNCTIONS[e.func]
        if (arity is None and len(e.args) < 2) or (arity is not None and len(e.args) != arity):
            wanted = "two or more arguments" if arity is None else f"{arity} argument(s)"
            self.bag.error(f"`{e.func}` takes {wanted}, got {len(e.args)}", e.span, code="arity")
            return "error"
        types = [self.type_of(a, where) for a in e.args]
        if "error" in types:
            return "error"
        for a, t in zip(e.args, types):
            if t not in NUMERIC:
                self._op_error(e.func, "numbers", t, e)
                return "error"
        if e.func in ("floor", "ceil", "round", "mod"):
            return "int"
        if e.func == "log":
            return "double"
        return "int" if all(t == "int" for t in types) else "double"

    # --- rPATL ---

    def _t_ProbOp(self, e: P.ProbOp, where: Where) -> str:
        if not where.operators:
            return self._operator_misplaced("P", e, where)
        self._coalition(e.coalition, e)
        self._bound(e.bound, where, probability=True)
        self._path(e.path, where)
        return "double" if e.bound is None else "bool"

    def _t_RewardOp(self, e: P.RewardOp, where: Where) -> str:
        if not where.operators:
            return self._operator_misplaced("R", e, where)
        self._coalition(e.coalition, e)
        self._bound(e.bound, where, probability=False)
        self._reward_ref(e)
        obj = e.objective
        if isinstance(obj, P.ReachReward):
            self.expect(obj.target, "bool", replace(where, what="target of `F`"))
        elif isinstance(obj, P.CumulativeReward):
            self._step(obj.bound, where, e)
        elif isinstance(obj, P.InstantReward):
            self._step(obj.step, where, e)
        return "double" if e.bound is None else "bool"

    def _operator_misplaced(self, op: str, e: Expr, where: Where) -> str:
        self.bag.error(f"an rPATL `{op}` operator cannot appear in a {where.what}", _span(e),
                       hint="`P` and `R` operators belong to properties", code="operator")
        return "error"

    def _path(self, path: Expr, where: Where) -> None:
        inner = replace(where, what="path formula")
        if isinstance(path, P.Next):
            self.expect(path.operand, "bool", inner)
        elif isinstance(path, P.Until):
            self.expect(path.left, "bool", inner)
            self.expect(path.right, "bool", inner)
            self._step(path.bound, where, path)
        elif isinstance(path, (P.Eventually, P.Globally)):
            self.expect(path.operand, "bool", inner)
            self._step(path.bound, where, path)

    def _step(self, bound: Expr | None, where: Where, node: Expr) -> None:
        if bound is None:
            return
        t = self.type_of(bound, replace(where, what="step bound", constant=True))
        if t not in ("int", "error"):
            self.bag.error(f"a step bound must be an int, but this is {_article(t)}", _span(bound), code="type")
        elif isinstance(bound, Lit) and isinstance(bound.value, int) and bound.value < 0:
            self.bag.error("a step bound cannot be negative", _span(bound), code="range")

    def _bound(self, bound: P.Bound | None, where: Where, probability: bool) -> None:
        if bound is None:
            return
        t = self.type_of(bound.value, replace(where, what="bound", constant=True))
        if t not in NUMERIC and t != "error":
            self.bag.error(f"a bound must be a number, but this is {_article(t)}", _span(bound.value), code="type")
        elif probability and isinstance(bound.value, Lit) and not 0 <= bound.value.value <= 1:
            self.bag.error(f"a probability bound must lie in [0, 1], got {bound.value.value}", _span(bound.value),
                           code="range")

    def _coalition(self, c: P.Coalition | None, e: Expr) -> None:
        if c is None or c.everyone:
            return
        players = self.scope.players
        for p in c.players:
            if isinstance(p, int):
                if not 1 <= p <= len(players):
                    self.bag.error(f"player index {p} is out of range: the game has {len(players)} player(s)",
                                   _span(e), hint="player indices are 1-based, in declaration order", code="unknown-player")
            elif p not in players:
                self.bag.error(f"unknown player `{p}`", _span(e),
                               hint=did_you_mean(p, players) or f"players: {', '.join(players) or 'none'}",
                               code="unknown-player")

    def _reward_ref(self, e: P.RewardOp) -> None:
        rewards = self.scope.rewards
        r = e.reward
        if r is None:
            if not rewards:
                self.bag.error("`R` needs a reward structure, but the spec declares none", e.span,
                               hint='declare one with `rewards "name" ... endrewards`, `reward` or `cost`', code="unknown-reward")
        elif isinstance(r, int):
            if not 1 <= r <= len(rewards):
                self.bag.error(f"reward index {r} is out of range: the spec has {len(rewards)} reward structure(s)",
                               e.span, code="unknown-reward")
        elif r not in rewards:
            self.bag.error(f"unknown reward structure `{r}`", e.span,
                           hint=did_you_mean(r, rewards) or f"reward structures: {', '.join(rewards) or 'none'}",
                           code="unknown-reward")

    # --- messages ---

    def _op_error(self, op: str, wanted: str, got: str, e: Expr) -> None:
        self.bag.error(f"type error: `{op}` needs {wanted}, but got {_article(got)}", _span(e),
                       hint=_type_hint("bool" if "bool" in wanted else "int", got), code="type")


def _span(e: object) -> Span | None:
    return getattr(e, "span", None)


def _article(t: str) -> str:
    return {"int": "an int", "double": "a double", "bool": "a bool", "robot": "a robot", "robots": "a set of robots",
            "zone": "a zone"}.get(t, t)


def _kind_text(kind: str) -> str:
    return {"var": "variable", "formula": "formula", "const": "constant", "builtin": "built-in formula"}.get(kind, kind)


def _type_hint(wanted: str, got: str) -> str | None:
    if wanted == "bool" and got in NUMERIC:
        return "compare the number to get a bool, e.g. `x > 0`"
    if wanted in NUMERIC + ("number",) and got == "bool":
        return "use `b ? 1 : 0` to turn a bool into a number"
    return None

