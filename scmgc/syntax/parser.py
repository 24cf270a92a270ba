"""Text to AST: the Lark LALR parser of ``grammars/scmg.lark`` and the transformer into
:mod:`scmgc.syntax.ast` nodes. Syntax errors become :class:`SpecError` via
:mod:`scmgc.syntax.errors`; includes are resolved by :mod:`scmgc.syntax.includes`.

>>> spec = parse_text('scmg demo\\nconst int n = 3;\\nlabel done = n > 2\\n', "demo.scmg")
>>> spec.name, [type(i).__name__ for i in spec.items]
('demo', ['ConstDecl', 'LabelDecl'])
>>> str(spec.items[1].span)
'demo.scmg:3:1'
"""

from __future__ import annotations

import math
import re

from lark import Token, Transformer, v_args
from lark.exceptions import UnexpectedInput, VisitError

from scmgc.diagnostics import SOURCES, Span, SpecError
from scmgc.ir import props as P
from scmgc.ir.expr import Binary, Call, Expr, Ite, LabelRef, Lit, Ref, Unary
from scmgc.syntax import ast as A
from scmgc.syntax.grammar import lark_parser
from scmgc.syntax.limits import MAX_EXPR_DEPTH, balance_chains, deepest_beyond, node_position

PRISM_INT_MAX = 2**31 - 1


class _Offset:
    """Where the parsed text sits in its file: YAML strings start mid-line, the DSL at 1:1."""

    def __init__(self, file: str, line: int = 1, column: int = 1):
        self.file, self.line, self.column = file, line, column

    def span(self, line: int, column: int, end_line: int | None = None, end_column: int | None = None) -> Span:
        def col(ln: int | None, c: int | None) -> int | None:
            return None if c is None else (c + self.column - 1 if ln == 1 else c)

        return Span(self.file, line + self.line - 1, col(line, column),  # type: ignore[arg-type]
                    None if end_line is None else end_line + self.line - 1, col(end_line, end_column))


def _unquote(token: str) -> str:
    return token[1:-1]


