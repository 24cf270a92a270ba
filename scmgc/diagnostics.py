"""Source positions and diagnostics shared by every stage of scmgc.

Every user-facing problem is a :class:`Diagnostic` carrying a :class:`Span`. Stages collect
diagnostics into a :class:`DiagnosticBag` instead of stopping at the first one, and raise
:class:`SpecError` (holding all of them) only at the boundary of a stage. The CLI renders a
``SpecError`` as ``file:line:col: error: message`` with a source excerpt and caret, and exits 2;
it never shows a Python traceback for bad input.
"""

from __future__ import annotations

import difflib
import json
import reprlib
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Iterable, Sequence


@dataclass(frozen=True)
class Span:
    """A region of a source file; lines and columns are 1-based, ``end_*`` inclusive-exclusive."""

    file: str
    line: int
    column: int
    end_line: int | None = None
    end_column: int | None = None

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


class Severity(str, Enum):
    ERROR = "error"
    WARNING = "warning"
    NOTE = "note"


@dataclass(frozen=True)
class Diagnostic:
    """One problem: what is wrong (``message``), where (``span``), and what would be right (``hint``)."""

    message: str
    span: Span | None = None
    severity: Severity = Severity.ERROR
    hint: str | None = None
    code: str | None = None

    def render(self, sources: "SourceCache | None" = None) -> str:
        """``file:line:col: error: message``, then the source line with a caret, then the hint."""
        where = f"{self.span}: " if self.span else ""
        lines = [f"{where}{self.severity.value}: {self.message}"]
        if self.span is not None and sources is not None:
            text = sources.line(self.span.file, self.span.line)
            if text is not None:
                width = 1
                if self.span.end_line == self.span.line and self.span.end_column:
                    width = max(1, self.span.end_column - self.span.column)
                gutter = f"{self.span.line:>4} | "
                lines.append(gutter + text.rstrip("\n"))
                lines.append(" " * (len(gutter) + self.span.column - 1) + "^" * width)
        if self.hint:
            lines.append(f"  hint: {self.hint}")
        return "\n".join(lines)


class SourceCache:
    """Source texts by file name, for excerpts; texts that were never registered are read from disk."""

    def __init__(self) -> None:
        self._texts: dict[str, list[str]] = {}

    def add(self, file: str, text: str) -> None:
        self._texts[file] = text.splitlines()

    def line(self, file: str, line: int) -> str | None:
        if file not in self._texts:
            try:
                self._texts[file] = Path(file).read_text(encoding="utf-8").splitlines()
            except (OSError, UnicodeDecodeError):
                return None
        lines = self._texts[file]
        return lines[line - 1] if 1 <= line <= len(lines) else None


#: One cache for the whole process: a spec file's text is registered when it is parsed.
SOURCES = SourceCache()


@dataclass
class DiagnosticBag:
    """Collects diagnostics of one stage; ``raise_if_errors`` ends the stage if any is an error."""

    items: list[Diagnostic] = field(default_factory=list)

    def error(self, message: str, span: Span | None = None, hint: str | None = None, code: str | None = None) -> None:
        self.items.append(Diagnostic(message, span, Severity.ERROR, hint, code))

    def warning(self, message: str, span: Span | None = None, hint: str | None = None, code: str | None = None) -> None:
        self.items.append(Diagnostic(message, span, Severity.WARNING, hint, code))

    def extend(self, diagnostics: Iterable[Diagnostic]) -> None:
        self.items.extend(diagnostics)

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity is Severity.ERROR]

    def raise_if_errors(self) -> None:
        if self.errors:
            raise SpecError(tuple(self.items))


class SpecWarning(UserWarning):
    """A spec that is valid but most likely not what its author meant, issued with Python's
    :mod:`warnings` (so library callers filter or record it as any warning); the CLI renders
    its diagnostic like an error's, as ``file:line:col: warning: ...``."""

    def __init__(self, diagnostic: Diagnostic | str):
        # A str is a warning rebuilt from its rendered text (pytest-xdist ships warnings between
        # processes as their args): it keeps the text, without a span.
        if isinstance(diagnostic, str):
            diagnostic = Diagnostic(diagnostic, None, Severity.WARNING)
            super().__init__(diagnostic.message)
        else:
            super().__init__(diagnostic.render())
        self.diagnostic = diagnostic


def warn(diagnostic: Diagnostic) -> None:
    import warnings

    warnings.warn(SpecWarning(diagnostic), stacklevel=2)


class SpecError(Exception):
    """Bad input: one or more diagnostics. Rendered by the CLI, which then exits with status 2."""

    def __init__(self, diagnostics: Sequence[Diagnostic] | Diagnostic | str, span: Span | None = None,
                 hint: str | None = None):
        if isinstance(diagnostics, str):
            diagnostics = (Diagnostic(diagnostics, span, hint=hint),)
        elif isinstance(diagnostics, Diagnostic):
            diagnostics = (diagnostics,)
        self.diagnostics: tuple[Diagnostic, ...] = tuple(diagnostics)
        super().__init__("\n".join(d.render() for d in self.diagnostics))

    def render(self, sources: SourceCache | None = SOURCES) -> str:
        return "\n".join(d.render(sources) for d in self.diagnostics)


def spec_value(value: object) -> str:
    """A value as the spec language writes it, for messages: ``true``/``false``, not Python's.

    >>> spec_value(True), spec_value(2.5), spec_value(3)
    ('true', '2.5', '3')
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


class _Brief(reprlib.Repr):
    """A bounded repr in JSON's and YAML's spelling (``true``, ``null``, ``"text"``)."""

    def __init__(self) -> None:
        super().__init__()
        self.maxlevel, self.maxlist, self.maxtuple, self.maxdict, self.maxstring, self.maxother = 2, 4, 4, 4, 40, 40

    def repr_bool(self, value: bool, level: int) -> str:
        return "true" if value else "false"

    def repr_NoneType(self, value: None, level: int) -> str:
        return "null"

    def repr_str(self, value: str, level: int) -> str:
        return json.dumps(value if len(value) <= self.maxstring else value[:self.maxstring] + "...")


_BRIEF = _Brief()


def brief(value: object) -> str:
    """A value from a user's file for a message: at most a line, however large the value (a
    config's or snapshot's value may be megabytes, or an alias-expanded structure), in the
    spelling of JSON and YAML.

    >>> brief(True), brief(None), brief("up"), brief(1.5), brief(list(range(10**6)))
    ('true', 'null', '"up"', '1.5', '[0, 1, 2, 3, ...]')
    """
    return _BRIEF.repr(value)


def did_you_mean(name: str, candidates: Iterable[str]) -> str | None:
    """A hint naming the closest candidate, e.g. ``did you mean `player2`?``, or None."""
    close = difflib.get_close_matches(name, sorted(set(candidates)), n=1, cutoff=0.6)
    return f"did you mean `{close[0]}`?" if close else None
