"""`scmgc lsp` driven over stdio JSON-RPC as an editor drives it: one real server process for the
module, each test opening its own documents (copies of the bundled specs, broken on purpose)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from scmgc.diagnostics import SpecError
from scmgc.lsp.client import LspClient
from scmgc.syntax.format import format_text
from scmgc.syntax.parser import parse_text

pytestmark = pytest.mark.editor  # drives the language server over stdio (docs/testing.md)

ROOT = Path(__file__).resolve().parent.parent
WAREHOUSE = (ROOT / "specs/paper-warehouse.scmg").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def lsp(tmp_path_factory):
    root = tmp_path_factory.mktemp("workspace")
    shutil.copytree(ROOT / "examples", root / "examples")
    client = LspClient(cwd=ROOT)
    client.capabilities = client.initialize(root, {"expectCheck": False})["capabilities"]
    client.root = root
    yield client
    client.close()


def open_doc(lsp, name: str, text: str) -> tuple[str, list[dict]]:
    """Open ``name`` (under the workspace) with ``text``; its uri and first diagnostics."""
    path = lsp.root / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    uri = path.as_uri()
    lsp.notify("textDocument/didOpen", {"textDocument": {"uri": uri, "languageId": "scmg", "version": 1, "text": text}})
    return uri, diagnostics_of(lsp, uri)


def diagnostics_of(lsp, uri: str) -> list[dict]:
    return lsp.wait_notification("textDocument/publishDiagnostics", where=lambda p: p["uri"] == uri)["diagnostics"]


def change(lsp, uri: str, text: str, version: int = 2) -> list[dict]:
    lsp.notify("textDocument/didChange", {"textDocument": {"uri": uri, "version": version},
                                          "contentChanges": [{"text": text}]})
    return diagnostics_of(lsp, uri)


def at(uri: str, line: int, character: int) -> dict:
    """Request params for 1-based ``line`` and 0-based ``character``."""
    return {"textDocument": {"uri": uri}, "position": {"line": line - 1, "character": character}}


def rng(line: int, start: int, end: int, end_line: int | None = None) -> dict:
    """An LSP range from 1-based lines and 0-based characters."""
    return {"start": {"line": line - 1, "character": start}, "end": {"line": (end_line or line) - 1, "character": end}}


def test_capabilities(lsp):
    caps = lsp.capabilities
    for provider in ("hoverProvider", "completionProvider", "definitionProvider", "referencesProvider",
                     "renameProvider", "documentSymbolProvider", "documentFormattingProvider",
                     "semanticTokensProvider", "codeActionProvider"):
        assert caps.get(provider), provider


def test_syntax_error_then_fix(lsp):
    broken = "scmg m\nconst n = 1\nlabel a = n == 1\n"
    uri, diags = open_doc(lsp, "broken.scmg", broken)
    with pytest.raises(SpecError) as cli:
        parse_text(broken, str(lsp.root / "broken.scmg"))
    expected = cli.value.diagnostics[0]
    assert [(d["range"], d["message"], d["severity"]) for d in diags] == [
        (rng(3, 13, 14), f"{expected.message}\nhint: {expected.hint}", 1)]
    assert diags[0]["message"].startswith("equality is written with a single `=`")
    assert change(lsp, uri, "scmg m\nconst n = 1\nlabel a = n = 1\n") == []


def test_semantic_error_and_its_code_action(lsp):
    text = WAREHOUSE.replace("functional P1: <<player1, player2>>", "functional P1: <<player1, playr2>>")
    uri, diags = open_doc(lsp, "typo.scmg", text)
    assert [(d["message"], d["range"]) for d in diags] == [
        ("unknown player `playr2`\nhint: did you mean `player2`?", rng(41, 15, 58))]
    actions = lsp.request("textDocument/codeAction", {"textDocument": {"uri": uri}, "range": diags[0]["range"],
                                                      "context": {"diagnostics": diags}})
    assert [(a["title"], a["edit"]["changes"][uri]) for a in actions] == [
        ("Replace `playr2` with `player2`", [{"range": rng(41, 26, 32), "newText": "player2"}])]


def test_names_resolve_across_includes_and_errors_point_into_the_included_file(lsp):
    text = (ROOT / "examples/forbid-zones.scmg").read_text(encoding="utf-8").replace("any_at_goal]", "any_at_gaol]")
    uri, diags = open_doc(lsp, "examples/zones-typo.scmg", text)
    assert [(d["message"], d["range"]) for d in diags] == [
        ("unknown name `any_at_gaol`\nhint: did you mean `any_at_goal`?", rng(18, 37, 48))]
    part = lsp.root / "examples/parts/broken-part.scmg"
    part.write_text("// a part\nlabel oops = nothing_here\n", encoding="utf-8")
    main = "scmg with_part\ninclude \"parts/broken-part.scmg\"\n"
    lsp.notify("textDocument/didOpen", {"textDocument": {"uri": (lsp.root / "examples/with-part.scmg").as_uri(),
                                                         "languageId": "scmg", "version": 1, "text": main}})
    in_part = diagnostics_of(lsp, part.as_uri())
    assert [(d["message"].splitlines()[0], d["range"]) for d in in_part] == [("unknown name `nothing_here`", rng(2, 13, 25))]


def test_hover(lsp):
    uri, _ = open_doc(lsp, "hover.scmg", WAREHOUSE)
    cost = lsp.request("textDocument/hover", at(uri, 45, len("safety S1: <<player1, player2>> Pmax=? [F ")))["contents"]["value"]
    assert "**cost** `collision`" in cost and "cost collision limit 0" in cost and "limit: `0.0`" in cost
    r1 = lsp.request("textDocument/hover", at(uri, 23, 7))["contents"]["value"]
    assert "starts at `(0, 0)`, capacity 1" in r1 and "kinematics: `absolute`" in r1
    label = lsp.request("textDocument/hover", at(uri, 41, 52))["contents"]["value"]
    assert "label reach_target = any r: at(r, goal) and carrying(r)" in label
    predicate = lsp.request("textDocument/hover", at(uri, 37, 29))["contents"]["value"]
    assert predicate.startswith("`at(robot, zone)`: r stands on a cell of the zone")
    keyword = lsp.request("textDocument/hover", at(uri, 33, 2))["contents"]["value"]
    assert keyword.startswith("`cost NAME[(r)] [= condition] limit c`")
    operator = lsp.request("textDocument/hover", at(uri, 41, 36))["contents"]["value"]
    assert operator.startswith("`Pmax=? [path]`")


def labels(items) -> list[str]:
    return [i["label"] for i in items["items"]]


def test_completion_in_a_coalition_and_a_zone_argument(lsp):
    text = WAREHOUSE + "label near = at(r1, \nproperty q: <<pl\nlabel anywhere = any r: at(r, \n"
    uri, _ = open_doc(lsp, "complete.scmg", text)
    lines = text.splitlines()
    in_call = lsp.request("textDocument/completion", at(uri, len(lines) - 2, len("label near = at(r1, ")))
    assert labels(in_call) == ["goal", "shelf", "corridor"]
    in_coalition = lsp.request("textDocument/completion", at(uri, len(lines) - 1, len("property q: <<pl")))
    assert labels(in_coalition) == ["player1", "player2"]
    robot_arg = lsp.request("textDocument/completion", at(uri, len(lines) - 2, len("label near = at(")))
    assert labels(robot_arg) == ["r1", "r2"]
    quantified = lsp.request("textDocument/completion", at(uri, len(lines), len("label anywhere = any r: at(r, ")))
    assert labels(quantified) == ["goal", "shelf", "corridor"]
    bound = lsp.request("textDocument/completion", at(uri, len(lines), len("label anywhere = any r: at(")))
    assert labels(bound) == ["r", "r1", "r2"]
    anywhere = labels(lsp.request("textDocument/completion", at(uri, 38, 0)))
    assert {"reach_target", "safe", "collision", "r1", "same_cell", "Pmax", "label", "robot"} <= set(anywhere)


def test_definition_and_references_across_includes(lsp):
    main = (ROOT / "examples/forbid-zones.scmg").read_text(encoding="utf-8")
    uri, _ = open_doc(lsp, "examples/forbid-zones.scmg", main)
    target = lsp.request("textDocument/definition", at(uri, 18, 45))
    common = (lsp.root / "examples/parts/forbid-zones-common.scmg").as_uri()
    assert target == {"uri": common, "range": rng(4, 6, 17)}
    refs = lsp.request("textDocument/references", {**at(uri, 12, 7), "context": {"includeDeclaration": True}})
    assert sorted((r["range"]["start"]["line"] + 1, r["range"]["start"]["character"]) for r in refs) == [
        (12, 6), (15, 7), (15, 20), (15, 36), (16, 28), (18, 18), (19, 23)]
    assert all(r["uri"] == uri for r in refs)


def test_references_of_a_cost_and_rename_of_a_player(lsp):
    uri, _ = open_doc(lsp, "rename.scmg", WAREHOUSE)
    refs = lsp.request("textDocument/references", {**at(uri, 33, 6), "context": {"includeDeclaration": False}})
    assert [(r["range"]["start"]["line"] + 1, r["range"]["start"]["character"]) for r in refs] == [
        (38, 14), (42, 39), (45, 42), (48, 60)]  # `!collision`, R{"collision"}, [F collision], cost_limit
    edit = lsp.request("textDocument/rename", {**at(uri, 41, 20), "newName": "alpha"})  # in <<player1, ...>>
    edits = edit["changes"][uri]
    assert sorted((e["range"]["start"]["line"] + 1, e["range"]["start"]["character"]) for e in edits) == [
        (26, 7), (41, 17), (42, 17), (43, 17), (45, 13)]
    lines = WAREHOUSE.splitlines()
    for e in edits:
        n, a, b = e["range"]["start"]["line"], e["range"]["start"]["character"], e["range"]["end"]["character"]
        assert lines[n][a:b] == "player1" and e["newText"] == "alpha"
        lines[n] = lines[n][:a] + "alpha" + lines[n][b:]
    renamed = "\n".join(lines) + "\n"
    assert renamed == WAREHOUSE.replace("player1", "alpha")
    assert change(lsp, uri, renamed) == []
    with pytest.raises(RuntimeError, match="already declared"):
        lsp.request("textDocument/rename", {**at(uri, 26, 8), "newName": "player2"})


def semantic_tokens(lsp, uri: str) -> list[tuple[int, int, int, str]]:
    """The document's semantic tokens decoded: (0-based line, column, length, type)."""
    data = lsp.request("textDocument/semanticTokens/full", {"textDocument": {"uri": uri}})["data"]
    legend = lsp.capabilities["semanticTokensProvider"]["legend"]["tokenTypes"]
    line = col = 0
    decoded = []
    for i in range(0, len(data), 5):
        line += data[i]
        col = data[i + 1] if data[i] else col + data[i + 1]
        decoded.append((line, col, data[i + 2], legend[data[i + 3]]))
    return decoded


