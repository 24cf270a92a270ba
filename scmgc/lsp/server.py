"""``scmgc lsp``: the language server (pygls, stdio).

Each open document is analysed on open and on every change (:mod:`scmgc.lsp.analysis`) and its
diagnostics published; documents that include a changed one are analysed again. Analyses run
on a worker thread, debounced, a stale one stopped by the next edit (:mod:`scmgc.lsp.scheduler`),
so requests are answered meanwhile from the last analysis; the name index a request reads, the
formatting and the semantic tokens are built on threads too. A document over ``maxDocumentSize`` bytes (an initialization option; the CLI's
limit by default) is not analysed: it gets one diagnostic saying so. After an
analysis without errors, once typing pauses, a fast check runs in a child process
(:mod:`scmgc.lsp.expect_check`) and a failed ``expect`` is published as a warning; the next edit
cancels or kills it, a time cap stops it, and ``initializationOptions`` / ``scmg`` settings
``{"expectCheck": false}`` turn it off. The requests read the document's index, built from the
declarations that parse.
"""

from __future__ import annotations

import asyncio
import json
import re
import subprocess
import sys
import threading

from lsprotocol import types as T
from pygls.lsp.server import LanguageServer
from pygls.uris import from_fs_path, to_fs_path

from scmgc import __version__
from scmgc.diagnostics import Diagnostic, Severity, Span, SpecError
from scmgc.lsp.analysis import Analysis, Analyzer
from scmgc.lsp.index import Index
from scmgc.lsp.completion import complete
from scmgc.lsp.convert import lsp_diagnostic, occurrence_range, span_range
from scmgc.lsp.docs import word_doc
from scmgc.lsp.hover import definition_markdown
from scmgc.lsp.scheduler import CheckScheduler, Job
from scmgc.lsp.semantic import LEGEND, semantic_tokens
from scmgc.syntax.format import format_checked
from scmgc.syntax.limits import MAX_SPEC_BYTES

COMPLETION_KINDS = {
    "keyword": T.CompletionItemKind.Keyword, "predicate": T.CompletionItemKind.Function,
    "operator": T.CompletionItemKind.Operator, "constant": T.CompletionItemKind.Constant,
    "variable": T.CompletionItemKind.Variable, "formula": T.CompletionItemKind.Function,
    "label": T.CompletionItemKind.Constant, "player": T.CompletionItemKind.Class,
    "robot": T.CompletionItemKind.Struct, "zone": T.CompletionItemKind.EnumMember,
    "cost": T.CompletionItemKind.Event, "reward": T.CompletionItemKind.Event,
    "module": T.CompletionItemKind.Module, "property": T.CompletionItemKind.Property,
    "layout": T.CompletionItemKind.Value,
}
SYMBOL_KINDS = {
    "robot": T.SymbolKind.Struct, "player": T.SymbolKind.Class, "cost": T.SymbolKind.Event,
    "reward": T.SymbolKind.Event, "label": T.SymbolKind.Boolean, "formula": T.SymbolKind.Function,
    "property": T.SymbolKind.Property, "constant": T.SymbolKind.Constant, "zone": T.SymbolKind.EnumMember,
    "module": T.SymbolKind.Module, "layout": T.SymbolKind.Namespace, "variable": T.SymbolKind.Variable,
}
NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
WORD_AT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*|<<")
TOO_LARGE = "document-too-large"
EXPECT_CHECK_TIMEOUT_S = 20.0
EXPECT_CHECK_DELAY_S = 0.5  # after the last edit
CHECK_DELAY_S = 0.05  # in a burst of edits, an analysis waits until the text is left alone this long