@v_args(meta=True)
class _ToAst(Transformer):
    """Parse tree to AST. Each rule handler gets the node's meta (positions) and its children."""

    def __init__(self, where: _Offset, source: str):
        super().__init__()
        self.where = where
        self.lines = source.splitlines()

    def _span(self, meta) -> Span | None:
        if getattr(meta, "empty", True):
            return None
        return self.where.span(meta.line, meta.column, meta.end_line, meta.end_column)

    def _tok_span(self, tok: Token) -> Span:
        return self.where.span(tok.line, tok.column, tok.end_line, tok.end_column)

    # --- start symbols ---

    def start(self, meta, children):
        name = None
        items = []
        for c in children:
            if isinstance(c, tuple) and c and c[0] == "header":
                name = c[1]
            else:
                items.append(c)
        return A.Spec(name, tuple(items), self.where.file, span=self._span(meta))

    def expr_only(self, meta, children):
        return children[0]

    prop_only = command_only = reward_item_only = expr_only

    def header(self, meta, children):
        return ("header", str(children[0]))

    # --- constants, targets, include ---

    def const_decl(self, meta, children):
        ctype = None
        if isinstance(children[0], tuple) and children[0][0] == "type":
            ctype = children.pop(0)[1]
        name = str(children[0])
        value = children[1] if len(children) > 1 else None
        return A.ConstDecl(name, ctype, value, span=self._span(meta))

    def const_type(self, meta, children):
        return ("type", str(children[0]))

    def targets(self, meta, children):
        return A.TargetsDecl(tuple(str(c) for c in children), span=self._span(meta))

    def include(self, meta, children):
        return A.IncludeDecl(_unquote(children[0]), span=self._span(meta))

    # --- warehouse layer ---

    def layout(self, meta, children):
        name = str(children[0]) if len(children) == 2 else None
        body = children[-1]
        if isinstance(body, Token):  # the triple-quoted grid
            # `//` comments may follow grid rows (no grid character is a `/`); blanking them
            # keeps the columns of the rest, so grid errors still point at the right character.
            text = re.sub(r"//[^\n]*", lambda m: " " * len(m.group()), str(body)[3:-3])
            return A.LayoutGrid(name, text, self.where.span(body.line, body.column + 3), span=self._span(meta))
        return A.LayoutParametric(name, body, span=self._span(meta))

    def parametric(self, meta, children):
        return tuple(children)

    def named_arg(self, meta, children):
        return (str(children[0]), children[1])

    def zone(self, meta, children):
        return A.ZoneDecl(str(children[0]), children[1], span=self._span(meta))

    def zone_cells(self, meta, children):
        return tuple(children)

    def cell_range(self, meta, children):
        return A.CellRange(children[0], children[1] if len(children) > 1 else None, span=self._span(meta))

    def cell(self, meta, children):
        return A.Cell(children[0], children[1], span=self._span(meta))

    def robot(self, meta, children):
        opts: dict[str, object] = {}
        for key, value in children[1:]:
            opts[key] = value
        return A.RobotDecl(str(children[0]), opts.get("start"), opts.get("facing"), opts.get("capacity"),
                           span=self._span(meta))

    def robot_at(self, meta, children):
        c = children[0]
        return ("start", c if isinstance(c, A.Cell) else str(c))

    def robot_facing(self, meta, children):
        return ("facing", str(children[0]))

    def robot_capacity(self, meta, children):
        return ("capacity", children[0])

    def kinematics(self, meta, children):
        return A.KinematicsDecl(str(children[0]), span=self._span(meta))

    def player_decl(self, meta, children):
        return A.PlayerDecl(str(children[0]), tuple(str(c) for c in children[1:]), span=self._span(meta))

    def shelves(self, meta, children):
        return A.ShelvesDecl(children[0], span=self._span(meta))

    def requests(self, meta, children):
        return A.RequestsDecl(children[0], str(children[1]) if len(children) > 1 else None, span=self._span(meta))

    def param(self, meta, children):
        return ("param", str(children[0]))

    def cost(self, meta, children):
        name = str(children[0])
        rest = children[1:]
        param = rest.pop(0)[1] if rest and isinstance(rest[0], tuple) else None
        expr = rest[0] if len(rest) == 2 else None
        return A.CostDecl(name, param, expr, rest[-1], span=self._span(meta))

    def reward(self, meta, children):
        name = str(children[0])
        rest = children[1:]
        param = rest.pop(0)[1] if rest and isinstance(rest[0], tuple) else None
        scope = str(rest[2]) if len(rest) > 2 else None
        return A.RewardDecl(name, param, rest[0], rest[1], scope, span=self._span(meta))

    def reward_scope(self, meta, children):
        return str(children[0])

    def discount(self, meta, children):
        return A.DiscountDecl(children[0], span=self._span(meta))

    def abstraction(self, meta, children):
        keep = tuple(n for kind, names in children if kind == "keep" for n in names)
        drop = tuple(n for kind, names in children if kind == "drop" for n in names)
        return A.AbstractionDecl(keep, drop, span=self._span(meta))

    def keep_clause(self, meta, children):
        return ("keep", tuple(str(c) for c in children))

    def drop_clause(self, meta, children):
        return ("drop", tuple(str(c) for c in children))

    def forbid(self, meta, children):
        span = self._span(meta)
        bound = children.pop(0) if isinstance(children[0], tuple) else None
        if bound is not None and bound[1] != str(children[0]):
            raise SpecError(f"`forbid all {bound[1]}:` binds `{bound[1]}`, but the rule names `{children[0]}`",
                            span, hint=f"write `forbid all {bound[1]}: {bound[1]}.{children[1]} when ...`")
        return A.ForbidDecl(str(children[0]), str(children[1]), children[2], self._trailing_comment(meta),
                            span=span, for_all=bound is not None)

    def forbid_all(self, meta, children):
        return ("all", str(children[0]))

    def _trailing_comment(self, meta) -> str | None:
        """The ``// ...`` comment after a forbid rule on its last line: refinement writes the
        counterexample it came from there, so it is kept with the rule."""
        if getattr(meta, "empty", True) or meta.end_line > len(self.lines):
            return None
        rest = self.lines[meta.end_line - 1][meta.end_column - 1:]
        head, sep, comment = rest.partition("//")
        if sep and head.strip(" \t;") == "":
            return comment.strip() or None
        return None

    def train(self, meta, children):
        named = bool(children) and not isinstance(children[0], A.TrainEntry)
        algorithm = str(children[0]) if named else None
        return A.TrainDecl(algorithm, A.TrainBlock(tuple(children[1:] if named else children)), span=self._span(meta))

    def train_entry(self, meta, children):
        return A.TrainEntry(str(children[0]), children[1], span=self._span(meta))

    def t_int(self, meta, c):
        return int(c[0])

    def t_float(self, meta, c):
        return float(c[0])

    def t_neg_int(self, meta, c):
        return -int(c[0])

    def t_neg_float(self, meta, c):
        return -float(c[0])

    def t_true(self, meta, c):
        return True

    def t_false(self, meta, c):
        return False

    def t_name(self, meta, c):
        return str(c[0])

    def t_string(self, meta, c):
        return _unquote(c[0])

    def t_list(self, meta, c):
        return tuple(c)

    def t_dict(self, meta, c):
        return A.TrainBlock(tuple(c))

    # --- labels, formulas, properties ---

    def label(self, meta, children):
        tok = children[0]
        quoted = tok.type == "STRING"
        return A.LabelDecl(_unquote(tok) if quoted else str(tok), children[1], quoted, span=self._span(meta))

    def formula(self, meta, children):
        return A.FormulaDecl(str(children[0]), children[1], span=self._span(meta))

    def property(self, meta, children):
        tag = children[0]
        name = None
        rest = children[1:]
        if isinstance(rest[0], tuple) and rest[0][0] == "name":
            name = rest.pop(0)[1]
        expect = rest[1] if len(rest) > 1 else None
        return A.PropertyDecl(tag, name, rest[0], expect, span=self._span(meta))

    def prop_tag(self, meta, children):
        return str(children[0])

    def prop_name(self, meta, children):
        tok = children[0]
        return ("name", _unquote(tok) if tok.type == "STRING" else str(tok))

    def expect_value(self, meta, children):
        text = "".join(str(c) for c in children)
        if text in ("true", "false"):
            return text == "true"
        return float(text)

    # --- generic layer ---

    def module(self, meta, children):
        variables = tuple(c for c in children[1:] if isinstance(c, A.VarDecl))
        commands = tuple(c for c in children[1:] if isinstance(c, A.CommandDecl))
        return A.ModuleDecl(str(children[0]), variables, commands, span=self._span(meta))

    def renamed_module(self, meta, children):
        return A.RenamedModuleDecl(str(children[0]), str(children[1]), tuple(children[2:]), span=self._span(meta))

    def renaming(self, meta, children):
        return (str(children[0]), str(children[1]))

    def global_decl(self, meta, children):
        return A.GlobalDecl(children[0], span=self._span(meta))

    def var_decl(self, meta, children):
        init = children[2] if len(children) > 2 else None
        return A.VarDecl(str(children[0]), children[1], init, span=self._span(meta))

    def int_type(self, meta, children):
        return A.IntRange(children[0], children[1])

    def bool_type(self, meta, children):
        return "bool"

    def init_block(self, meta, children):
        return A.InitDecl(children[0], span=self._span(meta))

    def player_block(self, meta, children):
        return A.PlayerBlock(str(children[0]), tuple(children[1:]), span=self._span(meta))

    def player_module(self, meta, children):
        return ("module", str(children[0]))

    def player_action(self, meta, children):
        return ("action", str(children[0]))

    def command(self, meta, children):
        actions: tuple[str, ...] = ()
        if isinstance(children[0], tuple) and children[0] and children[0][0] == "actions":
            actions = children.pop(0)[1]
        return A.CommandDecl(actions, children[0], children[1], span=self._span(meta))

    def action_list(self, meta, children):
        return ("actions", tuple(str(c) for c in children))

    def updates(self, meta, children):
        if len(children) == 1 and isinstance(children[0], tuple) and children[0][0] == "assigns":
            return (A.UpdateDecl(None, children[0][1], span=self._span(meta)),)
        return tuple(children)

    def prob_update(self, meta, children):
        return A.UpdateDecl(children[0], children[1][1], span=self._span(meta))

    def assignments(self, meta, children):
        return ("assigns", tuple(children))

    def no_assignment(self, meta, children):
        return ("assigns", ())

    def assignment(self, meta, children):
        return A.AssignDecl(str(children[0])[:-1], children[1], span=self._span(meta))

    def reward_actions(self, meta, children):
        return ("actions", children[0][1] if children else ())

    def rewards_block(self, meta, children):
        return A.RewardsBlock(_unquote(children[0]), tuple(children[1:]), span=self._span(meta))

    def reward_item(self, meta, children):
        actions = children.pop(0)[1] if isinstance(children[0], tuple) else None
        return A.RewardItemDecl(actions, children[-2], children[-1], span=self._span(meta))

    # --- expressions ---

    def _quant(self, kind, meta, children):
        among = children[1] if len(children) == 3 else None
        return A.Quantifier(kind, str(children[0]), children[-1], span=self._span(meta),
                            relation=None if among is None else among[0], other=None if among is None else among[1])

    def quant_among(self, meta, children):
        return (str(children[0]), str(children[1]))

    def any_quant(self, meta, children):
        return self._quant("any", meta, children)

    def all_quant(self, meta, children):
        return self._quant("all", meta, children)

    def ite_expr(self, meta, c):
        return Ite(c[0], c[1], c[2], span=self._span(meta))

    def _bin(op):  # noqa: N805 - a handler factory used only in this class body
        def handler(self, meta, c):
            return Binary(op, c[0], c[1], span=self._span(meta))
        return handler

    implies = _bin("=>")
    iff_expr = _bin("<=>")
    or_op = _bin("|")
    and_op = _bin("&")
    eq_op = _bin("=")
    ne_op = _bin("!=")
    lt_op = _bin("<")
    le_op = _bin("<=")
    gt_op = _bin(">")
    ge_op = _bin(">=")
    add_op = _bin("+")
    sub_op = _bin("-")
    mul_op = _bin("*")
    div_op = _bin("/")
    del _bin

    def not_op(self, meta, c):
        return Unary("!", c[0], span=self._span(meta))

    def negate(self, meta, c):
        if isinstance(c[0], Lit) and not isinstance(c[0].value, bool):
            return Lit(-c[0].value, span=self._span(meta))
        return Unary("-", c[0], span=self._span(meta))

    def int_lit(self, meta, c):
        value = int(c[0])
        if value > PRISM_INT_MAX:
            raise SpecError(f"integer {c[0]} is too large: PRISM integers are 32-bit", self._tok_span(c[0]))
        return Lit(value, span=self._tok_span(c[0]))

    def float_lit(self, meta, c):
        value = float(c[0])
        if not math.isfinite(value):
            raise SpecError(f"number {c[0]} is too large for a double", self._tok_span(c[0]))
        return Lit(value, span=self._tok_span(c[0]))

    def true_lit(self, meta, c):
        return Lit(True, span=self._span(meta))

    def false_lit(self, meta, c):
        return Lit(False, span=self._span(meta))

    def name_ref(self, meta, c):
        return Ref(str(c[0]), span=self._tok_span(c[0]))

    def all_ref(self, meta, c):
        return Ref("all", span=self._span(meta))

    def label_ref(self, meta, c):
        return LabelRef(_unquote(c[0]), span=self._tok_span(c[0]))

    def attribute(self, meta, c):
        return Call("attr", (Ref(str(c[0]), span=self._tok_span(c[0])), Ref(str(c[1]), span=self._tok_span(c[1]))),
                    span=self._span(meta))

    def call(self, meta, c):
        return Call(c[0], tuple(c[1:]), span=self._span(meta))

    def func_name(self, meta, c):
        return str(c[0])

    # --- rPATL ---

    def prob_op(self, meta, c):
        coalition = c.pop(0) if isinstance(c[0], P.Coalition) else None
        op, (kind, query), path = c
        optimum = query if kind == "opt" and query is not None else {"Pmin": "min", "Pmax": "max"}.get(op)
        bound = query if kind == "bound" else None
        return P.ProbOp(path, coalition, optimum, bound, span=self._span(meta))

    def reward_op(self, meta, c):
        coalition = c.pop(0) if isinstance(c[0], P.Coalition) else None
        op = c.pop(0)
        reward = c.pop(0)[1] if isinstance(c[0], tuple) and c[0][0] == "reward" else None
        query, objective = c
        implied = {"Rmin": "min", "Rmax": "max"}.get(op)
        optimum = query[1] if query[0] == "opt" and query[1] is not None else implied
        bound = query[1] if query[0] == "bound" else None
        return P.RewardOp(objective, reward, coalition, optimum, bound, span=self._span(meta))

    def p_op(self, meta, c):
        return str(c[0])

    r_op = p_op

    def coalition(self, meta, c):
        if c and c[0] == "*":
            return P.Coalition((), everyone=True)
        return P.Coalition(tuple(c))

    def star(self, meta, c):
        return "*"

    def coalition_name(self, meta, c):
        return str(c[0])

    def coalition_index(self, meta, c):
        return int(c[0])

    def reward_ref(self, meta, c):
        tok = c[0]
        value: str | int = _unquote(tok) if tok.type == "STRING" else int(tok) if tok.type == "INT" else str(tok)
        return ("reward", value)

    def query_value(self, meta, c):
        return ("opt", None)

    def query_min(self, meta, c):
        return ("opt", "min")

    def query_max(self, meta, c):
        return ("opt", "max")

    def _bound(op):  # noqa: N805
        def handler(self, meta, c):
            return ("bound", P.Bound(op, c[0]))
        return handler

    bound_lt = _bound("<")
    bound_le = _bound("<=")
    bound_gt = _bound(">")
    bound_ge = _bound(">=")
    del _bound

    def next_path(self, meta, c):
        return P.Next(c[0])

    def until_path(self, meta, c):
        if len(c) == 3:
            return P.Until(c[0], c[2], c[1][1])
        return P.Until(c[0], c[1])

    def eventually_path(self, meta, c):
        return P.Eventually(c[-1], c[0][1] if len(c) == 2 else None)

    def globally_path(self, meta, c):
        return P.Globally(c[-1], c[0][1] if len(c) == 2 else None)

    def step_bound(self, meta, c):
        return ("step", c[0])

    def reach_objective(self, meta, c):
        return P.ReachReward(c[0])

    def cumulative_objective(self, meta, c):
        return P.CumulativeReward(c[0][1] if c else None)

    def instant_objective(self, meta, c):
        return P.InstantReward(c[0])


