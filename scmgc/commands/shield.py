"""``scmgc shield SPEC -o shield.npz``: the maximally permissive safe joint actions of the spec's
model exported (docs/shields.md), or the online shield checked and described."""

from __future__ import annotations

from pathlib import Path

from scmgc.models import load_spec
from scmgc.pipeline import write_shield


def run_shield(spec: Path, output: Path, horizon: int | None, snapshot: Path | None, defines: dict[str, str],
               kind: str) -> list[str]:
    """Build (and, for a full shield, write) the shield; returns the lines to print."""
    shield = write_shield(load_spec(spec, defines), output, horizon, snapshot, defines, kind)
    if getattr(shield, "kind", "full") == "online":
        return [shield.summary(), "nothing written: the online shield checks each state as it comes (training and "
                "envs build it from the spec); --shield-kind full exports the whole model's shield"]
    return [shield.summary(), f"wrote {output}"]
