"""``scmgc sweep SPEC``: one training run per (algorithm, seed), in parallel (scmgc.experiments.sweep)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from scmgc.experiments.sweep import plan, sweep


def run_sweep(spec: Path, algos: str, seeds: str, out: Path, overrides: dict[str, Any], config_file: Path | None,
              backend: str, jobs: int | None, address: str | None, log_every: int | None,
              echo: Callable[[str], None], progress_echo: Callable[[str], None]) -> int:
    """Run the sweep's unfinished runs; the exit status (130 when a run was interrupted)."""
    runs = plan(spec, algos, seeds, out, overrides, config_file)
    results = sweep(runs, backend, jobs, address, echo, log_every, progress_echo=progress_echo)
    return 130 if any(r["interrupted"] for r in results) else 0
