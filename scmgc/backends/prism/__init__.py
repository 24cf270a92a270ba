"""The PRISM-games backend: ``emit_prism(game) -> (model text, properties text)`` and
``write_prism(game, outdir)`` writing ``<outdir>/<game.name>.prism`` and ``.props``."""

from __future__ import annotations

from pathlib import Path

from scmgc.backends.prism.emitter import UnsupportedByPrism, emit_model, emit_properties  # noqa: F401
from scmgc.ir.game import Game, ModelType
from scmgc.passes import derive

def emit_prism(game: Game, model_type: ModelType | None = None) -> tuple[str, str]:
    """(model text, properties text) of ``game``; with a ``model_type`` other than the game's own,
    the pass deriving that type (``to-mdp`` / ``to-smg``) runs first."""
    game = derive(game, model_type)
    return emit_model(game), emit_properties(game)


def write_prism(game: Game, outdir: Path, model_type: ModelType | None = None) -> tuple[Path, Path]:
    """Write ``<outdir>/<game.name>.prism`` and ``.props`` (of ``game`` as ``model_type``, see
    :func:`emit_prism`); returns both paths."""
    model, props = emit_prism(game, model_type)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    model_path, props_path = outdir / f"{game.name}.prism", outdir / f"{game.name}.props"
    model_path.write_text(model, encoding="utf-8")
    props_path.write_text(props, encoding="utf-8")
    return model_path, props_path
