"""The spec front end's entry points: text (``.scmg`` or ``.yaml``) to AST, to checked spec, to
a validated :class:`scmgc.ir.Game`. Bad input only ever raises :class:`SpecError`.

>>> from scmgc.bundled import bundled_spec
>>> game = load_game(bundled_spec("paper-listing.scmg"))
>>> game.name, [m.name for m in game.modules], [p.name for p in game.properties]
('paper_listing', ['robot1', 'robot2'], ['P1', 'P2', 'P3', 'S1'])
"""

from __future__ import annotations

from pathlib import Path

from scmgc.diagnostics import DiagnosticBag
from scmgc.ir.game import Game
from scmgc.syntax import ast as A
from scmgc.syntax.includes import resolve_includes
from scmgc.syntax.parser import parse_text
from scmgc.syntax.source import YAML_SUFFIXES, read_source


def parse_source(text: str, path: str | Path) -> A.Spec:
    """The AST of one file's ``text`` (syntax only, includes not resolved), DSL or YAML by suffix."""
    if Path(path).suffix in YAML_SUFFIXES:
        from scmgc.syntax.yaml_form import parse_yaml

        return parse_yaml(text, str(path))
    return parse_text(text, str(path))


def parse_file(path: Path) -> A.Spec:
    """The AST of the one file at ``path`` (its includes are not spliced in)."""
    return parse_source(read_source(path), path)


def parse_spec(path: str | Path, text: str | None = None) -> A.Spec:
    """The AST of the spec at ``path`` (syntax only), includes spliced in; with ``text``, that
    text read as if it were the file at ``path`` (its includes resolve relative to ``path``)."""
    path = Path(path)
    spec = parse_file(path) if text is None else parse_source(text, path)
    bag = DiagnosticBag()
    spec = resolve_includes(spec, path, parse_file, bag)
    bag.raise_if_errors()
    return spec


def check(path: str | Path, defines: dict[str, str] | None = None, text: str | None = None):
    """The checked spec (:class:`scmgc.sema.check.CheckedSpec`) at ``path`` (``text``: as in
    :func:`parse_spec`)."""
    from scmgc.sema.check import check_spec

    return check_spec(parse_spec(path, text), defines)


def load_checked(path: str | Path, defines: dict[str, str] | None = None, text: str | None = None):
    """The checked spec at ``path`` and its game: parsed, checked and lowered to a validated csg;
    ``defines`` are ``-D`` overrides of constants (``{"max_shelf": "1"}``), ``text`` as in
    :func:`parse_spec`. The one front-end driver: every loader goes through it."""
    from scmgc.ir.validate import validate_or_raise
    from scmgc.lower.game import lower_spec

    checked = check(path, defines, text)
    return checked, validate_or_raise(lower_spec(checked))


def load_game(path: str | Path, defines: dict[str, str] | None = None, text: str | None = None) -> Game:
    """The validated csg of the spec at ``path`` (see :func:`load_checked`)."""
    return load_checked(path, defines, text)[1]


def declared_model_types(path: str | Path) -> tuple[str, ...]:
    """The model types the spec's ``targets`` declares (``("csg",)`` when it has none)."""
    from scmgc.sema.check import declared_targets

    return declared_targets(parse_spec(path))
