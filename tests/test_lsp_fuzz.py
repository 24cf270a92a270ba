"""The editor tooling on fuzzed specs (the front end's mutations of the bundled specs): the
formatter is idempotent and keeps the AST and every comment; the incremental parse agrees with
the whole-file parse, errors included; the server's analysis, index, semantic tokens and
completion never fail."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from scmgc.diagnostics import SpecError
from scmgc.lsp.analysis import Analyzer
from scmgc.lsp.completion import complete
from scmgc.lsp.incremental import IncrementalParser
from scmgc.lsp.semantic import semantic_tokens
from scmgc.syntax.format import format_checked, format_text
from scmgc.syntax.parser import parse_text

pytestmark = pytest.mark.editor  # the language server's analysis under hypothesis (docs/testing.md)

ROOT = Path(__file__).resolve().parent.parent


def _load(name: str):
    # Test modules are not importable by name under --import-mode=importlib; share, not copy.
    spec = importlib.util.spec_from_file_location(name, ROOT / f"tests/{name}.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


_frontend, _fmt, _incremental = _load("test_fuzz_frontend"), _load("test_fmt"), _load("test_lsp_incremental")
TEXTS, mutated = _frontend.TEXTS, _frontend.mutated
_comments, outcome, whole = _fmt._comments, _incremental.outcome, _incremental.whole


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)
@given(mutated(TEXTS))
def test_fuzzed_specs_format_idempotently_without_changing_the_ast(text: str) -> None:
    try:
        before = parse_text(text, "fuzz.scmg")
    except SpecError:
        with pytest.raises(SpecError):
            format_checked(text, "fuzz.scmg")
        return
    once = format_checked(text, "fuzz.scmg")  # asserts the AST is unchanged
    assert parse_text(once, "fuzz.scmg") == before
    assert format_text(once) == once
    assert _comments(once) == _comments(text)



@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)
@given(mutated(TEXTS))
def test_fuzzed_specs(text: str) -> None:
    assert outcome(IncrementalParser("doc.scmg").parse, text) == outcome(whole, text)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)
@given(mutated(TEXTS))
def test_fuzzed_specs_never_break_the_servers_analysis(text: str) -> None:
    analysis = Analyzer().analyse("doc.scmg", text)
    if analysis.spec is None:  # the text does not parse: the CLI's syntax error
        assert (analysis.diagnostics[0].message, analysis.diagnostics[0].span) == outcome(whole, text)[1:3]
    index = analysis.index
    semantic_tokens(text, "doc.scmg", index)
    for line in text.splitlines()[:40]:
        complete(line, index)
