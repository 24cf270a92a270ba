"""Checkpoints: everything a run needs to continue exactly (parameters, optimiser states,
multipliers, replay, the sampling generator, the envs' arrays, step counters).

``RUN/checkpoints/update_<K>.pt`` holds the state after update K; ``latest.pt`` names the last
one written, so a resumed run starts from it and a killed run loses at most one interval.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from scmgc.diagnostics import SpecError


def checkpoint_dir(run: Path) -> Path:
    return run / "checkpoints"


def save(run: Path, updates: int, state: dict[str, Any]) -> Path:
    """Write the state after ``updates`` updates (atomically: a kill mid-write leaves the last one)."""
    folder = checkpoint_dir(run)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"update_{updates}.pt"
    tmp = path.with_suffix(".tmp")
    torch.save({"updates": updates, **state}, tmp)
    tmp.replace(path)
    (folder / "latest").write_text(path.name + "\n")
    return path


def available(run: Path) -> list[int]:
    """The update counts of the run's checkpoints, in order."""
    return sorted(int(p.stem.removeprefix("update_")) for p in checkpoint_dir(run).glob("update_*.pt"))


def load(run: Path, updates: int | None = None) -> dict[str, Any]:
    """Checkpoint ``updates`` of the run (default: the latest), or a clear error."""
    folder = checkpoint_dir(run)
    if updates is None:
        marker = folder / "latest"
        if not marker.exists():
            raise SpecError(f"run `{run}` has no checkpoint", hint="train writes RUN/checkpoints/ as it goes")
        path = folder / marker.read_text().strip()
    else:
        path = folder / f"update_{updates}.pt"
        if not path.exists():
            have = ", ".join(map(str, available(run))) or "none"
            raise SpecError(f"run `{run}` has no checkpoint after update {updates}", hint=f"checkpoints: {have}")
    return torch.load(path, weights_only=False)
