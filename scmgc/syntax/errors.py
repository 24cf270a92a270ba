"""Syntax errors a person understands: Lark's ``UnexpectedInput`` is matched against a table of
example mistakes, then reported with what was expected and a hint.

The matching is ``UnexpectedInput.match_examples``'s idea (an error in the same LALR state as an
example gets the example's message; the offending token type breaks ties), keyed by the LALR
state number alone: Lark's own method also compares stack depths, so an example would only match
errors at the same nesting depth and after the same number of earlier declarations.

>>> from scmgc.syntax.parser import parse_text
>>> from scmgc.diagnostics import SpecError
>>> try:
...     parse_text("scmg m\\nmodule a\\n  [go] true (x'=1);\\nendmodule\\n", "m.scmg")
... except SpecError as e:
...     print(e.diagnostics[0].span, e.diagnostics[0].message)
m.scmg:3:13 expected `->` after the guard of a command
"""

from __future__ import annotations

from functools import cache
from typing import Callable

from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from scmgc.diagnostics import Diagnostic, Span

#: message -> (hint, example texts that fail in the parser state the message describes)
SYNTAX_EXAMPLES: dict[str, tuple[str | None, tuple[str, ...]]] = {
    "expected `->` after the guard of a command": (
        "a command reads `[action] guard -> updates;`",
        ("module m [a] x = 0 (x'=1); endmodule", "module m [a] true (x'=1); endmodule",
         "module m [a] x > 1 true; endmodule"),
    ),
    "expected `;` at the end of a command": (
        "every command ends with `;`, e.g. `[a] x < 3 -> (x'=x+1);`",
        ("module m [a] true -> (x'=1) endmodule", "module m [a] true -> true endmodule",
         "module m [a] true -> 0.5 : (x'=1) + 0.5 : (x'=0) endmodule",
         "module m [a] true -> (x'=1) [b] true -> true; endmodule"),
    ),
    "expected `:` after the probability of an update, or an assignment `(x' = value)`": (
        "assignments write the variable primed: `(x' = x + 1)`; probabilistic updates read `0.5 : (x'=1) + 0.5 : (x'=0)`",
        ("module m [a] true -> (x = 1); endmodule", "module m [a] true -> 0.5 (x'=1); endmodule"),
    ),
    "expected `endmodule` to close the module": (
        "a module holds variable declarations and commands, then `endmodule`",
        ("module m x : bool;", "module m [a] true -> true;", "module m x : bool; label a = true"),
    ),
    "expected `;` after the variable declaration": (
        "a variable reads `x : [0..10] init 0;` or `b : bool init false;`",
        ("module m x : [0..10] init 0 endmodule", "module m x : bool endmodule",
         "module m x : bool init true [a] true -> true; endmodule"),
    ),
    "expected a range `[lo..hi]` or `bool` as the type of the variable": (
        "write `x : [0..10] init 0;` (two dots between the bounds)",
        ("module m x : int; endmodule", "module m x : 0..3; endmodule", "global x : int;"),
    ),
    "expected `..` between the bounds of a range": (
        "ranges are written with two dots, `[0..10]`, not `[0...10]` or `[0, 10]`",
        ("module m x : [0...10]; endmodule", "module m x : [0, 10]; endmodule", "module m x : [0 10]; endmodule"),
    ),
    "expected `]` to close the range": (
        "ranges are written `[lo..hi]`",
        ("module m x : [0..10 init 0; endmodule",),
    ),
    "expected a name after `scmg`": (
        "the spec starts with `scmg NAME`, e.g. `scmg paper_warehouse`",
        ("scmg 3", "scmg \"x\"", "scmg"),
    ),
    "expected a declaration": (
        "a spec is a list of declarations: const, layout, zone, robot, player, cost, reward, label, "
        "formula, property, safety, functional, model, forbid, train, module, global, rewards, include",
        ("foo bar", "scmg a foo", "scmg a robot r1 foo", "3 + 4", "label a = x y"),
    ),
    "equality is written with a single `=`": (
        "PRISM's operators: `=`, `!=`, `<`, `<=`, `>`, `>=`",
        ("label a = x == 1", "formula f = (x == 1)", "module m [a] x == 1 -> true; endmodule"),
    ),
    "expected an expression": (
        "e.g. `x + 1`, `r1.x = 0 & carrying(r1)`, `any r: at(r, goal)`",
        ("label a =", "label a = x &", "label a = (", "const n = ", "label a = x + * 2",
         "label a = !", "formula f = x ="),
    ),
    "expected `)`": (
        "parentheses must balance",
        ("label a = (x = 1", "label a = at(r, goal", "label a = (x + 1 label b = true"),
    ),
    "comparisons do not chain": (
        "write `0 < x & x < 3` instead of `0 < x < 3`",
        ("label a = 0 < x < 3", "label a = x = y = z", "label a = 0 <= x <= 3"),
    ),
    "expected `=` after the name": (
        "declarations read `label name = expr`, `formula name = expr`, `const name = value`",
        ("label a x", "formula f x > 1", "label \"a\" x", "zone z (0,0)"),
    ),
    "expected `=?` or a bound such as `>=0.9` after the operator": (
        "e.g. `Pmax=? [F goal]`, `P>=0.9 [F goal]`, `R{\"cost\"}min=? [C]`",
        ("property <<p>> P [F x]", "property <<p>> Pmax [F x]", "property R{\"r\"} [C]",
         "property <<p>> Rmin [C]"),
    ),
    "expected a path formula in `[ ]` after the query": (
        "write the path formula in square brackets: `Pmax=? [F goal]`",
        ("property <<p>> Pmax=? F x", "property <<p>> Rmin=? C", "property Pmax=? (F x)"),
    ),
    "expected a path formula: `F`, `G`, `X` or `U`": (
        "e.g. `[F goal]`, `[G safe]`, `[X done]`, `[safe U goal]`, `[F<=10 goal]`",
        ("property <<p>> Pmax=? [x]", "property <<p>> Pmax=? [x = 1]", "property <<p>> Pmax=? []"),
    ),
    "expected a reward objective: `F target`, `C`, `C<=k` or `I=k`": (
        "e.g. `R{\"steps\"}min=? [F goal]`, `R{\"collisions\"}min=? [C]`",
        ("property <<p>> Rmin=? [x]", "property <<p>> Rmin=? [G x]", "property <<p>> R{\"r\"}max=? []"),
    ),
    "expected `]` to close the path formula": (
        "a path formula is one temporal operator: `[F goal]`, `[a U b]`",
        ("property <<p>> Pmax=? [F x", "property <<p>> Pmax=? [F x G y]", "property <<p>> Rmin=? [C x]"),
    ),
    "expected `>>` to close the coalition": (
        "a coalition lists players: `<<player1, player2>>`, `<<1,2>>` or `<<*>>`",
        ("property <<p1, p2 Pmax=? [F x]", "property <<p1 p2>> Pmax=? [F x]", "property <<p1, >> Pmax=? [F x]"),
    ),
    "expected `P` or `R` after the coalition": (
        "rPATL puts an operator after the coalition: `<<p1>> Pmax=? [F goal]`",
        ("property <<p1>> x", "property <<p1>> [F x]", "property <<p1>> Q=? [F x]"),
    ),
    "expected a number or `true`/`false` after `expect`": (
        "e.g. `expect 1.0`, `expect 0`, `expect true`",
        ("property p: x expect", "property p: x expect high", "property p: x expect \"1\"",
         "property x expect high", "property x expect", "safety s: x expect x"),
    ),
    "expected `limit` and the cost's bound": (
        "a cost reads `cost NAME(r) = expr limit c`, e.g. `cost collision limit 0`",
        ("cost c = x", "cost c(r) = at(r, goal)", "cost c", "cost c(r) = x robot r1"),
    ),
    "expected `:` and the value of the reward": (
        "a reward reads `reward NAME(r) = condition : value`, e.g. `reward delivery(r) = delivered(r) : 1`",
        ("reward d = x", "reward d(r) = delivered(r) 1", "reward d(r) = delivered(r)"),
    ),
    "expected a start after `at`: a cell `(x, y)`, a zone name or `random`": (
        "e.g. `robot r1 at (0, 0) facing up`",
        ("robot r1 at", "robot r1 at 3", "robot r1 at facing up", "robot r1 at [0, 0]"),
    ),
    "expected a cell `(x, y)`": (
        "cells are written `(x, y)` (x the column, y the row from the top); rectangles `(0,0)..(2,3)`",
        ("zone z = 3", "zone z = (0, 0)..", "zone z = [(0,0), 3]", "robot r1 at (0 0)", "zone z = (0)"),
    ),
    "expected the layout: a triple-quoted grid or `parametric(...)`": (
        "e.g. `layout tiny = \"\"\" ... \"\"\"` or `layout tiny = parametric(shelf_columns=3, column_height=8, shelf_rows=1)`",
        ("layout tiny", "layout tiny = 3", "layout = \"grid\"", "layout tiny = rware(1)"),
    ),
    "expected `keep` or `drop` in the model block": (
        "e.g. `model { keep position, heading, load; drop requests }`",
        ("model { position }", "model { }", "model { keep position drop requests }", "model keep position"),
    ),
    "expected `NAME.ACTION when CONDITION` after `forbid`": (
        "e.g. `forbid r1.up when r1.y = r2.y + 1`",
        ("forbid r1 when x", "forbid r1.up x", "forbid r1.up", "forbid up when x"),
    ),
    "expected `key = value` in the train section": (
        "e.g. `train { max_steps = 100 }` (every algorithm) or `train scpo { steps = 2e6  seeds = [0, 1, 2] }`",
        ("train scpo { steps 2e6 }", "train scpo { steps = }", "train scpo steps = 1", "train { steps 2e6 }"),
    ),
    "expected `endrewards` or a reward item `guard : value;`": (
        "reward items read `guard : value;` (state rewards) or `[action] guard : value;`",
        ("rewards \"r\" x : 1", "rewards \"r\" x 1; endrewards", "rewards \"r\" x : 1 endrewards"),
    ),
    "expected `endplayer` or `, member`": (
        "a player block lists modules and `[actions]`: `player p1 robot1, [up1], [down1] endplayer`",
        ("player p1 robot1 [up1] endplayer", "player p1 robot1, [up1]", "player p1 robot1, [up1 endplayer"),
    ),
}

