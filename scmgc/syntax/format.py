"""The canonical layout of ``.scmg`` text (``scmgc fmt``).

Whitespace between tokens is insignificant to the grammar except inside strings and layout
grids, so the formatter only moves whitespace, and checks that the re-parsed AST is unchanged.
Its rules, deliberately few (specs align commands and comments in tables, and that alignment is
the author's):

- top-level declarations start in column 1; the lines of ``module``/``player``/``rewards``/``init``
  blocks are indented by two spaces; a continuation line (inside brackets, or not starting a
  declaration) keeps its indentation, so hand-aligned expressions stay aligned;
- no space before ``,`` or ``;``, one space after ``,``; no trailing whitespace; tabs in
  indentation become spaces;
- at most one blank line in a row, none at the start, one newline at the end;
- the ``expect`` clauses of adjacent one-line properties share one column: the group's existing
  column if it clears every property by a space, else two spaces after the longest;
- layout grids and block comments are left byte for byte; every comment is kept;
- line endings are kept: the first line's (LF, CRLF or a lone CR) is used throughout, the final
  newline included.

>>> print(format_text("scmg m\\n\\n\\n   const int n = 3 ;\\nmodule a\\nx : bool ;\\n endmodule\\n"), end="")
scmg m
<BLANKLINE>
const int n = 3;
module a
  x : bool;
endmodule
>>> format_text(format_text("property p: P=? [F x]  expect 1\\nsafety s: P=? [F long_name] expect 0\\n")).splitlines()
['property p: P=? [F x]          expect 1', 'safety s: P=? [F long_name]  expect 0']
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from scmgc.diagnostics import SpecError
from scmgc.syntax.tokens import BRACKETS, ITEM_KEYWORDS, Token, block_closer, bracket_change, tokenize

INDENT = "  "
PROPERTY_TAGS = frozenset(("property", "safety", "functional"))


@dataclass
class _Line:
    text: str  # the line without its newline
    verbatim: bool  # inside a grid or block comment that began on an earlier line
    tail: int | None  # on the last line of such a token: where the text after it starts
    tokens: list[Token]  # this line's tokens (the multi-line token it opens included), no newline


def _lines(text: str) -> list[_Line]:
    raw = text.split("\n")
    verbatim = [False] * len(raw)
    tails: list[int | None] = [None] * len(raw)
    per_line: list[list[Token]] = [[] for _ in raw]
    for tok in tokenize(text):
        if tok.kind == "newline":
            continue
        first_line = tok.text.split("\n", 1)[0]
        per_line[tok.line - 1].append(tok if first_line == tok.text else replace(tok, text=first_line))
        for covered in range(tok.line, tok.end_line):  # lines after the first of a multi-line token
            verbatim[covered] = True
        if tok.end_line > tok.line:
            tails[tok.end_line - 1] = tok.end_column - 1
    return [_Line(t, v, tail, toks) for t, v, tail, toks in zip(raw, verbatim, tails, per_line)]


def _code(tokens: list[Token]) -> list[Token]:
    return [t for t in tokens if t.kind not in ("space", "comment", "block_comment")]


def _respace(tokens: list[Token]) -> str:
    """The line's tokens with the comma/semicolon spacing rules; other spacing kept."""
    out: list[str] = []
    for i, tok in enumerate(tokens):
        if tok.kind != "space":
            out.append(tok.text)
            if tok.text == "," and i + 1 < len(tokens) and tokens[i + 1].kind != "space":
                out.append(" ")
            continue
        before = tokens[i - 1] if i else None
        after = tokens[i + 1] if i + 1 < len(tokens) else None
        if before is None or after is None:
            continue  # indentation (set by the caller) or trailing whitespace
        if after.kind == "op" and after.text in (",", ";"):
            continue
        out.append(" " if before.text == "," and after.kind != "comment" else tok.text.replace("\t", "    "))
    if tokens and tokens[-1].kind == "comment":
        out[-1] = out[-1].rstrip()
    return "".join(out)


def format_text(text: str) -> str:
    """``text`` in the canonical layout (see the module docstring), keeping its line endings:
    the first line's ending (``\\n``, ``\\r\\n`` or a lone ``\\r``) is used throughout, as
    black does, the final newline included."""
    ending = line_ending(text)
    if ending == "\n":
        return _format_lf(text)
    lf = text.replace("\r\n", "\n")
    if ending == "\r":
        lf = lf.replace("\r", "\n")
    return _format_lf(lf).replace("\n", ending)


