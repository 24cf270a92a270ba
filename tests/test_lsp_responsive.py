"""The language server stays responsive (issue 16): a document over the size limit gets exactly
one diagnostic saying so; checks run off the event loop, so requests are answered while a
100,000-line document is checked; a newer edit or closing a document stops its check, and only
the newest text's diagnostics are published. Through ``scmgc lsp`` over stdio, as an editor
drives it; the scheduler and the parser's checkpoints in-process."""

from __future__ import annotations

import queue
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.editor

from scmgc.lsp.client import LspClient
from scmgc.lsp.incremental import IncrementalParser, chunks
from scmgc.lsp.scheduler import CheckScheduler, Superseded
from scmgc.syntax.limits import MAX_SPEC_BYTES

ROOT = Path(__file__).resolve().parent.parent
WAREHOUSE = (ROOT / "specs/paper-warehouse.scmg").read_text(encoding="utf-8")
ANSWER_S = 10  # generous: the point is an answer at all while a check of tens of seconds runs


def grown(lines: int) -> str:
    """The paper's warehouse grown to ``lines`` lines by labels and properties (valid, checked)."""
    parts, i = [WAREHOUSE], 0
    count = WAREHOUSE.count("\n")
    while count < lines:
        parts.append(f"label l{i} = !collision   // label {i}\nproperty q{i}: <<player1>> Pmax=? [F l{i}]\n")
        count, i = count + 2, i + 1
    return "".join(parts)


def start(tmp_path: Path, options: dict | None = None) -> LspClient:
    client = LspClient(cwd=ROOT)
    client.initialize(tmp_path, {"expectCheck": False, **(options or {})})
    return client


def open_doc(client: LspClient, uri: str, text: str) -> None:
    client.notify("textDocument/didOpen", {"textDocument": {"uri": uri, "languageId": "scmg", "version": 1, "text": text}})


def diagnostics_of(client: LspClient, uri: str, timeout: float = 120) -> list[dict]:
    return client.wait_notification("textDocument/publishDiagnostics", timeout, lambda p: p["uri"] == uri)["diagnostics"]


def published_so_far(client: LspClient) -> list[dict]:
    out = []
    while True:
        try:
            out.append(client.notifications.get_nowait())
        except queue.Empty:
            return out


def hover_r1(client: LspClient, uri: str) -> str:
    """The hover text of robot ``r1``'s declaration (line 23 of the warehouse spec)."""
    answer = client.request("textDocument/hover", {"textDocument": {"uri": uri}, "position": {"line": 22, "character": 7}},
                            timeout=ANSWER_S)
    return answer["contents"]["value"]


def shut_down(client: LspClient) -> int:
    client.request("shutdown", timeout=ANSWER_S)
    client.notify("exit", {})
    return client.proc.wait(timeout=ANSWER_S)


OVERSIZE = {
    "10 MB of comments": "scmg big\n" + "// a comment line of forty characters.\n" * 262_144,
    "100,000 lines of declarations": grown(100_000),
}


