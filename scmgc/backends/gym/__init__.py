"""The gym backend: ``write_gym(game, outdir)`` writes ``<outdir>/<game.name>_env.py``, a
Gymnasium env and a PettingZoo ParallelEnv of the model on the runtime :mod:`scmgc.envs.generated`
(docs/environment.md, "Emitted code")."""

from __future__ import annotations

from pathlib import Path

from scmgc.backends.gym.emitter import emit_env  # noqa: F401
from scmgc.ir.game import Game


def write_gym(game: Game, outdir: Path, warehouse=None, source: str | None = None,
              max_steps: int | None = None) -> list[Path]:
    """Write ``<outdir>/<game.name>_env.py`` (``warehouse``: the spec's, emitted as constants too)."""
    text = emit_env(game, warehouse, source, max_steps)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    path = outdir / f"{game.name}_env.py"
    path.write_text(text, encoding="utf-8")
    return [path]
