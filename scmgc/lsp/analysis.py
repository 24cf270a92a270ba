"""One document's analysis, as the language server keeps it: the front end run on the editor's
text (not the file on disk), includes resolved against the other open documents, every
diagnostic of parsing and semantic checking, and (lazily) the name index.

The front end is the CLI's: the same :class:`Diagnostic` values, so the same messages, spans
and hints. Parsing is incremental (:mod:`scmgc.lsp.incremental`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from scmgc.diagnostics import Diagnostic, DiagnosticBag, SpecError
from scmgc.frontend import parse_source
from scmgc.lsp.incremental import IncrementalParser
from scmgc.lsp.index import Index, build_index
from scmgc.syntax import ast as A
from scmgc.syntax.includes import resolve_includes
from scmgc.syntax.source import YAML_SUFFIXES, read_source

#: The text of an open document by path, or None (then the file on disk is read).
Overlay = Callable[[str], "str | None"]


@dataclass
class Analysis:
    path: str
    text: str
    diagnostics: list[Diagnostic]
    spec: A.Spec | None  # includes spliced in; None when the text does not parse
    #: What the index is built from: ``spec``, or when the text does not parse, its declarations that do.
    partial: A.Spec | None = None
    checked: object | None = None  # scmgc.sema.check.CheckedSpec when every check passed
    texts: dict[str, str] = field(default_factory=dict)  # this file and every file it includes
    _index: Index | None = None

    @property
    def index(self) -> Index | None:
        source = self.spec if self.spec is not None else self.partial
        if self._index is None and source is not None:
            self._index = build_index(source, self.texts)
        return self._index

    @property
    def index_ready(self) -> bool:
        """Whether reading :attr:`index` is free (built, or nothing to build it from)."""
        return self._index is not None or (self.spec is None and self.partial is None)

    def diagnostics_by_file(self) -> dict[str, list[Diagnostic]]:
        out: dict[str, list[Diagnostic]] = {path: [] for path in self.texts} | {self.path: []}
        for d in self.diagnostics:
            out.setdefault(d.span.file if d.span is not None else self.path, []).append(d)
        return out


class Analyzer:
    """Analyses documents as they change; keeps one incremental parser per document."""

    def __init__(self, overlay: Overlay = lambda path: None):
        self.overlay = overlay
        self._parsers: dict[str, IncrementalParser] = {}
        self._included: dict[str, tuple[str, A.Spec]] = {}  # path -> (text, AST) of included files

    def analyse(self, path: str, text: str, checkpoint: Callable[[], None] = lambda: None) -> Analysis:
        """``text``'s analysis as ``path``; ``checkpoint`` is called between declarations and
        stages, and may raise to stop a stale analysis (the server's, off its event loop)."""
        if Path(path).suffix in YAML_SUFFIXES:
            return self._analyse_yaml(path, text)
        parser = self._parsers.setdefault(path, IncrementalParser(path))
        texts = {path: text}
        try:
            spec = parser.parse(text, checkpoint)
        except SpecError as err:
            partial = self._with_includes(parser.parse_tolerant(text, checkpoint), path, texts, DiagnosticBag())
            return Analysis(path, text, list(err.diagnostics), None, partial, texts=texts)
        bag = DiagnosticBag()
        spec = self._with_includes(spec, path, texts, bag)
        checkpoint()
        return self._checked(Analysis(path, text, list(bag.items), spec, texts=texts))

    def _with_includes(self, spec: A.Spec, path: str, texts: dict[str, str], bag: DiagnosticBag) -> A.Spec:
        return resolve_includes(spec, Path(path), lambda p: self._parse_included(p, texts), bag)

    def forget(self, path: str) -> None:
        self._parsers.pop(path, None)

    def _parse_included(self, path: Path, texts: dict[str, str]) -> A.Spec:
        """An included file, from the editor if it is open there; parsed once per text."""
        text = self.overlay(str(path))
        if text is None:
            text = read_source(path)
        texts[str(path)] = text
        cached = self._included.get(str(path))
        if cached is None or cached[0] != text:
            cached = self._included[str(path)] = (text, parse_source(text, path))
        return cached[1]

    def _analyse_yaml(self, path: str, text: str) -> Analysis:
        texts = {path: text}
        try:
            spec = parse_source(text, path)
        except SpecError as err:
            return Analysis(path, text, list(err.diagnostics), None, texts=texts)
        bag = DiagnosticBag()
        spec = self._with_includes(spec, path, texts, bag)
        # The index reads .scmg tokens; a YAML document gets diagnostics only.
        return self._checked(Analysis(path, text, list(bag.items), None, texts=texts), spec)

    @staticmethod
    def _checked(analysis: Analysis, spec: A.Spec | None = None) -> Analysis:
        from scmgc.sema.check import check_spec

        spec = spec if spec is not None else analysis.spec
        if any(d.severity.value == "error" for d in analysis.diagnostics):
            return analysis
        with warnings.catch_warnings(record=True) as caught:  # analyses run on one thread (scheduler.py)
            warnings.simplefilter("always")
            try:
                analysis.checked = check_spec(spec, {})  # type: ignore[arg-type]
            except SpecError as err:
                analysis.diagnostics.extend(err.diagnostics)
        analysis.diagnostics.extend(spec_warnings(caught))
        return analysis


def spec_warnings(caught: list[warnings.WarningMessage]) -> list[Diagnostic]:
    """The diagnostics of the spec warnings among ``caught``: a stage that finds a valid spec
    most likely wrong issues a Python warning carrying its :class:`Diagnostic` (the CLI prints
    it as ``file:line:col: warning: ...``); the editor shows it as a warning too."""
    return [d for w in caught if isinstance(d := getattr(w.message, "diagnostic", None), Diagnostic)]