def parse_text(text: str, file: str = "<spec>", start: str = "start", line: int = 1, column: int = 1):
    """Parse ``text`` (a whole spec, or with ``start`` one expression/property/command) into AST.

    ``line``/``column`` say where ``text`` begins in ``file`` (YAML strings start mid-file), so
    spans and syntax errors point into the file. Raises :class:`SpecError` on a syntax error."""
    from scmgc.syntax.errors import syntax_diagnostic

    if start == "start" and line == 1 and column == 1:
        SOURCES.add(file, text)
    where = _Offset(file, line, column)
    try:
        tree = lark_parser().parse(text, start=start)
    except UnexpectedInput as err:
        raise SpecError(syntax_diagnostic(err, text, where.span, start)) from None
    tree = _bounded_depth(balance_chains(tree), where)
    try:
        return _ToAst(where, text).transform(tree)
    except VisitError as err:  # a handler failed on a tree the grammar allowed: a front-end bug
        if isinstance(err.orig_exc, SpecError):
            raise err.orig_exc from None
        raise


def _bounded_depth(tree, where: _Offset):
    """``tree``, or a :class:`SpecError` at the first node nested more than
    :data:`~scmgc.syntax.limits.MAX_EXPR_DEPTH` levels deep."""
    deep = deepest_beyond(tree)
    if deep is None:
        return tree
    line, column, _ = node_position(deep) or (1, 1, 0)
    raise SpecError(f"expression nested more than {MAX_EXPR_DEPTH} levels deep", where.span(line, column),
                    hint="scmgc refuses deeper nesting; simplify the expression (`!!e` is `e`, "
                         "a long `|` or `&` chain needs no parentheses)")


def parse_expression(text: str, file: str = "<expr>", line: int = 1, column: int = 1) -> Expr:
    return parse_text(text, file, "expr_only", line, column)


def parse_property(text: str, file: str = "<property>", line: int = 1, column: int = 1) -> Expr:
    return parse_text(text, file, "prop_only", line, column)


__all__ = ["parse_text", "parse_expression", "parse_property"]
