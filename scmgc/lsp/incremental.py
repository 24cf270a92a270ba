"""Re-parsing a document as it is edited: only the top-level declarations whose text changed.

A whole-file parse of a 2,000-line spec takes over a second here (Lark's LALR parser is pure
Python); an edit usually touches one declaration. The text is cut into chunks at the
tokens that start a top-level declaration (first on their line, outside brackets and blocks),
each chunk is parsed on its own with its line and column offset, so spans are those of the
whole file, and chunks are cached by their text (moved, not re-parsed, when lines are added
above them). The result equals ``parse_text`` on the
whole text (a test compares ASTs and every span). When a chunk does not parse, the text from
that chunk to the end is parsed in one piece, so the syntax error is the one the CLI reports
(a chunk alone would end early, and an error at its end would read "unexpected end of input");
if that text parses after all (a keyword that continued the declaration before it), the whole
text is parsed.
"""

from __future__ import annotations

from dataclasses import dataclass
import re

from scmgc.diagnostics import SOURCES, Span, SpecError
from scmgc.syntax import ast as A
from scmgc.syntax.parser import parse_text
from scmgc.syntax.tokens import BLOCK_CLOSERS, BRACKETS, ITEM_KEYWORDS


@dataclass(frozen=True)
class Chunk:
    text: str
    offset: int
    line: int
    column: int


_KEYWORDS = "|".join(sorted(ITEM_KEYWORDS))
_CLOSERS = "|".join(BLOCK_CLOSERS.values())
#: What chunking must see: declaration keywords first on their line, brackets, block closers;
#: grids, strings and comments are matched only to be skipped. Far fewer matches than tokens.
_SCAN = re.compile(
    rf'"""(?:.|\n)*?"""|"[^"\n]*"|//[^\n]*|/\*(?:.|\n)*?\*/|<<|>>|[()\[\]{{}}]'
    rf"|^[ \t]*(?P<kw>{_KEYWORDS})\b|\b(?P<closer>{_CLOSERS})\b",
    re.MULTILINE,
)
_NOT_A_BLOCK = re.compile(r"[ \t]*(?:module|player)[ \t]+[A-Za-z_][A-Za-z0-9_]*[ \t]*=")


def chunks(text: str) -> list[Chunk]:
    """``text`` cut before every keyword that starts a top-level declaration.

    >>> [(c.line, c.text) for c in chunks("scmg m\\nconst n = 1 // one\\nmodule a\\n  x : bool;\\nendmodule\\n")]
    [(1, 'scmg m\\n'), (2, 'const n = 1 // one\\n'), (3, 'module a\\n  x : bool;\\nendmodule\\n')]
    """
    starts = [0]
    depth, block, seen = 0, None, False
    for m in _SCAN.finditer(text):
        keyword, closer = m.group("kw"), m.group("closer")
        if keyword is not None:
            if depth or block is not None:
                continue
            if seen:  # comments before the first declaration stay with it
                starts.append(m.start("kw"))
            seen = True
            if keyword in BLOCK_CLOSERS and not _NOT_A_BLOCK.match(text, m.start()):
                line_end = text.find("\n", m.end())
                if not (keyword == "init" and text[m.end():None if line_end < 0 else line_end].rstrip().endswith(";")):
                    block = BLOCK_CLOSERS[keyword]  # (`init 0;` continues a variable: no block)
        elif closer is not None:
            if closer == block and depth == 0:
                block = None
        else:
            depth = max(0, depth + BRACKETS.get(m.group(), 0))
    out = []
    line, last = 1, 0
    ends = starts[1:] + [len(text)]
    for begin, end in zip(starts, ends):
        line += text.count("\n", last, begin)
        out.append(Chunk(text[begin:end], begin, line, begin - text.rfind("\n", 0, begin)))
        last = begin
    return out


