"""How fast `scmgc lsp` re-checks a 2,000-line spec on change (issue 11's target: under 200 ms
for syntax and semantics).

The spec is the paper's warehouse plus generated constants, formulas, labels and properties up
to ``--lines``. The real server is driven over stdio as an editor drives it (didChange → the
publishDiagnostics that answers it, the fast expect check off); each kind of edit is measured
``--repeats`` times and the median and worst printed, then the same analysis in-process, so the
time of the protocol and of the front end can be told apart:

- ``in-line edit``: one declaration's text changes (typing); one chunk is re-parsed;
- ``new line at top``: every later declaration moves down one line; cached ASTs are shifted;
- ``semantic error``: an unknown name (the checker's diagnostic);
- ``syntax error``: the text from the broken declaration to the end is parsed in one piece,
  so the error is the CLI's;
- ``first open``: the whole text is parsed (no chunk cached yet).

``--hover-while N`` adds issue 16's figure: a hover on the paper's warehouse spec, answered while
an N-line document (over the default size limit, so ``maxDocumentSize`` is raised) is being
checked; the median and worst of ``--hovers`` hovers, each up to ``--timeout`` seconds.
``--server-src DIR`` runs the server (both figures; the in-process column stays this tree's) from
another source tree (``git archive REV scmgc grammars | tar -x -C DIR``), for the figures before a
change.

Usage::

    python benchmarks/lsp.py                 # 2,000 lines, 9 repeats
    python benchmarks/lsp.py --lines 500 --repeats 3
    python benchmarks/lsp.py --lines 200 --repeats 1 --hover-while 100000
"""

from __future__ import annotations

import argparse
import queue
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from scmgc.lsp.analysis import Analyzer  # noqa: E402
from scmgc.lsp.client import LspClient  # noqa: E402


def big_spec(lines: int) -> str:
    """The paper's warehouse spec grown to ``lines`` lines by groups of four declarations."""
    parts = [(REPO / "specs/paper-warehouse.scmg").read_text(encoding="utf-8")]
    count, i = parts[0].count("\n"), 0
    while count < lines:
        parts.append(f"const int c{i} = {i % 7};\nformula f{i} = c{i} + 1 > 2;\n"
                     f"label l{i} = f{i} & !collision   // label {i}\n"
                     f"property q{i}: <<player1>> Pmax=? [F l{i}]  expect 1.0\n")
        count, i = count + 4, i + 1
    return "".join(parts)


def edits(text: str, k: int) -> dict[str, str]:
    """The k-th version of each kind of edit (distinct texts, so nothing is cached by accident)."""
    middle = f"label l{k + 10} = f{k + 10} & !collision"
    return {
        "in-line edit": text.replace(middle, f"label l{k + 10} = f{k + 10} & !collision & c{k} > 0"),
        "new line at top": text.replace("kinematics absolute\n", "kinematics absolute\n" + "\n" * (k + 1)),
        "semantic error": text.replace(middle, f"label l{k + 10} = f{k + 10} & !colision{k}"),
        "syntax error": text.replace(middle, f"label l{k + 10} = f{k + 10} & & {k}"),
    }


def over_stdio(text: str, repeats: int, server_src: Path | None = None) -> dict[str, list[float]]:
    times: dict[str, list[float]] = {}
    client = LspClient(cwd=server_src or REPO)  # `python -m scmgc.cli` imports from its cwd first
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.scmg"
        path.write_text(text, encoding="utf-8")
        uri = path.as_uri()
        client.initialize(Path(tmp), {"expectCheck": False})
        start = time.perf_counter()
        client.notify("textDocument/didOpen", {"textDocument": {"uri": uri, "languageId": "scmg", "version": 1, "text": text}})
        client.wait_notification("textDocument/publishDiagnostics")
        times["first open"] = [time.perf_counter() - start]
        version = 1
        for k in range(repeats):
            for kind, edited in edits(text, k).items():
                for body in (edited, text):  # the edit, then back (the back is not timed)
                    version += 1
                    start = time.perf_counter()
                    client.notify("textDocument/didChange", {"textDocument": {"uri": uri, "version": version},
                                                             "contentChanges": [{"text": body}]})
                    client.wait_notification("textDocument/publishDiagnostics")
                    if body is edited:
                        times.setdefault(kind, []).append(time.perf_counter() - start)
        client.close()
    return times


