"""A model file, a spec (``.scmg``/``.yaml``) or a PRISM-games model, loaded once per command:
:class:`LoadedSpec` holds its text, AST, checked spec and the game of each model type, built on
first use and kept, so every stage of one command (config, env, shield, trainer) reads the same
values instead of rereading the path. Spec text itself is parsed only by :mod:`scmgc.frontend`,
PRISM files only by :mod:`scmgc.prism_import`.

>>> from scmgc.bundled import bundled_spec
>>> spec = load_spec(bundled_spec("paper-listing.scmg"))
>>> spec.name, spec.model_types, spec.game("mdp").model_type, spec.game("mdp") is spec.game("mdp")
('paper_listing', ('csg',), 'mdp', True)
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Mapping

from scmgc.diagnostics import SpecError
from scmgc.ir.game import Game

#: The suffixes of PRISM-games model files (any other file is a spec).
PRISM_SUFFIXES = (".prism", ".nm", ".smg", ".csg")


def is_prism_model(path: Path) -> bool:
    return Path(path).suffix in PRISM_SUFFIXES


@dataclass(frozen=True, eq=False)
class LoadedSpec:
    """One model file as a command loads it, once: ``path``, the ``-D`` ``defines``, the ``text``
    read and its ``sha256``, and (for a spec) its ``ast``. The checked spec and the games are
    derived on first use and cached. Build it with :func:`load_spec`."""

    path: Path
    defines: Mapping[str, str]
    text: str
    sha256: str
    ast: object | None  # scmgc.syntax.ast.Spec; None for a PRISM-games model
    _games: dict[str, Game] = field(default_factory=dict, repr=False)

    @property
    def is_prism(self) -> bool:
        return self.ast is None

    @cached_property
    def checked(self):
        """The checked spec (:class:`scmgc.sema.check.CheckedSpec`); None for a PRISM model."""
        if self.ast is None:
            return None
        from scmgc.sema.check import check_spec

        return check_spec(self.ast, dict(self.defines))

    @cached_property
    def base_game(self) -> Game:
        """The game as written: a spec's validated csg, a PRISM model's own type."""
        if self.ast is None:
            from scmgc.prism_import.model import parse_model

            return parse_model(self.text, str(self.path), dict(self.defines))
        from scmgc.ir.validate import validate_or_raise
        from scmgc.lower.game import lower_spec

        return validate_or_raise(lower_spec(self.checked))

    @property
    def model_types(self) -> tuple[str, ...]:
        """The model types the spec's ``targets`` declares (``("csg",)`` when it has none); a
        PRISM model's own type."""
        if self.ast is None:
            return (self.base_game.model_type,)
        from scmgc.sema.check import declared_targets

        return declared_targets(self.ast)

    def game(self, model_type: str | None = None) -> Game:
        """The game as ``model_type`` (default: the first declared), derived once and kept."""
        wanted = model_type or self.model_types[0]
        if wanted not in self._games:
            from scmgc.passes import derive

            self._games[wanted] = derive(self.base_game, wanted)
        return self._games[wanted]

    @property
    def name(self) -> str:
        return self.base_game.name if self.ast is None else self.checked.name

    @property
    def warehouse(self):
        """The spec's :class:`scmgc.warehouse.model.Warehouse`, None without a warehouse layer."""
        return None if self.ast is None else self.checked.warehouse

    @property
    def train(self):
        """The spec's ``train`` blocks (:class:`scmgc.sema.train_blocks.TrainBlocks`; none for a PRISM model)."""
        from scmgc.sema.train_blocks import TrainBlocks

        return TrainBlocks() if self.ast is None else self.checked.train


def load_spec(path: str | Path, defines: Mapping[str, str] | None = None, text: str | None = None) -> LoadedSpec:
    """The model file at ``path`` read and parsed (a spec's includes spliced in); with ``text``,
    that text as if it were the file at ``path`` (refinement's extended specs). Checking and
    lowering wait for their first use. A missing or unreadable file is a :class:`SpecError`."""
    path = Path(path)
    if is_prism_model(path):
        if text is None:
            try:
                text = path.read_text(encoding="utf-8")
            except OSError as error:
                raise SpecError(f"cannot read PRISM model `{path}`: {error.strerror}") from None
        ast = None
    else:
        from scmgc.frontend import parse_spec
        from scmgc.syntax.source import read_source

        text = read_source(path) if text is None else text
        ast = parse_spec(path, text)
    return LoadedSpec(path, dict(defines or {}), text, hashlib.sha256(text.encode("utf-8")).hexdigest(), ast)


def loaded(spec: str | Path | LoadedSpec, defines: Mapping[str, str] | None = None) -> LoadedSpec:
    """``spec`` itself when already loaded, else :func:`load_spec` of the path (the API's callers
    may pass either; a command passes the one it loaded)."""
    return spec if isinstance(spec, LoadedSpec) else load_spec(spec, defines)


def spec_path(spec: str | Path | LoadedSpec) -> Path:
    """The file of ``spec`` (a path or a :class:`LoadedSpec`), without loading a path."""
    return spec.path if isinstance(spec, LoadedSpec) else Path(spec)


def load(spec: Path | LoadedSpec, defines: dict[str, str] | None = None) -> Game:
    """The game as written of a spec (its csg) or of a PRISM-games model file."""
    return loaded(spec, defines).base_game


def compile_game(spec: Path | LoadedSpec, defines: dict[str, str] | None, model_type: str | None) -> Game:
    """The game of ``spec`` as ``model_type`` (default: the first model type the spec declares)."""
    return loaded(spec, defines).game(model_type)


def load_for_check(model: Path | LoadedSpec, props: Path | None, defines: dict[str, str]) -> tuple[Game, tuple, Path | None]:
    """The game to check, the properties the importer had to skip (with reasons), and the
    properties file read.

    A PRISM model takes its properties from ``props`` or, when omitted, ``MODEL.props`` beside it
    (its path is read here: ``-D`` splits between the model's constants and the properties')."""
    if isinstance(model, LoadedSpec) or not is_prism_model(model):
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