class IncrementalParser:
    """``parse(text)`` equals ``parse_text(text, file)``; unchanged chunks are not parsed again."""

    def __init__(self, file: str):
        self.file = file
        #: chunk (text, column) -> (the line it was parsed at, its AST)
        self._cache: dict[tuple[str, int], tuple[int, A.Spec]] = {}
        self.parsed_chunks = 0  # how many chunks the last call parsed (the rest came from the cache)

    def parse(self, text: str) -> A.Spec:
        SOURCES.add(self.file, text)
        cache: dict[tuple[str, int], tuple[int, A.Spec]] = {}
        parts: list[A.Spec] = []
        self.parsed_chunks = 0
        for n, chunk in enumerate(chunks(text)):
            part = self._cached(chunk)
            if part is None:
                self.parsed_chunks += 1
                try:
                    part = parse_text(chunk.text, self.file, "start", chunk.line, chunk.column)
                except SpecError:
                    return self._from_failed_chunk(text, chunk)
            if n and part.name is not None:  # a second header: only a whole parse says what is wrong
                return self._whole(text)
            cache[(chunk.text, chunk.column)] = (chunk.line, part)
            parts.append(part)
        self._cache = cache
        return _joined(parts, self.file)

    def _cached(self, chunk: Chunk) -> A.Spec | None:
        """The chunk's AST from an earlier parse, its spans moved to where the chunk is now."""
        hit = self._cache.get((chunk.text, chunk.column))
        if hit is None:
            return None
        line, part = hit
        return part if line == chunk.line else shifted(part, chunk.line - line)

    def parse_tolerant(self, text: str) -> A.Spec:
        """The declarations of every chunk that parses, the others left out: what completion and
        navigation can use while the text is mid-edit. (Not for checking: it is not the text.)"""
        parts = []
        for chunk in chunks(text):
            part = self._cached(chunk)
            if part is None:
                try:
                    part = parse_text(chunk.text, self.file, "start", chunk.line, chunk.column)
                except SpecError:
                    continue
                self._cache[(chunk.text, chunk.column)] = (chunk.line, part)
            parts.append(part)
        SOURCES.add(self.file, text)
        return _joined(parts, self.file)

    def _from_failed_chunk(self, text: str, chunk: Chunk) -> A.Spec:
        """Raise the syntax error of the text from ``chunk`` to the end, parsed in one piece
        (the CLI's error: LALR stops there, so this costs the distance to the error). If that
        parses after all (the chunk's first keyword continued the declaration before it), the
        whole text decides."""
        parse_text(text[chunk.offset:], self.file, "start", chunk.line, chunk.column)
        return self._whole(text)

    def _whole(self, text: str) -> A.Spec:
        spec = parse_text(text, self.file)
        self._cache = {}
        return spec


def shifted(node, lines: int):
    """``node`` with every span ``lines`` lines further down (the chunk moved, its text did not).
    Nodes are copied, not rebuilt (this runs on every node below an edit that added a line):
    a copy with its spans moved is the value a fresh parse would give."""
    new, leaves = object.__new__, _LEAVES

    def move(n):
        cls = type(n)
        if cls in leaves:
            return n
        if cls is tuple:
            return tuple([move(x) for x in n])
        if cls is Span:
            end = n.end_line
            return Span(n.file, n.line + lines, n.column, None if end is None else end + lines, n.end_column)
        if not hasattr(cls, "__dataclass_fields__"):
            return n
        out = new(cls)
        out.__dict__.update({k: v if type(v) in leaves else move(v) for k, v in n.__dict__.items()})
        return out

    return move(node)


_LEAVES = frozenset((str, int, float, bool, type(None)))


def _joined(parts: list[A.Spec], file: str) -> A.Spec:
    spans = [p.span for p in parts if p.span is not None]
    span = None
    if spans:
        span = Span(file, spans[0].line, spans[0].column, spans[-1].end_line, spans[-1].end_column)
    name = parts[0].name if parts else None
    return A.Spec(name, tuple(item for p in parts for item in p.items), file, span=span)


