"""A minimal LSP client over stdio JSON-RPC, as editors speak it: the tests and
``benchmarks/lsp.py`` drive the real ``scmgc lsp`` process with it.

>>> frame({"jsonrpc": "2.0", "id": 1, "method": "shutdown"})
b'Content-Length: 49\\r\\n\\r\\n{"jsonrpc": "2.0", "id": 1, "method": "shutdown"}'
"""

from __future__ import annotations

import json
import queue
import subprocess
import sys
import threading
from pathlib import Path


def frame(message: dict) -> bytes:
    body = json.dumps(message).encode("utf-8")
    return b"Content-Length: %d\r\n\r\n" % len(body) + body


class LspClient:
    """Starts ``python -m scmgc.cli lsp``; ``request`` waits for the answer, notifications the
    server sends (diagnostics) are queued for :meth:`wait_notification`."""

    def __init__(self, command: list[str] | None = None, cwd: str | Path | None = None):
        self.proc = subprocess.Popen(command or [sys.executable, "-m", "scmgc.cli", "lsp"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=cwd)
        self._next_id = 0
        self._responses: dict[int, queue.Queue] = {}
        self.notifications: queue.Queue = queue.Queue()
        self._lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        out = self.proc.stdout
        while True:
            length = None
            while True:
                line = out.readline()  # type: ignore[union-attr]
                if not line:
                    return
                if line in (b"\r\n", b"\n"):
                    break
                name, _, value = line.decode("ascii").partition(":")
                if name.lower() == "content-length":
                    length = int(value)
            message = json.loads(out.read(length))  # type: ignore[union-attr]
            if "id" in message and "method" not in message:
                self._responses.setdefault(message["id"], queue.Queue()).put(message)
            elif "id" in message:  # a request from the server (e.g. workDoneProgress/create)
                self._send({"jsonrpc": "2.0", "id": message["id"], "result": None})
            else:
                self.notifications.put(message)

    def _send(self, message: dict) -> None:
        with self._lock:
            self.proc.stdin.write(frame(message))  # type: ignore[union-attr]
            self.proc.stdin.flush()  # type: ignore[union-attr]

    def request(self, method: str, params: dict | None = None, timeout: float = 60) -> object:
        self._next_id += 1
        rid = self._next_id
        box = self._responses.setdefault(rid, queue.Queue())
        self._send({"jsonrpc": "2.0", "id": rid, "method": method, "params": params or {}})
        answer = box.get(timeout=timeout)
        if "error" in answer:
            raise RuntimeError(answer["error"].get("message"))
        return answer.get("result")

    def notify(self, method: str, params: dict) -> None:
        self._send({"jsonrpc": "2.0", "method": method, "params": params})

    def wait_notification(self, method: str, timeout: float = 60, where=lambda params: True) -> dict:
        """The next notification ``method`` whose params satisfy ``where`` (others are dropped)."""
        import time

        deadline = time.monotonic() + timeout
        while True:
            message = self.notifications.get(timeout=max(0.01, deadline - time.monotonic()))
            if message.get("method") == method and where(message["params"]):
                return message["params"]

    def initialize(self, root: Path, options: dict | None = None) -> dict:
        result = self.request("initialize", {"processId": None, "rootUri": root.as_uri(), "capabilities": {},
                                             "initializationOptions": options or {}})
        self.notify("initialized", {})
        return result  # type: ignore[return-value]

    def close(self) -> None:
        try:
            self.request("shutdown", timeout=10)
            self.notify("exit", {})
            self.proc.wait(timeout=10)
        except Exception:  # noqa: BLE001 - a server that does not stop is killed
            self.proc.kill()
            self.proc.wait()
