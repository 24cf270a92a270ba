"""Checks of open documents, run off the server's event loop: one worker thread, each
document's newest text only.

pygls runs the handlers on its event loop, so a check run there holds every other request
(hover, completion, formatting, shutdown) until it ends: half a minute and more for a
100,000-line document. Here a change only records the document's newest text
(:meth:`CheckScheduler.submit`) and returns. The worker starts a document's check at once
after a pause, and during a burst of edits (each within ``delay`` seconds of the one before)
once the text has been left alone for ``delay`` seconds (typing debounced); the check calls its
``checkpoint`` between declarations, which raises :class:`Superseded` once a newer text was
submitted or the document closed: a stale check stops within one declaration's parse. Every
job carries its document's generation; a result is delivered only while that generation is
still the newest, and the receiver checks again when it runs (:meth:`is_current`), since an edit
may arrive between the two.

One thread, not one per document: the front end's caches (incremental parsers, included
files) and ``warnings.catch_warnings`` assume one analysis at a time.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Callable

log = logging.getLogger(__name__)


class Superseded(Exception):
    """The document changed or closed while it was being checked: the result would be stale."""


@dataclass(frozen=True)
class Job:
    path: str
    text: str
    generation: int  # the document's count of submits and cancels when this one was made
    due: float  # time.monotonic() after which it may start
    #: Whether the documents that include this one are checked again after it (an edit of the
    #: document; not the re-check of an includer, which would otherwise ping-pong in a cycle).
    refresh_includers: bool = True


#: ``check(job, checkpoint)`` returns the result to deliver; ``checkpoint()`` raises Superseded.
Check = Callable[[Job, Callable[[], None]], object]
Deliver = Callable[[Job, object], None]


class CheckScheduler:
    def __init__(self, check: Check, deliver: Deliver, delay: float = 0.05):
        self._check = check
        self._deliver = deliver  # called on the worker thread: hand over to the event loop there
        self.delay = delay
        self._generations: dict[str, int] = {}
        self._pending: dict[str, Job] = {}
        self._submitted: dict[str, float] = {}  # when each document's last text came
        self._wake = threading.Condition()
        self._worker: threading.Thread | None = None
        self.superseded = 0  # checks stopped by a newer text (for tests and benchmarks)

    def submit(self, path: str, text: str, refresh_includers: bool = True) -> Job:
        """Check ``text`` as ``path``'s newest text, replacing a pending one and stopping a
        running one."""
        now = time.monotonic()
        with self._wake:
            burst = now - self._submitted.get(path, float("-inf")) < self.delay
            self._submitted[path] = now
            job = Job(path, text, self._bump(path), now + self.delay if burst else now, refresh_includers)
            self._pending[path] = job
            if self._worker is None:
                self._worker = threading.Thread(target=self._run, name="scmgc-lsp-check", daemon=True)
                self._worker.start()
            self._wake.notify()
        return job

    def cancel(self, path: str) -> None:
        """Drop ``path``'s pending check and stop a running one (the document closed, or it is
        not to be checked)."""
        with self._wake:
            self._bump(path)
            self._pending.pop(path, None)

    def is_current(self, job: Job) -> bool:
        return self._generations.get(job.path) == job.generation

    def _bump(self, path: str) -> int:
        self._generations[path] = self._generations.get(path, 0) + 1
        return self._generations[path]

    def _next(self) -> Job:
        with self._wake:
            while True:
                job = min(self._pending.values(), key=lambda j: j.due, default=None)
                if job is None:
                    self._wake.wait()
                    continue
                wait = job.due - time.monotonic()
                if wait <= 0:
                    del self._pending[job.path]
                    return job
                self._wake.wait(wait)

    def _run(self) -> None:
        while True:
            job = self._next()

            def checkpoint(job: Job = job) -> None:
                if not self.is_current(job):
                    raise Superseded(job.path)

            try:
                result = self._check(job, checkpoint)
            except Superseded:
                self.superseded += 1
                continue
            except Exception:  # noqa: BLE001 - a bug in one check must not stop every later one
                log.exception("checking %s failed", job.path)
                continue
            if self.is_current(job):
                self._deliver(job, result)