QUANTIFIER_MESSAGE = "a quantifier inside a larger expression needs parentheses"
QUANTIFIER_HINT = "write `x & (any r: at(r, goal))`; a quantifier extends to the end of the expression"

#: Readable names of the grammar's named terminals (anonymous ones print as their text).
TERMINAL_NAMES = {
    "NAME": "a name", "INT": "an integer", "FLOAT": "a number", "STRING": "a quoted string",
    "GRID": 'a triple-quoted grid """..."""', "PRIMED": "a primed variable `x'`", "$END": "the end of the file",
}


@cache
def _terminal_texts() -> dict[str, str]:
    from scmgc.syntax.grammar import lark_parser

    out = {}
    for t in lark_parser().terminals:
        out[t.name] = TERMINAL_NAMES.get(t.name) or (
            f"`{t.pattern.value}`" if t.pattern.type == "str" else t.name.lower())
    out.update({k: v for k, v in TERMINAL_NAMES.items()})
    return out


def _expected_text(expected: set[str]) -> str:
    texts = _terminal_texts()
    names = sorted({texts.get(e, e) for e in expected if not e.startswith("__")} |
                   {texts.get(e, e) for e in expected if e.startswith("__") and e in texts})
    if len(names) > 8:
        names = names[:8] + ["..."]
    return ", ".join(names)