class ScmgServer(LanguageServer):
    def __init__(self) -> None:
        super().__init__("scmgc", __version__)
        self.analyses: dict[str, Analysis] = {}
        self.analyzer = Analyzer(self._open_text)
        self.checks = CheckScheduler(self._check, self._hand_over, CHECK_DELAY_S)
        self.max_document_size = MAX_SPEC_BYTES
        self._loop: asyncio.AbstractEventLoop | None = None
        self.expect_check = True
        self.expect_timeout = EXPECT_CHECK_TIMEOUT_S
        self.expect_delay = EXPECT_CHECK_DELAY_S
        self._checks: dict[str, subprocess.Popen] = {}
        self._timers: dict[str, threading.Timer] = {}
        self._last_index: dict[str, Index] = {}
        self._lock = threading.Lock()

    # --- documents ---

    def _open_text(self, path: str) -> str | None:
        for doc in list(self.workspace.text_documents.values()):
            if doc.path == path:
                return doc.source
        return None

    def refresh(self, uri: str) -> None:
        """Schedule the document's analysis (on the event loop: it returns at once)."""
        doc = self.workspace.get_text_document(uri)
        try:
            self._loop = asyncio.get_running_loop()
        except RuntimeError:
            self._loop = None  # called outside the server (a test): results are taken at once
        size = len(doc.source.encode("utf-8"))
        if size > self.max_document_size:
            self.checks.cancel(doc.path)
            self._kill_check(doc.path)
            self._accept(Analysis(doc.path, doc.source, [too_large(doc.path, size, self.max_document_size)], None,
                                  texts={doc.path: doc.source}))
            return
        self.checks.submit(doc.path, doc.source)

    def _check(self, job: Job, checkpoint) -> Analysis:
        """The analysis of ``job`` (on the worker thread; its index is built when a request needs it)."""
        return self.analyzer.analyse(job.path, job.text, checkpoint)

    async def indexed(self, uri: str) -> None:
        """Build, on a thread, the index of every analysis a request on ``uri`` reads (seconds
        for a large document: never on the event loop); newer analyses may come in meanwhile."""
        path = to_fs_path(uri)
        for _ in range(3):
            pending = [a for a in [*self.includers(path), self.analyses.get(path)] if a is not None and not a.index_ready]
            if not pending:
                return
            await asyncio.to_thread(lambda: [a.index for a in pending])

    def _hand_over(self, job: Job, analysis: Analysis) -> None:
        if self._loop is None:
            self._take(job, analysis)
        else:
            self._loop.call_soon_threadsafe(self._take, job, analysis)

    def _take(self, job: Job, analysis: Analysis) -> None:
        if not self.checks.is_current(job):
            return  # a newer edit came in while the result was on its way
        self._accept(analysis)
        if job.refresh_includers:
            for other in self.includers(job.path):  # their diagnostics and names depend on this text
                text = self._open_text(other.path)
                if text is not None:
                    self.checks.submit(other.path, text, refresh_includers=False)

    def _accept(self, analysis: Analysis) -> None:
        self.analyses[analysis.path] = analysis
        self.publish(analysis)
        self._start_expect_check(analysis)

    def includers(self, path: str) -> list[Analysis]:
        """The analyses of open documents that include ``path`` (they see the names both define)."""
        return [a for a in self.analyses.values() if a.path != path and path in a.texts]

    def includer(self, path: str) -> Analysis | None:
        return next(iter(self.includers(path)), None)

    def occurrences(self, uri: str, name: str) -> list:
        """Every place ``name`` is written, seen from each open spec that includes the document
        (a part may be shared by several specs), or from the document itself."""
        path = to_fs_path(uri)
        seen: dict = {}
        for analysis in self.includers(path) or [self.analyses.get(path)]:
            if analysis is not None and analysis.index is not None:
                for o in analysis.index.occurrences_of(name):
                    seen.setdefault((o.file, o.line, o.column), o)
        return sorted(seen.values(), key=lambda o: (o.file, o.line, o.column))

    def publish(self, analysis: Analysis, extra: list[Diagnostic] = ()) -> None:  # type: ignore[assignment]
        for path, diagnostics in analysis.diagnostics_by_file().items():
            if path == analysis.path and self.includer(path) is not None:
                continue  # a part of an open spec: the spec's analysis speaks for it (no "no header" noise)
            lines = analysis.texts.get(path, "").splitlines()
            items = [lsp_diagnostic(d, lines) for d in list(diagnostics) + [e for e in extra if _file(e) == path]]
            self.text_document_publish_diagnostics(T.PublishDiagnosticsParams(from_fs_path(path), items))

    def close(self, uri: str) -> None:
        path = to_fs_path(uri)
        self.checks.cancel(path)
        self._kill_check(path)
        self.analyses.pop(path, None)
        self.analyzer.forget(path)
        self.text_document_publish_diagnostics(T.PublishDiagnosticsParams(uri, []))

    # --- the fast check of `expect` ---

    def _kill_check(self, path: str) -> None:
        with self._lock:
            proc = self._checks.pop(path, None)
            timer = self._timers.pop(path, None)
        if timer is not None:
            timer.cancel()
        if proc is not None and proc.poll() is None:
            proc.kill()

    def _start_expect_check(self, analysis: Analysis) -> None:
        """Check ``analysis``'s expectations once typing pauses for ``expect_delay`` seconds
        (a child per keystroke would cost a Python start-up each); the next edit cancels it."""
        self._kill_check(analysis.path)
        if not self.expect_check or analysis.checked is None or not analysis.path.endswith(".scmg"):
            return
        if not any(getattr(p, "expect", None) is not None for p in analysis.checked.properties):  # type: ignore[attr-defined]
            return
        try:  # the handlers run on the event loop; the answer is sent from it, not from a thread
            deliver = asyncio.get_running_loop().call_soon_threadsafe
        except RuntimeError:
            deliver = _call
        if self.expect_delay <= 0:
            self._launch(analysis, deliver)
            return
        timer = threading.Timer(self.expect_delay, self._launch, (analysis, deliver, True))
        with self._lock:
            self._timers[analysis.path] = timer
        timer.start()

    def _launch(self, analysis: Analysis, deliver, only_if_current: bool = False) -> None:
        with self._lock:
            if only_if_current and self.analyses.get(analysis.path) is not analysis:
                return
            self._timers.pop(analysis.path, None)
            proc = subprocess.Popen([sys.executable, "-m", "scmgc.lsp.expect_check"], stdin=subprocess.PIPE,
                                    stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
            self._checks[analysis.path] = proc
        threading.Thread(target=self._finish_expect_check, args=(analysis, proc, deliver), daemon=True).start()

    def _finish_expect_check(self, analysis: Analysis, proc: subprocess.Popen, deliver) -> None:
        try:
            out, _ = proc.communicate(json.dumps({"path": analysis.path, "text": analysis.text}),
                                      timeout=self.expect_timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            return
        with self._lock:
            if self._checks.get(analysis.path) is not proc or self.analyses.get(analysis.path) is not analysis:
                return  # a newer edit superseded this check
            self._checks.pop(analysis.path, None)
        try:
            failed = json.loads(out).get("failed", [])
        except ValueError:
            return
        warnings = [
            Diagnostic(f"property `{f['name']}` does not meet its expectation: the embedded engine computes "
                       f"{f['value']}, the spec expects {f['expected']}", Span(*f["span"]), Severity.WARNING,
                       hint="`scmgc check` shows the witness; fix the spec or the expect value", code="expect")
            for f in failed
        ]
        deliver(self._publish_if_current, analysis, warnings)

    def _publish_if_current(self, analysis: Analysis, warnings: list[Diagnostic]) -> None:
        if self.analyses.get(analysis.path) is analysis:  # no edit came in meanwhile
            self.publish(analysis, warnings)

    # --- requests ---

    def last_index(self, analysis: Analysis | None) -> Index | None:
        """The analysis's index, or while the text does not parse, the last one that did."""
        if analysis is None:
            return None
        if analysis.index is not None:
            self._last_index[analysis.path] = analysis.index
            return analysis.index
        return self._last_index.get(analysis.path)

    def analysis_for(self, uri: str) -> Analysis | None:
        """The analysis whose index covers the document: an open document that includes it, else its own."""
        path = to_fs_path(uri)
        return self.includer(path) or self.analyses.get(path)


    def too_large(self, uri: str) -> bool:
        """Whether the open document ``uri`` is over the size limit (its analysis says so)."""
        analysis = self.analyses.get(to_fs_path(uri))
        return analysis is not None and any(d.code == TOO_LARGE for d in analysis.diagnostics)


def too_large(path: str, size: int, limit: int) -> Diagnostic:
    return Diagnostic(f"this document is {size:,} bytes, over the language server's limit of {limit:,} bytes: "
                      "it is not checked", Span(path, 1, 1), Severity.WARNING, code=TOO_LARGE,
                      hint='raise the limit with the initialization option `maxDocumentSize` (bytes), e.g. '
                           f'{{"maxDocumentSize": {max(2 * limit, 2 * size):d}}}; `scmgc` itself reads specs of '
                           f"at most {MAX_SPEC_BYTES:,} bytes")


def _call(fn, *args) -> None:
    fn(*args)


def _file(d: Diagnostic) -> str | None:
    return d.span.file if d.span is not None else None


server = ScmgServer()


@server.feature(T.INITIALIZE)
def initialize(ls: ScmgServer, params: T.InitializeParams) -> None:
    _configure(ls, params.initialization_options)


@server.feature(T.WORKSPACE_DID_CHANGE_CONFIGURATION)
def did_change_configuration(ls: ScmgServer, params: T.DidChangeConfigurationParams) -> None:
    settings = params.settings
    _configure(ls, settings.get("scmg", settings) if isinstance(settings, dict) else None)


def _configure(ls: ScmgServer, options: object) -> None:
    """``expectCheck`` (bool), ``expectCheckTimeout`` (seconds, > 0), ``maxDocumentSize`` (bytes,
    > 0) and ``checkDelay`` (seconds, >= 0); a value of another type or range is ignored."""
    if not isinstance(options, dict):
        return
    if isinstance(options.get("expectCheck"), bool):
        ls.expect_check = options["expectCheck"]
    timeout = options.get("expectCheckTimeout")
    if _number(timeout) and timeout > 0:
        ls.expect_timeout = float(timeout)
    size = options.get("maxDocumentSize")
    if isinstance(size, int) and not isinstance(size, bool) and size > 0:
        ls.max_document_size = size
    delay = options.get("checkDelay")
    if _number(delay) and 0 <= delay <= 10:
        ls.checks.delay = float(delay)


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and value == value  # not NaN


@server.feature(T.TEXT_DOCUMENT_DID_OPEN)
def did_open(ls: ScmgServer, params: T.DidOpenTextDocumentParams) -> None:
    ls.refresh(params.text_document.uri)


@server.feature(T.TEXT_DOCUMENT_DID_CHANGE)
def did_change(ls: ScmgServer, params: T.DidChangeTextDocumentParams) -> None:
    ls.refresh(params.text_document.uri)


@server.feature(T.TEXT_DOCUMENT_DID_CLOSE)
def did_close(ls: ScmgServer, params: T.DidCloseTextDocumentParams) -> None:
    ls.close(params.text_document.uri)


def _occurrence(ls: ScmgServer, uri: str, pos: T.Position):
    analysis = ls.analysis_for(uri)
    if analysis is None or analysis.index is None:
        return None, None
    return analysis, analysis.index.at(to_fs_path(uri), pos.line + 1, pos.character + 1)


@server.feature(T.TEXT_DOCUMENT_HOVER)
async def hover(ls: ScmgServer, params: T.HoverParams) -> T.Hover | None:
    await ls.indexed(params.text_document.uri)
    analysis, occ = _occurrence(ls, params.text_document.uri, params.position)
    if occ is not None:
        text = definition_markdown(analysis.index.definitions[occ.name], analysis)  # type: ignore[union-attr]
        return T.Hover(T.MarkupContent(T.MarkupKind.Markdown, text), occurrence_range(occ))
    lines = ls.workspace.get_text_document(params.text_document.uri).lines
    line = lines[params.position.line] if params.position.line < len(lines) else ""
    for m in WORD_AT.finditer(line):
        if m.start() <= params.position.character <= m.end():
            doc = word_doc(m.group())
            if doc:
                rng = T.Range(T.Position(params.position.line, m.start()), T.Position(params.position.line, m.end()))
                return T.Hover(T.MarkupContent(T.MarkupKind.Markdown, doc), rng)
    return None


@server.feature(T.TEXT_DOCUMENT_COMPLETION, T.CompletionOptions(trigger_characters=["<", ",", "(", " "]))
async def completion(ls: ScmgServer, params: T.CompletionParams) -> T.CompletionList:
    await ls.indexed(params.text_document.uri)
    doc = ls.workspace.get_text_document(params.text_document.uri)
    lines = doc.lines
    line = lines[params.position.line] if params.position.line < len(lines) else ""
    analysis = ls.analysis_for(params.text_document.uri)
    if not doc.path.endswith(".scmg"):
        return T.CompletionList(is_incomplete=False, items=[])  # YAML: the schema's completion
    index = ls.last_index(analysis)
    items = [
        T.CompletionItem(c.label, kind=COMPLETION_KINDS.get(c.kind), detail=c.detail,
                         documentation=T.MarkupContent(T.MarkupKind.Markdown, c.documentation) if c.documentation else None,
                         insert_text=c.insert_text)
        for c in complete(line[: params.position.character], index)
    ]
    return T.CompletionList(is_incomplete=False, items=items)


@server.feature(T.TEXT_DOCUMENT_DEFINITION)
async def definition(ls: ScmgServer, params: T.DefinitionParams) -> T.Location | None:
    await ls.indexed(params.text_document.uri)
    analysis, occ = _occurrence(ls, params.text_document.uri, params.position)
    if occ is None:
        return None
    at = analysis.index.definitions[occ.name].at  # type: ignore[union-attr]
    return T.Location(from_fs_path(at.file), occurrence_range(at))


@server.feature(T.TEXT_DOCUMENT_REFERENCES)
async def references(ls: ScmgServer, params: T.ReferenceParams) -> list[T.Location]:
    await ls.indexed(params.text_document.uri)
    analysis, occ = _occurrence(ls, params.text_document.uri, params.position)
    if occ is None:
        return []
    return [T.Location(from_fs_path(o.file), occurrence_range(o)) for o in ls.occurrences(params.text_document.uri, occ.name)
            if params.context.include_declaration or not o.is_definition]


@server.feature(T.TEXT_DOCUMENT_PREPARE_RENAME)
async def prepare_rename(ls: ScmgServer, params: T.PrepareRenameParams) -> T.Range | None:
    await ls.indexed(params.text_document.uri)
    _, occ = _occurrence(ls, params.text_document.uri, params.position)
    return None if occ is None else occurrence_range(occ)


@server.feature(T.TEXT_DOCUMENT_RENAME)
async def rename(ls: ScmgServer, params: T.RenameParams) -> T.WorkspaceEdit | None:
    await ls.indexed(params.text_document.uri)
    analysis, occ = _occurrence(ls, params.text_document.uri, params.position)
    if occ is None:
        return None
    if not NAME.match(params.new_name):
        raise ValueError(f"`{params.new_name}` is not a name: a letter or `_`, then letters, digits or `_`")
    if params.new_name in analysis.index.definitions:  # type: ignore[union-attr]
        raise ValueError(f"`{params.new_name}` is already declared")
    changes: dict[str, list[T.TextEdit]] = {}
    for o in ls.occurrences(params.text_document.uri, occ.name):
        changes.setdefault(from_fs_path(o.file), []).append(T.TextEdit(occurrence_range(o), params.new_name))
    return T.WorkspaceEdit(changes=changes)


@server.feature(T.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
async def document_symbols(ls: ScmgServer, params: T.DocumentSymbolParams) -> list[T.DocumentSymbol]:
    await ls.indexed(params.text_document.uri)
    path = to_fs_path(params.text_document.uri)
    analysis = ls.analyses.get(path)
    if analysis is None or analysis.index is None:
        return []
    lines = analysis.text.splitlines()
    return [
        T.DocumentSymbol(d.name, SYMBOL_KINDS[d.kind], span_range(d.item.span, lines), occurrence_range(d.at),  # type: ignore[attr-defined]
                         detail=d.kind)
        for d in analysis.index.outline() if d.at.file == path
    ]


@server.feature(T.TEXT_DOCUMENT_FORMATTING)
async def formatting(ls: ScmgServer, params: T.DocumentFormattingParams) -> list[T.TextEdit] | None:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    if not doc.path.endswith(".scmg") or ls.too_large(params.text_document.uri):
        return None
    source = doc.source
    try:  # a parse and a re-parse: on a thread, so that other requests are answered meanwhile
        formatted = await asyncio.to_thread(format_checked, source, doc.path)
    except SpecError:
        return None  # text that does not parse is not formatted; its diagnostics say why
    if formatted == source:
        return []
    end = T.Position(len(source.splitlines(True)), 0)
    return [T.TextEdit(T.Range(T.Position(0, 0), end), formatted)]


@server.feature(T.TEXT_DOCUMENT_SEMANTIC_TOKENS_FULL, LEGEND)
async def semantic_tokens_full(ls: ScmgServer, params: T.SemanticTokensParams) -> T.SemanticTokens:
    path = to_fs_path(params.text_document.uri)
    await ls.indexed(params.text_document.uri)
    analysis = ls.analysis_for(params.text_document.uri)
    index = ls.last_index(analysis)
    doc = ls.workspace.get_text_document(params.text_document.uri)
    if not path.endswith(".scmg") or ls.too_large(params.text_document.uri):
        return T.SemanticTokens(data=[])  # YAML keeps its own highlighting; an unchecked document gets none
    return T.SemanticTokens(data=await asyncio.to_thread(semantic_tokens, doc.source, path, index))


_NAMED = re.compile(r"`([^`]+)`")


@server.feature(T.TEXT_DOCUMENT_CODE_ACTION,
                T.CodeActionOptions(code_action_kinds=[T.CodeActionKind.QuickFix]))
def code_action(ls: ScmgServer, params: T.CodeActionParams) -> list[T.CodeAction]:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    actions = []
    for d in params.context.diagnostics:
        fix = d.data.get("fix") if isinstance(d.data, dict) else None
        wrong = _NAMED.search(d.message)
        if not fix or wrong is None:
            continue
        rng = _name_in_range(doc.lines, d.range, wrong.group(1))
        if rng is None:
            continue
        edit = T.WorkspaceEdit(changes={params.text_document.uri: [T.TextEdit(rng, fix)]})
        actions.append(T.CodeAction(f"Replace `{wrong.group(1)}` with `{fix}`", kind=T.CodeActionKind.QuickFix,
                                    diagnostics=[d], edit=edit, is_preferred=True))
    return actions


def _name_in_range(lines: list[str], rng: T.Range, name: str) -> T.Range | None:
    """Where ``name`` is written inside ``rng`` (a diagnostic may cover a whole operator)."""
    pattern = re.compile(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])")
    for n in range(rng.start.line, min(rng.end.line, len(lines) - 1) + 1):
        line = lines[n]
        lo = rng.start.character if n == rng.start.line else 0
        hi = rng.end.character if n == rng.end.line else len(line)
        m = pattern.search(line, lo, max(hi, lo))
        if m:
            return T.Range(T.Position(n, m.start()), T.Position(n, m.end()))
    return None


def serve() -> None:
    server.start_io()