def test_document_symbols_formatting_and_semantic_tokens(lsp):
    messy = WAREHOUSE.replace("robot r2 at (9, 0)", "   robot r2 at (9, 0)  ").replace("kinematics absolute", "\n\n\nkinematics absolute")
    uri, _ = open_doc(lsp, "outline.scmg", messy)
    symbols = lsp.request("textDocument/documentSymbol", {"textDocument": {"uri": uri}})
    assert [(s["name"], s["detail"]) for s in symbols] == [
        ("tiny", "layout"), ("r1", "robot"), ("r2", "robot"), ("player1", "player"), ("player2", "player"),
        ("collision", "cost"), ("delivery", "reward"), ("reach_target", "label"), ("safe", "label"),
        ("P1", "property"), ("P2", "property"), ("P3", "property"), ("S1", "property")]
    edits = lsp.request("textDocument/formatting", {"textDocument": {"uri": uri}, "options": {"tabSize": 2, "insertSpaces": True}})
    assert len(edits) == 1 and edits[0]["newText"] == format_text(messy) == WAREHOUSE
    decoded = semantic_tokens(lsp, uri)
    assert (0, 0, len(messy.splitlines()[0]), "comment") in decoded
    lines = messy.splitlines()
    n = next(i for i, text in enumerate(lines) if text.startswith("label safe"))
    assert (n, 0, 5, "keyword") in decoded and (n, 6, 4, "macro") in decoded and (n, 14, 9, "event") in decoded


