"""Parse trees of ``grammars/prism.lark`` → game IR nodes, with spans.

:class:`ToIR` turns every rule into an IR node (expressions, properties, declarations). Problems
that are not syntax errors — an unsupported construct, an unknown function — are recorded in
``bag`` with their span and the node is replaced by :data:`INVALID`, so one pass reports them all.
Unsupported constructs carry the diagnostic code ``"unsupported"``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from lark import Token, Transformer, v_args
from lark.tree import Meta

from scmgc.diagnostics import DiagnosticBag, Span
from scmgc.ir import props as P
from scmgc.ir.expr import PRISM_FUNCTIONS, Binary, Call, Expr, Ite, LabelRef, Lit, Primed, Ref, Unary
from scmgc.ir.game import (
    Assignment, BoolType, Command, Constant, Formula, IntType, Label, Module, Player, RewardItem,
    RewardStructure, Update, Variable,
)

#: PRISM's filter operators (``filter(op, prop, states)``).
FILTER_OPS = ("min", "max", "argmin", "argmax", "count", "sum", "avg", "first", "range", "forall",
              "exists", "print", "printall", "state")
PATH_NODES = (P.Next, P.Until, P.Eventually, P.Globally)
#: Model-type keywords PRISM accepts, mapped to the IR's names (None: not supported by scmgc).
MODEL_TYPE_NAMES = {"mdp": "mdp", "nondeterministic": "mdp", "smg": "smg", "csg": "csg"}

INVALID = Ref("<invalid>")


@dataclass(frozen=True)
class Renaming:
    """``module new = base [old=new, ...] endmodule``, resolved once every module is known."""

    name: str
    base: str
    pairs: tuple[tuple[str, str], ...]
    span: Span


@dataclass(frozen=True)
class ModelTypeDecl:
    name: str
    span: Span


@dataclass(frozen=True)
class GlobalDecl:
    variable: Variable


@dataclass(frozen=True)
class InitDecl:
    expr: Expr
    span: Span


@dataclass(frozen=True)
class Skip:
    """A declaration already reported as unsupported."""


@v_args(meta=True)
class ToIR(Transformer):
    def __init__(self, file: str, bag: DiagnosticBag, line_offset: int = 0):
        super().__init__()
        self.file = file
        self.bag = bag
        self.line_offset = line_offset

    # --- helpers ---

    def span(self, meta: Meta | Token) -> Span:
        line = getattr(meta, "line", None)
        if line is None:
            return Span(self.file, 1, 1)
        return Span(self.file, line, meta.column, getattr(meta, "end_line", None), getattr(meta, "end_column", None))

    def unsupported(self, what: str, meta: Meta | Token, hint: str | None = None) -> Expr:
        self.bag.error(f"unsupported: {what}", self.span(meta), hint=hint, code="unsupported")
        return INVALID

    # --- literals and names ---

    def int_lit(self, meta, ch):
        return Lit(int(ch[0]), span=self.span(meta))

    def float_lit(self, meta, ch):
        return Lit(float(ch[0]), span=self.span(meta))

    def true_lit(self, meta, ch):
        return Lit(True, span=self.span(meta))

    def false_lit(self, meta, ch):
        return Lit(False, span=self.span(meta))

    def ref(self, meta, ch):
        return Ref(str(ch[0]), span=self.span(meta))

    def primed_ref(self, meta, ch):
        return Primed(str(ch[0])[:-1], span=self.span(meta))

    def label_ref(self, meta, ch):
        return LabelRef(str(ch[0])[1:-1], span=self.span(meta))

    # --- operators ---

    def _binary(op):  # noqa: N805 - a method factory used in the class body
        def method(self, meta, ch):
            return Binary(op, ch[0], ch[1], span=self.span(meta))
        return method

    implies, iff, or_, and_ = _binary("=>"), _binary("<=>"), _binary("|"), _binary("&")
    eq, ne, lt, le, gt, ge = _binary("="), _binary("!="), _binary("<"), _binary("<="), _binary(">"), _binary(">=")
    add, sub, mul, div = _binary("+"), _binary("-"), _binary("*"), _binary("/")
    del _binary

    def not_(self, meta, ch):
        return Unary("!", ch[0], span=self.span(meta))

    def neg(self, meta, ch):
        return Unary("-", ch[0], span=self.span(meta))

    def ite(self, meta, ch):
        return Ite(ch[0], ch[1], ch[2], span=self.span(meta))

    def func_call(self, meta, ch):
        name, args = str(ch[0]), tuple(ch[1:])
        if name not in PRISM_FUNCTIONS:
            self.bag.error(f"unknown function `{name}`", self.span(meta),
                           hint=f"PRISM's functions are {', '.join(PRISM_FUNCTIONS)}", code="name")
            return INVALID
        arity = PRISM_FUNCTIONS[name]
        if (arity is None and len(args) < 2) or (arity is not None and len(args) != arity):
            expected = "two or more" if arity is None else str(arity)
            self.bag.error(f"`{name}` takes {expected} arguments, not {len(args)}", self.span(meta), code="arity")
            return INVALID
        return Call(name, args, span=self.span(meta))

    # --- rPATL ---

    def everyone(self, meta, ch):
        return P.Coalition(everyone=True)

    def coalition_members(self, meta, ch):
        return P.Coalition(players=tuple(ch))

    def member_name(self, meta, ch):
        return str(ch[0])

    def member_index(self, meta, ch):
        return int(ch[0])

    def coalition_op(self, meta, ch):
        coalition, op = ch
        if op is INVALID:
            return op
        return replace(op, coalition=coalition, span=self.span(meta))

    def nash_coalition(self, meta, ch):
        return self.unsupported("equilibria (Nash) queries `<<p1:p2>>`", meta,
                                hint="scmgc checks zero-sum rPATL: one coalition `<<p1,p2>>` against the rest")

    def multi_objective_coalition(self, meta, ch):
        return self.unsupported("multi-objective queries `<<C>> (R{...}<=v [ C ] & ...)`", meta,
                                hint="scmgc checks one objective per P or R operator; check each objective "
                                     "as its own property")

    def query(self, meta, ch):
        return None

    def _bound(op):  # noqa: N805
        def method(self, meta, ch):
            return P.Bound(op, ch[0])
        return method

    bound_lt, bound_le, bound_gt, bound_ge = _bound("<"), _bound("<="), _bound(">"), _bound(">=")
    del _bound

    def optimum(self, meta, ch):
        return str(ch[0])

    def prob_op(self, meta, ch):
        keyword, bound, path = str(ch[0]), ch[1], ch[2]
        if path is INVALID:
            return INVALID
        if not isinstance(path, PATH_NODES):
            return self.unsupported("a state formula directly under P", meta,
                                    hint="P needs a path formula: `X`, `U`, `F` or `G`, e.g. `P=? [ F goal ]`")
        return P.ProbOp(path, optimum=_optimum(keyword), bound=bound, span=self.span(meta))

    def reward_op(self, meta, ch):
        keyword, rest = str(ch[0]), ch[1:]
        objective = rest[-1]
        bound = rest[-2]
        reward: str | int | None = None
        optimum = _optimum(keyword)
        for item in rest[:-2]:
            if isinstance(item, _RewardRef):
                reward = item.value
            elif isinstance(item, str):
                optimum = item
        if objective is INVALID or reward is INVALID:
            return INVALID
        return P.RewardOp(objective, reward=reward, optimum=optimum, bound=bound, span=self.span(meta))

    def reward_name(self, meta, ch):
        return _RewardRef(str(ch[0])[1:-1])

    def reward_index(self, meta, ch):
        return _RewardRef(int(ch[0]))

    def reward_ratio(self, meta, ch):
        self.unsupported("ratio rewards `R{\"a\"}/{\"b\"}`", meta)
        return _RewardRef(INVALID)

    def filter_op(self, meta, ch):
        name, operand = ch[0], ch[1]
        states = ch[2] if len(ch) > 2 else None
        if name not in FILTER_OPS:
            self.bag.error(f"unknown filter `{name}`", self.span(meta), hint=f"filters: {', '.join(FILTER_OPS)}",
                           code="name")
            return INVALID
        return P.Filter(name, operand, states)

    def filter_name(self, meta, ch):
        return str(ch[0])

    # --- path formulas ---

    def _state(self, e: Expr, meta: Meta) -> Expr:
        if isinstance(e, PATH_NODES):
            return self.unsupported("a temporal operator nested in a path formula (LTL)", meta,
                                    hint="rPATL allows one temporal operator under each P; nest P operators instead")
        return e

    def temporal(self, meta, ch):
        op, operand = str(ch[0]), ch[-1]
        bound = ch[1] if len(ch) == 3 else None
        operand = self._state(operand, meta)
        if operand is INVALID or bound is INVALID:
            return INVALID
        if op == "X":
            if bound is not None:
                return self.unsupported("a step bound on `X`", meta)
            return P.Next(operand)
        return (P.Eventually if op == "F" else P.Globally)(operand, bound)

    def until(self, meta, ch):
        left, right = self._state(ch[0], meta), self._state(ch[-1], meta)
        bound = ch[1] if len(ch) == 3 else None
        if INVALID in (left, right) or bound is INVALID:
            return INVALID
        return P.Until(left, right, bound)

    def weak_until(self, meta, ch):
        return self.unsupported("the weak until operator `W`", meta, hint="write `a U b | G a` as two properties")

    def step_le(self, meta, ch):
        return ch[0]

    def step_other(self, meta, ch):
        return self.unsupported("step bounds other than `<=k`", meta, hint="rPATL has `F<=k`, `U<=k`, `G<=k`, `C<=k`")

    # --- reward objectives ---

    def _reach(variant):  # noqa: N805
        def method(self, meta, ch):
            target = self._state(ch[-1], meta)
            return INVALID if target is INVALID else P.ReachReward(target, variant)
        return method

    reach_inf, reach_zero, reach_cumul = _reach("inf"), _reach("zero"), _reach("cumul")
    del _reach

    def cumulative(self, meta, ch):
        bound = ch[-1] if ch and not isinstance(ch[-1], Token) else None
        return INVALID if bound is INVALID else P.CumulativeReward(bound)

    def instant(self, meta, ch):
        return P.InstantReward(ch[-1])

    def steady_reward(self, meta, ch):
        return self.unsupported("long-run average rewards `S`", meta)

    def unsupported_multi(self, meta, ch):
        return self.unsupported("multi-objective queries `multi(...)`", meta)

    def unsupported_steady(self, meta, ch):
        return self.unsupported("steady-state probabilities `S`", meta)

    def unsupported_quantifier(self, meta, ch):
        return self.unsupported(f"the path quantifier `{ch[0]}` (CTL)", meta, hint="use `P>=1 [...]` / `P>0 [...]`")

    # --- properties files ---

    def named_property(self, meta, ch):
        return P.Property(ch[1], name=str(ch[0])[1:-1], span=self.span(meta))

    def anonymous_property(self, meta, ch):
        return P.Property(ch[0], span=self.span(meta))

    def props_item(self, meta, ch):
        return ch[0]

    # --- declarations ---

    def model(self, meta, ch):
        return ch

    def model_type(self, meta, ch):
        return ModelTypeDecl(str(ch[0]), self.span(meta))

    def const_type(self, meta, ch):
        return {"int": "int", "bool": "bool"}.get(str(ch[0]), "double")

    def const_decl(self, meta, ch):
        typed = not isinstance(ch[0], Token)  # `const k = 1;` is an int, as in PRISM
        kind, rest = (ch[0], ch[1:]) if typed else ("int", ch)
        name, value = str(rest[0]), (rest[1] if len(rest) > 1 else None)
        return Constant(name, kind, value, span=self.span(meta))

    def int_type(self, meta, ch):
        return IntType(ch[0], ch[1])

    def bool_type(self, meta, ch):
        return BoolType()

    def unbounded_int_type(self, meta, ch):
        self.unsupported("unbounded `int` variables", meta, hint="give the variable a range, e.g. `x : [0..10];`")
        return None

    def clock_type(self, meta, ch):
        self.unsupported("clocks (probabilistic timed models)", meta)
        return None

    def var_decl(self, meta, ch):
        name, vtype = str(ch[0]), ch[1]
        init = ch[2] if len(ch) > 2 else None
        if vtype is None:
            return Skip()
        return Variable(name, vtype, init, span=self.span(meta))

    def global_decl(self, meta, ch):
        return ch[0] if isinstance(ch[0], Skip) else GlobalDecl(ch[0])

    def formula_decl(self, meta, ch):
        return Formula(str(ch[0]), ch[1], span=self.span(meta))

    def label_decl(self, meta, ch):
        return Label(str(ch[0])[1:-1], ch[1], span=self.span(meta))

    def module_decl(self, meta, ch):
        name = str(ch[0])
        variables = tuple(c for c in ch[1:] if isinstance(c, Variable))
        commands = tuple(c for c in ch[1:] if isinstance(c, Command))
        return Module(name, variables, commands, span=self.span(meta))

    def renaming(self, meta, ch):
        return (str(ch[0]), str(ch[1]))

    def renamed_module(self, meta, ch):
        return Renaming(str(ch[0]), str(ch[1]), tuple(ch[2:]), self.span(meta))

    def action_list(self, meta, ch):
        return tuple(str(c) for c in ch)

    def command(self, meta, ch):
        actions, guard, updates = ch
        span = self.span(meta)
        return Command(actions, guard, updates, origin=f"{self.file}:{span.line}", span=span)

    def stay(self, meta, ch):
        return (Update(Lit(1)),)

    def updates(self, meta, ch):
        return tuple(ch)

    def prob_update(self, meta, ch):
        return Update(ch[0], ch[1])

    def plain_update(self, meta, ch):
        return Update(Lit(1), ch[0])

    def no_assignment(self, meta, ch):
        return ()

    def assignment_list(self, meta, ch):
        return tuple(ch)

    def assignment(self, meta, ch):
        return Assignment(str(ch[0])[:-1], ch[1])

    def player_decl(self, meta, ch):
        modules = tuple(m for kind, m in ch[1:] if kind == "module")
        actions = tuple(a for kind, a in ch[1:] if kind == "action")
        return Player(str(ch[0]), modules, actions, span=self.span(meta))

    def player_module(self, meta, ch):
        return ("module", str(ch[0]))

    def player_action(self, meta, ch):
        return ("action", str(ch[0]))

    def rewards_decl(self, meta, ch):
        name = str(ch[0])[1:-1] if ch and isinstance(ch[0], Token) else ""
        items = tuple(c for c in ch if isinstance(c, RewardItem))
        return RewardStructure(name, items, span=self.span(meta))

    def state_reward(self, meta, ch):
        return RewardItem(ch[0], ch[1])

    def action_reward(self, meta, ch):
        return RewardItem(ch[1], ch[2], actions=ch[0])

    def init_decl(self, meta, ch):
        return InitDecl(ch[0], self.span(meta))

    def system_decl(self, meta, ch):
        self.unsupported("`system ... endsystem` process algebra", meta,
                         hint="scmgc composes all modules in parallel, PRISM's default")
        return Skip()


@dataclass(frozen=True)
class _RewardRef:
    value: object


def _optimum(keyword: str) -> str | None:
    return {"Pmin": "min", "Pmax": "max", "Rmin": "min", "Rmax": "max"}.get(keyword)
