"""``scmgc report RUNS``: Table 2 and Figure 6 of training runs (scmgc.experiments.report)."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from scmgc.experiments.report import parse_checkpoints, write_report


def run_report(runs: list[Path], outdir: Path, checkpoints: str | None, warn: Callable[[str], None]) -> list[Path]:
    """Write OUTDIR/report.md (and its figures); returns the paths written."""
    return write_report(list(runs), outdir, parse_checkpoints(checkpoints), warn=warn)
