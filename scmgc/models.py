"""A model file, a spec (``.scmg``/``.yaml``) or a PRISM-games model, as the game IR of a chosen
model type: what every stage that is handed a path (check, shield, envs, training) loads it with.
Spec text itself is read only by :mod:`scmgc.frontend`, PRISM files only by :mod:`scmgc.prism_import`.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from scmgc.diagnostics import SpecError
from scmgc.ir.game import Game


def is_prism_model(path: Path) -> bool:
    return path.suffix in (".prism", ".nm", ".smg", ".csg")


def load(spec: Path, defines: dict[str, str] | None = None) -> Game:
    """The game IR of a spec (``.scmg``/``.yaml``) or of a PRISM-games model file."""
    if is_prism_model(spec):
        from scmgc.prism_import import load_model

        return load_model(spec, defines)
    from scmgc.frontend import load_game

    return load_game(spec, defines)



def compile_game(spec: Path, defines: dict[str, str] | None, model_type: str | None) -> Game:
    """The game of ``spec`` as ``model_type`` (default: the first model type the spec declares)."""
    from scmgc.passes import derive

    return derive(load(spec, defines), model_types(spec, model_type)[0])


def model_types(spec: Path, model_type: str | None) -> tuple[str, ...]:
    """The model types to compile ``spec`` for: ``model_type`` when given, else those the spec's
    ``targets`` declares (a PRISM model file: its own type)."""
    if model_type is not None:
        return (model_type,)
    if is_prism_model(spec):
        return (None,)
    from scmgc.frontend import declared_model_types

    return declared_model_types(spec)


def load_for_check(model: Path, props: Path | None, defines: dict[str, str]) -> tuple[Game, tuple, Path | None]:
    """The game to check, the properties the importer had to skip (with reasons), and the
    properties file read.

    A PRISM model takes its properties from ``props`` or, when omitted, ``MODEL.props`` beside it."""
    if not is_prism_model(model):
        if props is not None:
            raise SpecError("a spec carries its own properties; give a PROPS file only with a PRISM model")
        return load(model, defines), (), None
    from scmgc.diagnostics import DiagnosticBag
    from scmgc.prism_import import define_constants, load_model, read_properties
    from scmgc.prism_import.expectations import expectations

    # -D names constants of the model or of the properties file, as PRISM's -const does: the
    # model's own are defined on the model read once, the rest go to the properties file.
    game = load_model(model)
    bag = DiagnosticBag()
    game = define_constants(game, {k: v for k, v in defines.items() if game.constant(k) is not None}, str(model), bag)
    bag.raise_if_errors()
    props = props or next((p for p in (model.with_suffix(".props"), Path(f"{model}.props")) if p.exists()), None)
    if props is None:
        return game, (), None
    try:
        text = props.read_text(encoding="utf-8")
    except OSError as err:
        raise SpecError(f"cannot read properties file `{props}`: {err.strerror}") from None
    prop_defines = {k: v for k, v in defines.items() if game.constant(k) is None}
    read = read_properties(text, game, str(props), prop_defines, on_unsupported="collect")
    expected = expectations(text, defines)
    properties = tuple(replace(p, expect=expected[i]) if p.expect is None and i in expected else p
                       for i, p in zip(read.indices, read.properties))
    game = replace(game, constants=game.constants + read.constants, labels=game.labels + read.labels,
                   properties=game.properties + properties)
    return game, read.skipped, props