@pytest.mark.parametrize("text", OVERSIZE.values(), ids=OVERSIZE.keys())
def test_a_document_over_the_limit_gets_exactly_the_size_diagnostic(tmp_path: Path, text: str) -> None:
    size = len(text.encode("utf-8"))
    assert size > MAX_SPEC_BYTES  # the default limit is the CLI's
    client = start(tmp_path)
    try:
        uri = (tmp_path / "big.scmg").as_uri()
        open_doc(client, uri, text)
        [diagnostic] = diagnostics_of(client, uri, timeout=ANSWER_S * 3)
        assert diagnostic["severity"] == 2 and diagnostic["code"] == "document-too-large"
        assert diagnostic["range"]["start"] == {"line": 0, "character": 0}
        message, hint = diagnostic["message"].split("\nhint: ")
        assert message == (f"this document is {size:,} bytes, over the language server's limit of "
                           f"{MAX_SPEC_BYTES:,} bytes: it is not checked")
        assert hint.startswith(f'raise the limit with the initialization option `maxDocumentSize` (bytes), '
                               f'e.g. {{"maxDocumentSize": {2 * size}}}')
        doc = {"textDocument": {"uri": uri}}
        assert client.request("textDocument/semanticTokens/full", doc, timeout=ANSWER_S) == {"data": []}
        assert client.request("textDocument/formatting", {**doc, "options": {"tabSize": 2, "insertSpaces": True}},
                              timeout=ANSWER_S) is None
        assert client.request("textDocument/documentSymbol", doc, timeout=ANSWER_S) == []
        small = WAREHOUSE.replace("label safe = !collision", "label safe = !colision")
        client.notify("textDocument/didChange", {"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"text": small}]})
        assert [d["message"].splitlines()[0] for d in diagnostics_of(client, uri)] == ["unknown name `colision`"]
        assert shut_down(client) == 0
    finally:
        client.proc.kill()


def test_requests_are_answered_while_a_100k_line_document_is_checked(tmp_path: Path) -> None:
    client = start(tmp_path, {"maxDocumentSize": 100 * MAX_SPEC_BYTES})
    try:
        small, big, third = ((tmp_path / name).as_uri() for name in ("small.scmg", "big.scmg", "third.scmg"))
        open_doc(client, small, WAREHOUSE)
        assert diagnostics_of(client, small) == []
        open_doc(client, big, grown(100_000))
        assert "starts at `(0, 0)`, capacity 1" in hover_r1(client, small)
        completion = client.request("textDocument/completion", {"textDocument": {"uri": small},
                                                                "position": {"line": 40, "character": 17}}, timeout=ANSWER_S)
        assert [item["label"] for item in completion["items"]] == ["player1", "player2"]  # after `<<`
        assert client.request("textDocument/formatting", {"textDocument": {"uri": small},
                                                          "options": {"tabSize": 2, "insertSpaces": True}}, timeout=ANSWER_S) == []
        # all answered before the check of the big document finished
        assert [m for m in published_so_far(client) if m["params"]["uri"] == big] == []
        client.notify("textDocument/didClose", {"textDocument": {"uri": big}})
        assert diagnostics_of(client, big, timeout=ANSWER_S) == []  # closing clears them
        # the big check stopped: a new document's diagnostics come now, not after it
        open_doc(client, third, WAREHOUSE.replace("label safe = !collision", "label safe = !colision"))
        assert [d["message"].splitlines()[0] for d in diagnostics_of(client, third, timeout=60)] == ["unknown name `colision`"]
        assert [m for m in published_so_far(client) if m["params"]["uri"] == big] == []  # no stale result
        assert shut_down(client) == 0
    finally:
        client.proc.kill()


def test_only_the_newest_texts_diagnostics_are_published(tmp_path: Path) -> None:
    client = start(tmp_path)
    try:
        uri = (tmp_path / "edited.scmg").as_uri()
        first = grown(4_000)  # seconds to check: the edit arrives long before that
        open_doc(client, uri, first)
        client.notify("textDocument/didChange", {"textDocument": {"uri": uri, "version": 2},
                                                 "contentChanges": [{"text": first + "label last = !colision\n"}]})
        diagnostics = diagnostics_of(client, uri, timeout=300)  # the first published: version 2's
        assert [d["message"].splitlines()[0] for d in diagnostics] == ["unknown name `colision`"]
        assert diagnostics[0]["range"]["start"]["line"] == first.count("\n")
        assert shut_down(client) == 0
    finally:
        client.proc.kill()


def test_a_checkpoint_stops_the_parse_and_the_chunks_parsed_stay_cached() -> None:
    text = grown(400)
    total = len(chunks(text))
    parser = IncrementalParser("doc.scmg")
    calls = []

    def checkpoint() -> None:
        calls.append(1)
        if len(calls) > 100:
            raise Superseded("doc.scmg")

    with pytest.raises(Superseded):
        parser.parse(text, checkpoint)
    parser.parse(text)
    assert parser.parsed_chunks == total - 100  # the first 100 chunks came from the cache


def test_the_scheduler_stops_a_superseded_check_and_delivers_only_the_newest() -> None:
    started, edited = threading.Event(), threading.Event()
    delivered: queue.Queue = queue.Queue()
    seen = []

    def check(job, checkpoint):
        seen.append(job.text)
        if job.text == "v1":
            started.set()
            edited.wait(ANSWER_S)
            checkpoint()  # raises: v2 was submitted meanwhile
        return job.text.upper()

    scheduler = CheckScheduler(check, lambda job, result: delivered.put(result), delay=0)
    scheduler.submit("a.scmg", "v1")
    assert started.wait(ANSWER_S)
    # while the worker is busy with v1:
    scheduler.submit("b.scmg", "w1")
    scheduler.cancel("b.scmg")  # closed before its check started: never checked
    scheduler.submit("d.scmg", "y1")
    scheduler.submit("d.scmg", "y2")  # only the newest text is checked
    scheduler.submit("a.scmg", "v2")
    edited.set()
    assert {delivered.get(timeout=ANSWER_S), delivered.get(timeout=ANSWER_S)} == {"V2", "Y2"}
    scheduler.submit("c.scmg", "x1")
    assert delivered.get(timeout=ANSWER_S) == "X1"
    assert sorted(seen) == ["v1", "v2", "x1", "y2"] and scheduler.superseded == 1 and delivered.empty()


def test_a_burst_of_edits_is_checked_once_it_pauses() -> None:
    delivered: queue.Queue = queue.Queue()
    scheduler = CheckScheduler(lambda job, checkpoint: job.text, lambda job, result: delivered.put(result), delay=60)
    before = time.monotonic()
    first = scheduler.submit("a.scmg", "t1")  # after a pause: due at once
    assert first.due <= time.monotonic() and delivered.get(timeout=ANSWER_S) == "t1"
    second = scheduler.submit("a.scmg", "t2")  # within 60 s of the last: waits for the burst to pause
    third = scheduler.submit("a.scmg", "t3")
    assert second.due >= before + 60 and third.due >= second.due
    assert not scheduler.is_current(second) and scheduler.is_current(third)
    scheduler.cancel("a.scmg")
    assert not scheduler.is_current(third) and delivered.empty()
