"""Progress of long computations (explorations, refinement rounds), without a parameter on
the functions that do them: they call :func:`report`, and whoever wants to watch installs a
reporter for a block with :func:`reporting` (context-local, so threads and nested calls do
not see each other's). With no reporter installed, :func:`report` costs one lookup.

>>> seen = []
>>> with reporting(lambda stage, numbers: seen.append((stage, numbers))):
...     report("explore", states=10, depth=2)
>>> report("explore", states=20)  # nobody watching
>>> seen
[('explore', {'states': 10, 'depth': 2})]
"""

from __future__ import annotations

import logging
import time
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Callable, Iterator

Reporter = Callable[[str, dict], None]

_reporter: ContextVar[Reporter | None] = ContextVar("scmgc_progress", default=None)
#: The command line's ``-q`` / ``-v``: "quiet", "normal" or "verbose" (set by the CLI for a command).
_verbosity: ContextVar[str] = ContextVar("scmgc_verbosity", default="normal")


def verbosity() -> str:
    """``quiet`` (``-q``: no progress), ``verbose`` (``-v``: progress lines on stderr even when it is
    not a terminal) or ``normal``; for progress that is not a :func:`report` (a progress bar)."""
    return _verbosity.get()


@contextmanager
def verbosity_set(mode: str) -> Iterator[None]:
    token = _verbosity.set(mode)
    try:
        yield
    finally:
        _verbosity.reset(token)


def report(stage: str, **numbers) -> None:
    """Tell the installed reporter (if any) how far ``stage`` has got."""
    reporter = _reporter.get()
    if reporter is not None:
        reporter(stage, numbers)


def watching() -> bool:
    """Whether a reporter is installed (to skip work done only to report, e.g. a residual)."""
    return _reporter.get() is not None


@contextmanager
def reporting(reporter: Reporter | None) -> Iterator[None]:
    """Install ``reporter`` for the block; None: nobody watches (work done only to report is skipped)."""
    token = _reporter.set(reporter)
    try:
        yield
    finally:
        _reporter.reset(token)


def log_reporter(logger: logging.Logger, every_s: float = 1.0) -> Reporter:
    """A reporter writing ``stage: k=v ...`` lines to ``logger`` at INFO, at most one per
    ``every_s`` seconds per stage (what ``scmgc ... -v`` shows)."""
    last: dict[str, float] = {}

    def write(stage: str, numbers: dict) -> None:
        now = time.monotonic()
        if now - last.get(stage, -every_s) < every_s:
            return
        last[stage] = now
        logger.info("%s: %s", stage, ", ".join(_shown(k, v) for k, v in numbers.items()))
    return write


def _shown(key: str, value) -> str:
    """``1,234 states`` for counts, ``residual 3.2e-05`` for measures, else ``key value``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"{key} {value}"
    return f"{value:,} {key}" if isinstance(value, int) else f"{key} {value:.3g}"