def line_ending(text: str) -> str:
    """The ending of ``text``'s first line: ``\\r\\n``, ``\\r`` or (also for one line) ``\\n``.

    >>> [line_ending(t) for t in ("a\\r\\nb\\n", "a\\rb", "a\\nb\\r\\n", "a")]
    ['\\r\\n', '\\r', '\\n', '\\n']
    """
    cr, lf = text.find("\r"), text.find("\n")
    if cr < 0 or 0 <= lf < cr:
        return "\n"
    return "\r\n" if lf == cr + 1 else "\r"


def _format_lf(text: str) -> str:
    out: list[str] = []
    verbatim: set[int] = set()
    depth = 0  # bracket depth at the start of the line
    block: str | None = None  # the closer of the block we are in
    statement_open = False  # inside a block: the previous statement has not ended with `;`
    for line in _lines(text):
        if line.verbatim:
            verbatim.add(len(out))
            tail = line.tail
            out.append(line.text if tail is None else line.text[:tail] + line.text[tail:].rstrip())
            depth += bracket_change(_code(line.tokens))
            continue
        code = _code(line.tokens)
        body = _respace(line.tokens)
        if not line.tokens or not body:
            out.append("")
            continue
        first = code[0].text if code else None
        indent = line.text[: len(line.text) - len(line.text.lstrip())].replace("\t", "    ")
        if block is not None and first == block:
            indent, block = "", None
        elif block is not None:
            if depth == 0 and not statement_open:
                indent = INDENT
        elif depth == 0 and (first in ITEM_KEYWORDS or first is None):
            indent = ""
        out.append(indent + body)
        if block is None and depth == 0:
            block = block_closer(code)
            statement_open = False
        elif block is not None and code:
            statement_open = code[-1].text != ";" and block != "endplayer"
        depth = max(0, depth + bracket_change(code))
    return _finish(_align_expects(out, verbatim), verbatim)


def _align_expects(lines: list[str], verbatim: set[int]) -> list[str]:
    groups: list[list[int]] = []
    previous = -2
    for i, line in enumerate(lines):
        if i in verbatim:
            continue
        code = _code(tokenize(line))
        if code and code[0].text in PROPERTY_TAGS and line == line.lstrip() and _expect_at(code) is not None:
            if i == previous + 1:
                groups[-1].append(i)
            else:
                groups.append([i])
            previous = i
    for group in groups:
        splits = []
        for i in group:
            at = _expect_at(_code(tokenize(lines[i])))
            splits.append((lines[i][:at].rstrip(), lines[i][at:]))  # type: ignore[misc]
        columns = {len(lines[i]) - len(tail) for i, (_, tail) in zip(group, splits)}
        widest = max(len(head) for head, _ in splits)
        column = columns.pop() if len(columns) == 1 and min(columns) > widest else widest + 2
        for i, (head, tail) in zip(group, splits):
            lines[i] = head.ljust(column) + tail
    return lines


def _expect_at(code: list[Token]) -> int | None:
    """The offset of the property's ``expect`` keyword (outside brackets), or None."""
    depth = 0
    for tok in code:
        depth += BRACKETS.get(tok.text, 0) if tok.kind == "op" else 0
        if depth == 0 and tok.kind == "name" and tok.text == "expect":
            return tok.offset
    return None


def _finish(lines: list[str], verbatim: set[int]) -> str:
    out: list[str] = []
    for i, line in enumerate(lines):
        if line == "" and i not in verbatim and (not out or out[-1] == ""):
            continue
        out.append(line)
    while out and out[-1] == "":
        out.pop()
    return "\n".join(out) + "\n" if out else ""


def format_checked(text: str, file: str = "<spec>") -> str:
    """``format_text(text)``, refusing text that does not parse (:class:`SpecError`), and
    checking that the formatted text parses to the same AST (a formatter bug otherwise)."""
    from scmgc.syntax.parser import parse_text

    before = parse_text(text, file)
    formatted = format_text(text)
    if formatted != text:
        after = parse_text(formatted, file)
        if after != before:  # pragma: no cover - would be a formatter bug
            raise AssertionError(f"formatting {file} changed its meaning")
        parse_text(text, file)  # re-register the original text for diagnostics' excerpts
    return formatted
