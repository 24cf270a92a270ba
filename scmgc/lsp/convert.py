"""scmgc's positions and diagnostics as LSP values (0-based lines and characters).

A :class:`Span` without an end covers the token that starts there, as the CLI's caret does.
Columns are counted in characters; LSP counts UTF-16 units, which agree for the ASCII that
specs are written in (a non-BMP character before a position on its line would shift it).
"""

from __future__ import annotations

import re

from lsprotocol import types as T

from scmgc.diagnostics import Diagnostic, Severity, Span
from scmgc.lsp.index import Occurrence

_SEVERITY = {Severity.ERROR: T.DiagnosticSeverity.Error, Severity.WARNING: T.DiagnosticSeverity.Warning,
             Severity.NOTE: T.DiagnosticSeverity.Information}
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*'?|\"[^\"\n]*\"|[0-9.]+|\S")
_SUGGESTION = re.compile(r"did you mean `([^`]+)`\?")


def span_range(span: Span | None, lines: list[str]) -> T.Range:
    if span is None:
        return T.Range(T.Position(0, 0), T.Position(0, 0))
    start = T.Position(span.line - 1, span.column - 1)
    if span.end_line is not None and span.end_column is not None:
        return T.Range(start, T.Position(span.end_line - 1, span.end_column - 1))
    text = lines[span.line - 1] if 0 < span.line <= len(lines) else ""
    m = _WORD.match(text, span.column - 1)
    return T.Range(start, T.Position(span.line - 1, span.column - 1 + (len(m.group()) if m else 0)))


def occurrence_range(o: Occurrence) -> T.Range:
    return T.Range(T.Position(o.line - 1, o.column - 1), T.Position(o.line - 1, o.end_column - 1))


def lsp_diagnostic(d: Diagnostic, lines: list[str]) -> T.Diagnostic:
    """The CLI's message and hint; a ``did you mean `x`?`` hint becomes ``data.fix`` (a code action)."""
    message = d.message + (f"\nhint: {d.hint}" if d.hint else "")
    suggestion = _SUGGESTION.search(d.hint or "")
    data = {"fix": suggestion.group(1)} if suggestion else None
    return T.Diagnostic(span_range(d.span, lines), message, severity=_SEVERITY[d.severity],
                        code=d.code, source="scmgc", data=data)
