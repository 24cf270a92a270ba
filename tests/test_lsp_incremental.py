"""The language server's incremental parse is the whole-file parse: the same AST, every span,
and on bad input the same first diagnostic, on the bundled specs and edits (fuzzed specs:
tests/test_lsp_fuzz.py)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from scmgc.diagnostics import SpecError
from scmgc.lsp.incremental import IncrementalParser
from scmgc.syntax.parser import parse_text

pytestmark = pytest.mark.editor  # the language server's incremental parser (docs/testing.md)

ROOT = Path(__file__).resolve().parent.parent
BUNDLED = sorted((ROOT / "specs").glob("*.scmg")) + sorted((ROOT / "examples").rglob("*.scmg"))



def spans(node: object) -> list:
    """Every span in the tree, in order (spans are outside dataclass equality)."""
    out: list = []
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, tuple):
            stack.extend(reversed(n))
        elif dataclasses.is_dataclass(n) and not isinstance(n, type):
            for f in dataclasses.fields(n):
                value = getattr(n, f.name)
                if f.name in ("span", "text_span"):
                    out.append(value)
                else:
                    stack.append(value)
    return out


def outcome(parse, text: str):
    try:
        spec = parse(text)
    except SpecError as err:
        d = err.diagnostics[0]
        return ("error", d.message, d.span, d.hint)
    return ("spec", spec, spans(spec))


def whole(text: str):
    return parse_text(text, "doc.scmg")


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: str(p.relative_to(ROOT)))
def test_bundled_specs(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    assert outcome(IncrementalParser("doc.scmg").parse, text) == outcome(whole, text)


EDITS = {
    "in one declaration": ("label safe = !collision", "label safe = !collision & !at(r1, goal)", 1),
    "a new line": ("discount 0.99\n", "discount 0.99\n\nconst int extra = 3\n", 1),
    "a syntax error": ("label safe = !collision", "label safe = !collision &", None),
    "a second header": ("discount 0.99\n", "discount 0.99\nscmg again\n", None),
    "a keyword continuing a declaration": ("discount 0.99\n", "discount 0.99\nglobal g : [0..1]\ninit 0;\n", None),
}


@pytest.mark.parametrize("old, new, parsed", EDITS.values(), ids=EDITS.keys())
def test_edits_reparse_only_what_changed(old: str, new: str, parsed: int | None) -> None:
    text = (ROOT / "specs/paper-warehouse.scmg").read_text(encoding="utf-8")
    parser = IncrementalParser("doc.scmg")
    parser.parse(text)
    edited = text.replace(old, new)
    assert outcome(parser.parse, edited) == outcome(whole, edited)
    if parsed is not None:
        assert parser.parsed_chunks == parsed