def test_expect_check_warns_when_an_expectation_fails(tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    client = LspClient(cwd=ROOT)
    try:
        client.initialize(tmp_path, {"expectCheck": True, "expectCheckTimeout": 120})
        path = tmp_path / "examples/forbid-zones.scmg"
        text = path.read_text(encoding="utf-8").replace("[F any_at_goal] expect 1.0", "[F any_at_goal] expect 0.5")
        uri = path.as_uri()
        client.notify("textDocument/didOpen", {"textDocument": {"uri": uri, "languageId": "scmg", "version": 1, "text": text}})
        assert diagnostics_of(client, uri) == []  # syntax and semantics: clean
        warned = diagnostics_of(client, uri)  # then the fast check's result
        assert [(d["severity"], d["range"]["start"], d["message"].splitlines()[0]) for d in warned] == [
            (2, {"line": 17, "character": 0},
             "property `reach` does not meet its expectation: the embedded engine computes 1, the spec expects 0.5")]
    finally:
        client.close()


def test_definition_of_a_renamed_modules_variable(lsp):
    uri, diags = open_doc(lsp, "listing.scmg", (ROOT / "specs/paper-listing.scmg").read_text(encoding="utf-8"))
    assert diags == []
    guard = lsp.request("textDocument/definition", at(uri, 36, 35))  # `r2_x` in robot1's [up1] guard
    assert guard == {"uri": uri, "range": rng(45, 9, 13)}  # declared by `r1_x = r2_x` in robot2's renaming
    variable = lsp.request("textDocument/definition", at(uri, 36, 14))  # `r1_y`
    assert variable == {"uri": uri, "range": rng(33, 2, 6)}


def test_a_part_opened_beside_its_spec_is_answered_by_the_spec(lsp):
    main = "scmg parts_demo\ninclude \"parts/forbid-zones-common.scmg\"\n" + \
        'layout small = """\n  .xg\n"""\nrobot r1 at (0, 0)\nproperty p: <<r1>> Pmax=? [F any_at_goal]\n'
    main_uri, diags = open_doc(lsp, "examples/parts-demo.scmg", main)
    assert diags == []
    part = lsp.root / "examples/parts/forbid-zones-common.scmg"
    lsp.notify("textDocument/didOpen", {"textDocument": {"uri": part.as_uri(), "languageId": "scmg", "version": 1,
                                                         "text": part.read_text(encoding="utf-8")}})
    assert diagnostics_of(lsp, part.as_uri()) == []  # no "the spec has no `scmg NAME` header"
    refs = lsp.request("textDocument/references", {**at(part.as_uri(), 4, 8), "context": {"includeDeclaration": True}})
    assert (True, 7) in {(r["uri"] == main_uri, r["range"]["start"]["line"] + 1) for r in refs}
    assert (part.as_uri(), 3) in {(r["uri"], r["range"]["start"]["line"]) for r in refs}  # the declaration


def test_expect_check_is_off_by_a_setting_and_cancelled_by_the_next_edit():
    from scmgc.lsp.analysis import Analyzer
    from scmgc.lsp.server import ScmgServer

    server = ScmgServer()
    server.expect_delay = 0  # start at once (the server waits for typing to pause)
    path = str(ROOT / "specs/paper-warehouse.scmg")  # seconds to check: still running at the next edit
    analysis = Analyzer().analyse(path, WAREHOUSE)
    assert analysis.checked is not None
    server.expect_check = False
    server._start_expect_check(analysis)
    assert server._checks == {}  # off: no child started
    server.expect_check = True
    server._start_expect_check(analysis)
    first = server._checks[path]
    server._start_expect_check(Analyzer().analyse(path, WAREHOUSE))  # the next edit
    assert first.wait(timeout=30) == -9  # killed, not finished
    second = server._checks[path]
    server._kill_check(path)
    assert second.wait(timeout=30) == -9 and server._checks == {}


def test_yaml_spec_diagnostics_and_quick_fix(lsp):
    uri, diags = open_doc(lsp, "typo.yaml", "scmg: m\nrobotz: []\n")
    assert [(d["message"], d["range"]) for d in diags] == [
        ("unknown key `robotz`\nhint: did you mean `robots`?", rng(2, 0, 6))]
    actions = lsp.request("textDocument/codeAction", {"textDocument": {"uri": uri}, "range": diags[0]["range"],
                                                      "context": {"diagnostics": diags}})
    assert [a["edit"]["changes"][uri] for a in actions] == [[{"range": rng(2, 0, 6), "newText": "robots"}]]
    assert lsp.request("textDocument/semanticTokens/full", {"textDocument": {"uri": uri}})["data"] == []


def test_spec_warnings_are_published_as_the_cli_prints_them(lsp):
    # A layout without shelf cells: the front end warns (every carry property is 0); the server
    # publishes it as a warning (severity 2) at the layout, with the CLI's message and hint.
    text = 'scmg noshelf\nlayout w = """\n  ...\n  .g.\n"""\nrobot r1 at (0, 0)\n'
    uri, diags = open_doc(lsp, "noshelf.scmg", text)
    assert [d["severity"] for d in diags] == [2]
    assert diags[0]["message"].startswith("the layout has no shelf cells: no robot can load")
    assert "hint: mark shelves with `x` in the grid" in diags[0]["message"]
    assert diags[0]["range"]["start"]["line"] == 1
    # with a shelf, the warning goes
    assert change(lsp, uri, text.replace("  ...\n", "  .x.\n")) == []


def test_quantified_forbid_rules(lsp):
    """`forbid all r: ... when any s != r: ...` as refinement writes it: no diagnostics, hover on
    the quantifiers, keywords and variables as semantic tokens, the bound robots completed."""
    text = (ROOT / "examples/refinement/three_robots.refined.scmg").read_text(encoding="utf-8")
    uri, diagnostics = open_doc(lsp, "quantified.scmg", text)
    assert diagnostics == []
    lines = text.splitlines()
    n = next(i for i, line in enumerate(lines) if line.startswith("forbid all r: r.left when any s < r:"))
    rule = lines[n]
    hover_all = lsp.request("textDocument/hover", at(uri, n + 1, rule.index("all") + 1))["contents"]["value"]
    assert "`forbid all r: r.ACTION when ...`: one rule per robot" in hover_all
    hover_any = lsp.request("textDocument/hover", at(uri, n + 1, rule.index("any") + 1))["contents"]["value"]
    assert "`any s < r:`" in hover_any and "declared before r" in hover_any
    on_rule = [(rule[col:col + length], kind) for line, col, length, kind in semantic_tokens(lsp, uri) if line == n]
    assert on_rule[:9] == [("forbid", "keyword"), ("all", "keyword"), ("r", "variable"), ("r", "variable"),
                           ("left", "variable"), ("when", "keyword"), ("any", "keyword"), ("s", "variable"),
                           ("r", "variable")]
    assert on_rule[-1] == (rule[rule.index("//"):], "comment")
    typing = text + "forbid all r: r.up when any s != r: same_cell(\n"
    change(lsp, uri, typing)
    bound = lsp.request("textDocument/completion", at(uri, len(lines) + 1, len("forbid all r: r.up when any s != r: same_cell(")))
    assert labels(bound) == ["r", "s", "r1", "r2", "r3"]