def syntax_diagnostic(err: UnexpectedInput, text: str, span_of: Callable[..., Span], start: str) -> Diagnostic:
    """The diagnostic for one Lark error: a message from the example table where one matches,
    else a generic "unexpected ..." one; always with the position and what was expected."""
    line, column = getattr(err, "line", 1) or 1, getattr(err, "column", 1) or 1
    if isinstance(err, UnexpectedEOF) or (isinstance(err, UnexpectedToken) and err.token.type == "$END"):
        line, column = _end_position(text)
    span = span_of(line, column)
    expected: set[str] = set(getattr(err, "expected", None) or getattr(err, "allowed", None) or ())
    if isinstance(err, UnexpectedCharacters):
        char = text[err.pos_in_stream] if err.pos_in_stream < len(text) else ""
        return Diagnostic(f"unexpected character `{char}`", span, hint=_char_hint(char, text, err.pos_in_stream),
                          code="syntax")
    found = _found(err)
    reserved = _reserved_property_name(text, line)
    if reserved is not None:
        word, col = reserved
        return Diagnostic(f"`{word}` is a reserved word of the spec language and cannot name a property",
                          span_of(line, col), hint=f'rename it (`{word}_1`) or quote it: `"{word}":`', code="reserved")
    previous = _previous_word(text, err)
    if previous is not None and previous[0] in TEMPORAL and isinstance(err, UnexpectedToken):
        word, (ln, col) = previous
        return Diagnostic(f"`{word}` cannot follow another temporal operator: an rPATL path has one temporal "
                          "operator over state formulas", span_of(ln, col),
                          hint='nest a P operator for the inner path, e.g. `Pmax=? [ X (Pmax>0 [ X "a" ]) ]`',
                          code="syntax")
    if previous is not None and previous[0] in ("any", "all"):
        return Diagnostic(QUANTIFIER_MESSAGE, span, hint=QUANTIFIER_HINT, code="syntax")
    history = getattr(err, "token_history", None) or ()
    last = history[-1] if history else None  # lark's history may end in None (nothing read yet)
    read_as_keyword = last is not None and previous is not None and last.type == previous[0].upper()
    if previous is not None and previous[0] in DECLARATION_KEYWORDS and isinstance(err, UnexpectedToken) \
            and not read_as_keyword:
        # The contextual lexer read the next declaration's keyword as a name ending the
        # unfinished expression above, so the error surfaces one token late. (Read as the
        # keyword, the declaration itself is malformed: `train = {`; the line above is fine.)
        word, (ln, col) = previous
        return Diagnostic(f"expected an expression before `{word}`", span_of(ln, col),
                          hint="the expression before this declaration is unfinished", code="syntax")
    label = _classify(err) if start == "start" else None
    if label is not None:
        hint = SYNTAX_EXAMPLES[label][0]
        return Diagnostic(f"{label}", span, hint=f"{hint} (found {found})", code="syntax")
    return Diagnostic(f"unexpected {found}", span, hint=f"expected {_expected_text(expected)}", code="syntax")


