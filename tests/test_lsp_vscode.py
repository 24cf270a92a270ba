"""The VS Code extension (editors/vscode): its manifest names files that exist and the settings
the server reads; its TextMate grammar knows every built-in predicate and the quantifiers over
related robots (`forbid all r: ... when any s != r: ...`); the grammar passes
`vscode-tmgrammar-test` on the annotated samples (only where npx and the extension's
node_modules are installed: `cd editors/vscode && npm install`)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from scmgc.warehouse.model import BUILTIN_PREDICATES

pytestmark = pytest.mark.editor  # the VS Code extension (its grammar test needs npx) (docs/testing.md)

EXTENSION = Path(__file__).resolve().parent.parent / "editors/vscode"
MANIFEST = json.loads((EXTENSION / "package.json").read_text(encoding="utf-8"))
GRAMMAR = json.loads((EXTENSION / "syntaxes/scmg.tmLanguage.json").read_text(encoding="utf-8"))


def test_manifest_names_existing_files_and_the_servers_settings() -> None:
    contributes = MANIFEST["contributes"]
    paths = [contributes["languages"][0]["configuration"], contributes["grammars"][0]["path"],
             contributes["yamlValidation"][0]["url"], MANIFEST["main"]]
    assert [p for p in paths if not (EXTENSION / p).is_file()] == []
    assert contributes["grammars"][0]["scopeName"] == GRAMMAR["scopeName"] == "source.scmg"
    settings = set(contributes["configuration"]["properties"])
    assert settings == {"scmg.server.command", "scmg.server.args", "scmg.expectCheck", "scmg.expectCheckTimeout",
                        "scmg.maxDocumentSize"}
    client = (EXTENSION / "extension.js").read_text(encoding="utf-8")
    assert "expectCheck:" in client and "expectCheckTimeout:" in client  # what scmgc.lsp.server reads


def test_grammar_knows_every_builtin_predicate() -> None:
    pattern = next(p["match"] for p in GRAMMAR["repository"]["expression"]["patterns"]
                   if p.get("name") == "support.function.predicate.scmg")
    assert set(re.search(r"\(([^()]*)\)", pattern).group(1).split("|")) == set(BUILTIN_PREDICATES)  # type: ignore[union-attr]


QUANTIFIERS = [  # (line, the words the grammar marks as quantifiers)
    ("label reach = any r: at(r, goal)", ["any"]),
    ("forbid all r: r.up when any s != r: s.x = r.x & s.y = r.y - 1", ["all", "any"]),
    ("forbid all r: r.left when any s < r: s.x = r.x - 2", ["all", "any"]),
    ("forbid all r: r.right when any s > r: s.x = r.x + 2", ["all", "any"]),
    ("label crowded = all r: any s != r: adjacent(r, s)", ["all", "any"]),
    ("formula any_left = all + any", []),  # no variable and colon follow: not quantifiers
    ("forbid all r: r.up when any s <= r: s.x = r.x", ["all"]),  # `<=` relates no robots
]


@pytest.mark.parametrize("line, quantifiers", QUANTIFIERS)
def test_grammar_marks_quantifiers_over_related_robots(line, quantifiers) -> None:
    # the pattern is Oniguruma's, read here by Python's re (the constructs it uses mean the same in both)
    pattern = next(p["match"] for p in GRAMMAR["repository"]["expression"]["patterns"]
                   if p.get("name") == "keyword.operator.quantifier.scmg")
    assert re.findall(pattern, line) == quantifiers


@pytest.mark.skipif(shutil.which("npx") is None or not (EXTENSION / "node_modules/.bin/vscode-tmgrammar-test").exists(),
                    reason="npx or editors/vscode/node_modules is missing (cd editors/vscode && npm install)")
def test_grammar_passes_its_annotated_samples() -> None:
    run = subprocess.run(["npm", "test", "--silent"], cwd=EXTENSION, capture_output=True, text=True, timeout=120)
    samples = sorted(p.name for p in (EXTENSION / "tests").glob("*.scmg"))
    assert run.returncode == 0, run.stdout + run.stderr
    assert sorted(re.findall(r"tests/(\S+\.scmg) run successfuly", run.stdout)) == samples
