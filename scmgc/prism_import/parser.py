"""The Lark parser of ``grammars/prism.lark`` and syntax errors a person understands.

Syntax errors are classified by the LALR state they occur in, against a table of example
mistakes (Lark's ``match_examples`` idea): an error in the same state as an example gets the
example's message and hint; anything else is reported with the tokens that were expected.

>>> try:
...     parse("mdp\\nmodule m\\n  x : [0..2];\\n  [a] x=0 (x'=1);\\nendmodule\\n", "model", "m.prism")
... except SpecError as e:
...     print(e.diagnostics[0].span, e.diagnostics[0].message)
m.prism:4:11 expected `->` after the guard of a command
"""

from __future__ import annotations

from functools import cache

from lark import Lark, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from scmgc.diagnostics import Diagnostic, SOURCES, Span, SpecError
from scmgc.grammar_files import grammar_text

START_SYMBOLS = ("model", "props_item", "expr")

#: message -> (hint, start symbol, example texts failing in the parser state the message describes)
SYNTAX_EXAMPLES: dict[str, tuple[str | None, str, tuple[str, ...]]] = {
    "expected `->` after the guard of a command": (
        "a command reads `[action] guard -> updates;`", "model",
        ("module m [a] x=0 (x'=1); endmodule", "module m [a] true true; endmodule"),
    ),
    "expected `;` at the end of a command": (
        "every command ends with `;`, e.g. `[a] x < 3 -> (x'=x+1);`", "model",
        ("module m [a] true -> (x'=1) endmodule", "module m [a] true -> (x'=1) [b] true -> true; endmodule",
         "module m [a] true -> 0.5 : (x'=1) + 0.5 : (x'=0) endmodule"),
    ),
    "expected an assignment `(x'=value)` or `probability : assignments`": (
        "assignments prime the variable: `(x'=x+1)`; probabilistic updates read `0.5 : (x'=1) + 0.5 : (x'=0)`", "model",
        ("module m [a] true -> (x=1); endmodule", "module m [a] true -> 0.5 (x'=1); endmodule"),
    ),
    "expected `endmodule` to close the module": (
        "a module holds variable declarations and commands, then `endmodule`", "model",
        ("module m x : bool;", "module m [a] true -> true;", "module m x : bool; label \"a\" = true;"),
    ),
    "expected `;` after the declaration": (
        "declarations end with `;`, e.g. `x : [0..10] init 0;` or `const int k = 2;`", "model",
        ("module m x : [0..10] init 0 endmodule", "module m x : bool endmodule", "const int k = 2 module m endmodule"),
    ),
    "expected `..` between the bounds of a range": (
        "ranges are written with two dots: `[0..10]`", "model",
        ("module m x : [0...10]; endmodule", "module m x : [0, 10]; endmodule"),
    ),
    "expected `[ path formula ]` after the P or R operator": (
        "write e.g. `Pmax=? [ F goal ]` or `R{\"cost\"}min=? [ C<=10 ]`", "props_item",
        ("Pmax=? F x", "P>=0.5 F x", "R{\"r\"}min=? C"),
    ),
    "expected `=?` or a bound like `>=0.5` after the P or R operator": (
        "queries read `Pmax=? [...]`, assertions `P>=0.9 [...]`", "props_item",
        ("Pmax [ F x ]", "P [ F x ]", "Rmin [ C ]"),
    ),
}


@cache
def prism_parser() -> Lark:
    # cache=True: Lark keeps the built LALR tables in a temporary file keyed by the grammar and its
    # own version (a bad or stale file is rebuilt), so a `scmgc check` no longer spends ~1.3 s on them
    return Lark(grammar_text("prism"), parser="lalr", lexer="contextual", start=list(START_SYMBOLS),
                propagate_positions=True, maybe_placeholders=False, cache=True)


def parse(text: str, start: str, file: str, register: bool = True) -> Tree:
    """The parse tree of ``text`` from ``start`` (``model``, ``props_item`` or ``expr``);
    ``register`` records ``text`` as ``file``'s source for diagnostics' excerpts."""
    if register:
        SOURCES.add(file, text)
    try:
        return prism_parser().parse(text, start=start)
    except UnexpectedInput as error:
        raise SpecError(syntax_diagnostic(error, text, start, file)) from None


def syntax_diagnostic(error: UnexpectedInput, text: str, start: str, file: str) -> Diagnostic:
    line, column = getattr(error, "line", 0) or 0, getattr(error, "column", 0) or 0
    if isinstance(error, UnexpectedEOF) or line <= 0:
        lines = text.rstrip().splitlines() or [""]
        line, column = len(lines), len(lines[-1]) + 1
    span = Span(file, line, column)
    known = _example_states().get((start, _state_of(error)))
    if known is not None:
        message, hint = known
        return Diagnostic(message, span, hint=hint, code="syntax")
    if isinstance(error, UnexpectedCharacters):
        return Diagnostic(f"unexpected character {text[error.pos_in_stream]!r}", span, code="syntax")
    if isinstance(error, UnexpectedToken):
        token = error.token
        if token.type == "$END":
            return Diagnostic("unexpected end of input", span, hint=_expected(error.expected), code="syntax")
        # REST (the tail of an unsupported construct) is what the whole-language lexer finds when
        # the parser's own lexer fails; show its first character, which is what went wrong.
        text_of = token.value[0] if token.type == "REST" else str(token)
        previous = [str(t) for t in (getattr(error, "token_history", None) or [])]
        if text_of in ("F", "G", "X", "U", "W") or previous[-1:] in (["F"], ["G"], ["X"]):
            return Diagnostic("unsupported: a temporal operator nested in a path formula (LTL)", span,
                              hint="rPATL allows one temporal operator under each P; nest P operators instead",
                              code="unsupported")
        return Diagnostic(f"unexpected `{text_of}`", span, hint=_expected(error.expected), code="syntax")
    return Diagnostic(str(error).splitlines()[0], span, code="syntax")


@cache
def _example_states() -> dict[tuple[str, int | None], tuple[str, str | None]]:
    states: dict[tuple[str, int | None], tuple[str, str | None]] = {}
    for message, (hint, start, examples) in SYNTAX_EXAMPLES.items():
        for example in examples:
            try:
                prism_parser().parse(example, start=start)
            except UnexpectedToken as error:
                states.setdefault((start, _state_of(error)), (message, hint))
            except UnexpectedInput:
                pass
    return states


def _state_of(error: UnexpectedInput) -> int | None:
    state = getattr(error, "state", None)
    return getattr(state, "position", state)


_TERMINAL_TEXT = {
    "SEMICOLON": ";", "LSQB": "[", "RSQB": "]", "LPAR": "(", "RPAR": ")", "LBRACE": "{", "RBRACE": "}",
    "COLON": ":", "COMMA": ",", "EQUAL": "=", "NAME": "a name", "INT": "a number", "FLOAT": "a number",
    "STRING": "a quoted name", "PLUS": "+", "MINUS": "-", "STAR": "*", "SLASH": "/", "QMARK": "?",
}


def _expected(expected: set[str]) -> str | None:
    names = sorted({_TERMINAL_TEXT.get(t, t.strip('"').lower()) for t in expected if not t.startswith("__")})
    if not names or len(names) > 8:
        return None
    return "expected " + ", ".join(f"`{n}`" if len(n) <= 3 else n for n in names)
