"""``--timeout``: a wall-clock limit on a command, as an exception raised where the work is.

The limit is a POSIX interval timer (``SIGALRM``), so it interrupts Python code between
bytecodes, and a long numpy or LP call when it returns. Only the main thread can use it.

>>> import time
>>> with deadline(None):
...     pass
>>> try:
...     with deadline(0.05):
...         time.sleep(1)
... except TimedOut as err:
...     print(err)
timed out after 0.05 s (--timeout)
"""

from __future__ import annotations

import signal
from contextlib import contextmanager
from typing import Iterator

from scmgc.diagnostics import SpecError


class TimedOut(Exception):
    """The work ran past its ``--timeout``."""


@contextmanager
def deadline(seconds: float | None) -> Iterator[None]:
    """Raise :class:`TimedOut` inside the block once ``seconds`` have passed (None: no limit)."""
    if seconds is None:
        yield
        return
    if seconds <= 0:
        raise SpecError(f"--timeout must be positive, not {seconds:g}")
    if not hasattr(signal, "setitimer"):
        raise SpecError("--timeout needs POSIX interval timers, which this platform lacks")

    def expire(signum, frame):
        raise TimedOut(f"timed out after {seconds:g} s (--timeout)")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