def hover_while_checking(lines: int, hovers: int, timeout: float, server_src: Path | None) -> tuple[list[float], str]:
    """Each hover's answer time (s) while a ``lines``-line document is checked, and what became of
    that check when the hovers were done."""
    client = LspClient(cwd=server_src or REPO)  # `python -m scmgc.cli` imports from its cwd first
    small = (REPO / "specs/paper-warehouse.scmg").read_text(encoding="utf-8")
    times: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        small_uri, big_uri = (Path(tmp) / "small.scmg").as_uri(), (Path(tmp) / "big.scmg").as_uri()
        client.initialize(Path(tmp), {"expectCheck": False, "maxDocumentSize": 10**9})
        client.notify("textDocument/didOpen", {"textDocument": {"uri": small_uri, "languageId": "scmg", "version": 1, "text": small}})
        client.wait_notification("textDocument/publishDiagnostics", timeout, lambda p: p["uri"] == small_uri)
        opened = time.perf_counter()
        client.notify("textDocument/didOpen", {"textDocument": {"uri": big_uri, "languageId": "scmg", "version": 1,
                                                                "text": big_spec(lines)}})
        hover = {"textDocument": {"uri": small_uri}, "position": {"line": 22, "character": 7}}  # robot r1
        for _ in range(hovers):
            start = time.perf_counter()
            try:
                client.request("textDocument/hover", hover, timeout=timeout)
            except queue.Empty:
                times.append(float("inf"))
                break
            times.append(time.perf_counter() - start)
            time.sleep(0.2)
        checked = [m for m in list(client.notifications.queue) if m.get("params", {}).get("uri") == big_uri]
        state = (f"its check had finished ({time.perf_counter() - opened:.0f} s after the open)" if checked
                 else f"its check still running {time.perf_counter() - opened:.0f} s after the open")
        client.close()
    return times, state


def in_process(text: str, repeats: int) -> dict[str, list[float]]:
    times: dict[str, list[float]] = {}
    analyzer = Analyzer()
    start = time.perf_counter()
    analyzer.analyse("/tmp/big.scmg", text)
    times["first open"] = [time.perf_counter() - start]
    for k in range(repeats):
        for kind, edited in edits(text, k).items():
            start = time.perf_counter()
            analyzer.analyse("/tmp/big.scmg", edited)
            times.setdefault(kind, []).append(time.perf_counter() - start)
            analyzer.analyse("/tmp/big.scmg", text)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lines", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--hover-while", type=int, default=0, metavar="N",
                        help="also time hovers while an N-line document is checked")
    parser.add_argument("--hovers", type=int, default=10)
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds to wait for each hover")
    parser.add_argument("--server-src", type=Path, default=None, help="run the server from this source tree")
    args = parser.parse_args()
    if args.hover_while:
        times, state = hover_while_checking(args.hover_while, args.hovers, args.timeout, args.server_src)
        answered = [t for t in times if t != float("inf")]
        worst = "no answer" if len(answered) < len(times) else f"{1000 * max(times):.0f} ms"
        median = f"{1000 * statistics.median(answered):.0f} ms" if answered else "-"
        first = "no answer" if times[0] == float("inf") else f"{1000 * times[0]:.0f} ms"
        print(f"hover while a {args.hover_while:,}-line document is checked: first {first}, median {median}, worst {worst} "
              f"({len(times)} hovers, each up to {args.timeout:.0f} s); {state}")
    text = big_spec(args.lines)
    print(f"spec: {text.count(chr(10))} lines; median / worst of {args.repeats} (ms)")
    stdio, local = over_stdio(text, args.repeats, args.server_src), in_process(text, args.repeats)
    print(f"{'edit':<18}{'stdio median':>14}{'stdio worst':>13}{'analysis median':>17}{'analysis worst':>16}")
    for kind in stdio:
        a, b = stdio[kind], local[kind]
        print(f"{kind:<18}{1000 * statistics.median(a):>14.0f}{1000 * max(a):>13.0f}"
              f"{1000 * statistics.median(b):>17.0f}{1000 * max(b):>16.0f}")


if __name__ == "__main__":
    main()