@cache
def _example_table() -> dict[tuple[int, str | None], str]:
    """(LALR state, offending token type or None) -> message, from the example table."""
    from scmgc.syntax.grammar import lark_parser

    table: dict[tuple[int, str | None], str] = {}
    for message, (_, examples) in SYNTAX_EXAMPLES.items():
        for text in examples:
            try:
                lark_parser().parse(text, start="start")
            except UnexpectedToken as e:
                table.setdefault((e.state.position, e.token.type), message)
                table.setdefault((e.state.position, None), message)
            except UnexpectedInput:
                continue
    return table


def examples_that_parse() -> list[str]:
    """Examples of the table that are not errors at all (a test keeps this empty)."""
    from scmgc.syntax.grammar import lark_parser

    out = []
    for _, examples in SYNTAX_EXAMPLES.values():
        for text in examples:
            try:
                lark_parser().parse(text, start="start")
            except UnexpectedInput:
                continue
            out.append(text)
    return out


def _classify(err: UnexpectedInput) -> str | None:
    if not isinstance(err, UnexpectedToken) or err.state is None:
        return None
    table = _example_table()
    return table.get((err.state.position, err.token.type)) or table.get((err.state.position, None))


#: Words that start a declaration: after an unfinished expression they are read as names.
DECLARATION_KEYWORDS = ("const", "label", "formula", "robot", "layout", "zone", "player", "cost", "reward",
                        "property", "safety", "functional", "module", "global", "rewards", "include",
                        "forbid", "train", "targets", "kinematics", "shelves", "requests", "discount")


#: The temporal operators of rPATL paths (a second one reads as a name, so the error is late).
TEMPORAL = ("X", "F", "G", "U")


def spec_keywords() -> frozenset[str]:
    """The words the spec grammar reserves (its keyword terminals), e.g. ``P``, ``min``, ``any``."""
    from scmgc.syntax.grammar import lark_parser

    return frozenset(t.pattern.value for t in lark_parser().terminals
                     if t.pattern.type == "str" and t.pattern.value.isidentifier())


def _reserved_property_name(text: str, line: int) -> tuple[str, int] | None:
    """(word, column) when line ``line`` declares a property named by a keyword (``property P:``)."""
    import re

    lines = text.splitlines()
    if not 1 <= line <= len(lines):
        return None
    match = re.match(r"\s*(?:property|safety|functional)\s+([A-Za-z_][A-Za-z0-9_]*)\s*:(?!\s*:)", lines[line - 1])
    if match is None or match.group(1) not in spec_keywords():
        return None
    return match.group(1), match.start(1) + 1


def _previous_word(text: str, err: UnexpectedInput) -> tuple[str, tuple[int, int]] | None:
    """The word just before the offending token and its (line, column), or None."""
    import re

    pos = getattr(err, "pos_in_stream", None)
    if not isinstance(err, UnexpectedToken) or err.token.type == "$END" or pos is None:
        return None
    match = re.search(r"([A-Za-z_][A-Za-z0-9_]*)(?:\s|//[^\n]*|/\*.*?\*/)*$", text[:pos], re.S)
    if match is None:
        return None
    start = match.start(1)
    line = text.count("\n", 0, start) + 1
    column = start - (text.rfind("\n", 0, start) + 1) + 1
    return match.group(1), (line, column)


def _found(err: UnexpectedInput) -> str:
    if isinstance(err, UnexpectedToken):
        if err.token.type == "$END":
            return "the end of the file"
        return f"`{err.token}`"
    return "the end of the file"


def _end_position(text: str) -> tuple[int, int]:
    lines = text.split("\n")
    while len(lines) > 1 and not lines[-1].strip():
        lines.pop()
    return len(lines), len(lines[-1].rstrip()) + 1


def _char_hint(char: str, text: str, pos: int) -> str:
    if char == '"':
        if text.startswith('"""', pos):
            return 'a triple-quoted grid must be closed with `"""`'
        return "strings are closed on the same line with `\"`"
    if char == "'":
        return "a prime is written right after a variable in an assignment: `(x' = x + 1)`"
    if char == "=" and text.startswith("==", pos - 1):
        return "equality is a single `=` (as in PRISM)"
    if char == "." and text.startswith("...", pos - 2):
        return "ranges are written with two dots, `[0..10]`"
    return "names are letters, digits and `_`; comments start with `//` or `/*`"
