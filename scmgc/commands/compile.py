"""``scmgc compile SPEC``: the spec's PRISM-games files, gym env module or training config for each
model type it declares (or the one ``--model-type`` names), or its AST / game IR as text."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from scmgc.diagnostics import SpecError
from scmgc.models import load_spec
from scmgc.pipeline import compile_targets, dump_ast

#: ``--target all``: every target, in this order.
ALL_TARGETS = ("prism", "gym", "config")


def run_compile(spec: Path, outdir: Path, target: str, model_type: str | None, emit: str | None,
                defines: dict[str, str], echo: Callable[..., None]) -> None:
    """Compile ``spec`` (loaded once for every target) and ``echo`` each file written, or (``emit``
    ``ast``/``ir``) the AST or the game IR instead of writing files."""
    if not Path(spec).exists():
        raise SpecError(f"spec file `{spec}` does not exist")
    source = load_spec(spec, defines)
    if emit == "ast":
        echo(dump_ast(source))
        return
    if emit == "ir":
        from scmgc.ir.dump import dump_game

        echo(dump_game(source.game(model_type)), nl=False)
        return
    for t in ALL_TARGETS if target == "all" else (target,):
        for path in compile_targets(source, defines, model_type, t, outdir):
            echo(f"wrote {path}")
