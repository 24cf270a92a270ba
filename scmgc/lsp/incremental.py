"""Re-parsing a document as it is edited: only the top-level declarations whose text changed.

A whole-file parse of a 2,000-line spec takes over a second here (Lark's LALR parser is pure
Python); an edit usually touches one declaration. The text is cut into chunks at the
tokens that start a top-level declaration (first on their line, outside brackets and blocks),
each chunk is parsed on its own with its line and column offset, so spans are those of the
whole file, and chunks are cached by their text (moved, not re-parsed, when lines are added
above them: unpickled from a copy with the spans moved). The result equals ``parse_text`` on the
whole text (a test compares ASTs and every span). When a chunk does not parse, the text from
that chunk to the end is parsed in one piece, so the syntax error is the one the CLI reports
(a chunk alone would end early, and an error at its end would read "unexpected end of input");
if that text parses after all (a keyword that continued the declaration before it), the whole
text is parsed.

Between chunks the parser calls its ``checkpoint``, which the language server makes raise once
the text is stale (a newer edit arrived); the chunks parsed until then stay cached, so the next
parse does not pay for them again.
"""

from __future__ import annotations

from dataclasses import dataclass
import io
import pickle
import re
from typing import Callable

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
        self._cache: dict[tuple[str, int], _Entry] = {}  # by chunk (text, column)
        self.parsed_chunks = 0  # how many chunks the last call parsed (the rest came from the cache)

    def parse(self, text: str, checkpoint: Callable[[], None] = lambda: None) -> A.Spec:
        SOURCES.add(self.file, text)
        cache: dict[tuple[str, int], _Entry] = {}
        parts: list[A.Spec] = []
        self.parsed_chunks = 0
        for n, chunk in enumerate(chunks(text)):
            try:
                checkpoint()
            except BaseException:
                self._cache = {**self._cache, **cache}  # keep the work done; a whole parse prunes it
                raise
            entry = self._cached(chunk)
            if entry is None:
                self.parsed_chunks += 1
                try:
                    entry = _Entry.of(parse_text(chunk.text, self.file, "start", chunk.line, chunk.column), chunk.line)
                except SpecError:
                    return self._from_failed_chunk(text, chunk)
            if n and entry.part.name is not None:  # a second header: only a whole parse says what is wrong
                return self._whole(text)
            cache[(chunk.text, chunk.column)] = entry
            parts.append(entry.part)
        self._cache = cache
        return _joined(parts, self.file)

    def _cached(self, chunk: Chunk) -> _Entry | None:
        """The chunk's AST from an earlier parse, its spans moved to where the chunk is now."""
        entry = self._cache.get((chunk.text, chunk.column))
        if entry is None or entry.line == chunk.line:
            return entry
        return entry.moved_to(chunk.line)

    def parse_tolerant(self, text: str, checkpoint: Callable[[], None] = lambda: None) -> A.Spec:
        """The declarations of every chunk that parses, the others left out: what completion and
        navigation can use while the text is mid-edit. (Not for checking: it is not the text.)"""
        parts = []
        for chunk in chunks(text):
            checkpoint()
            entry = self._cached(chunk)
            if entry is None:
                try:
                    entry = _Entry.of(parse_text(chunk.text, self.file, "start", chunk.line, chunk.column), chunk.line)
                except SpecError:
                    continue
                self._cache[(chunk.text, chunk.column)] = entry
            parts.append(entry.part)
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


@dataclass(frozen=True)
class _Entry:
    """A parsed chunk: its AST at ``line``, and a pickled copy (spans as persistent ids) made
    at ``base``, from which an AST moved to any line is unpickled. Moving chunks is what a new
    line costs, for every chunk below it; unpickling is C code calling back only per span,
    about three times faster than walking the tree in Python."""

    line: int
    part: A.Spec
    base: int
    blob: bytes

    @staticmethod
    def of(part: A.Spec, line: int) -> "_Entry":
        buffer = io.BytesIO()
        _SpanPickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(part)
        return _Entry(line, part, line, buffer.getvalue())

    def moved_to(self, line: int) -> "_Entry":
        unpickler = _SpanUnpickler(io.BytesIO(self.blob))
        unpickler.lines = line - self.base
        return _Entry(line, unpickler.load(), self.base, self.blob)


class _SpanPickler(pickle.Pickler):
    def persistent_id(self, obj):
        if type(obj) is Span:
            return (obj.file, obj.line, obj.column, obj.end_line, obj.end_column)
        return None


class _SpanUnpickler(pickle.Unpickler):
    lines = 0

    def persistent_load(self, pid):
        file, line, column, end_line, end_column = pid
        moved = object.__new__(Span)  # a frozen dataclass: its fields set as its __init__ would
        moved.__dict__.update(file=file, line=line + self.lines, column=column, end_column=end_column,
                              end_line=None if end_line is None else end_line + self.lines)
        return moved


def _joined(parts: list[A.Spec], file: str) -> A.Spec:
    spans = [p.span for p in parts if p.span is not None]
    span = None
    if spans:
        span = Span(file, spans[0].line, spans[0].column, spans[-1].end_line, spans[-1].end_column)
    name = parts[0].name if parts else None
    return A.Spec(name, tuple(item for p in parts for item in p.items), file, span=span)


