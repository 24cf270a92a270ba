"""Which properties ``scmgc check`` checks: ``--pf TEXT`` replaces the model's own (as PRISM's
``-pf`` does), ``--property NAME|INDEX`` picks some of them (PRISM's ``-prop``; indices count
from 1, in file order).

>>> from scmgc.ir.expr import Ref
>>> from scmgc.ir.props import Property
>>> props = (Property(Ref("a"), "P1"), Property(Ref("b"), "S1"), Property(Ref("c")))
>>> [p.name for p in select_properties(props, ("S1", "1"))]
['S1', 'P1']
>>> select_properties(props, ("S2",))
Traceback (most recent call last):
scmgc.diagnostics.SpecError: error: no property `S2` (--property)
  hint: properties: P1, S1
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from scmgc.diagnostics import SpecError, did_you_mean
from scmgc.ir.game import Game
from scmgc.ir.props import Property


def select_properties(properties: tuple[Property, ...], selectors: tuple[str, ...]) -> tuple[Property, ...]:
    """The properties ``selectors`` name (a name, or a 1-based index), in the order given."""
    out: list[Property] = []
    names = [p.name for p in properties if p.name]
    for sel in selectors:
        if sel.isdigit():
            index = int(sel)
            if not 1 <= index <= len(properties):
                raise SpecError(f"no property {index} (--property): the model has {len(properties)}",
                                hint=f"indices count from 1 to {len(properties)}")
            chosen = properties[index - 1]
        else:
            chosen = next((p for p in properties if p.name == sel), None)
            if chosen is None:
                raise SpecError(f"no property `{sel}` (--property)",
                                hint=did_you_mean(sel, names) or f"properties: {', '.join(names) or 'none named'}")
        if chosen not in out:
            out.append(chosen)
    return tuple(out)


def properties_from_text(model: Path, game: Game, texts: tuple[str, ...], defines: dict[str, str]) -> Game:
    """``game`` with ``texts`` (``--pf``) as its properties instead of its own: in the spec
    language for a ``.scmg`` spec (appended to its text and loaded through the whole front end,
    so labels, predicates and ``r1.x`` work), in PRISM's syntax for a PRISM model or a YAML spec."""
    if model.suffix == ".scmg":
        from scmgc.frontend import load_game
        from scmgc.syntax.source import read_source

        extra = "".join(f'\nproperty "--pf {i + 1}": {text}' for i, text in enumerate(texts))
        loaded = load_game(model, defines, read_source(model) + "\n" + extra + "\n")
        ours = loaded.properties[len(loaded.properties) - len(texts):]
        return replace(loaded, properties=tuple(replace(p, name=None) for p in ours))
    from scmgc.prism_import import read_properties

    read = read_properties(";\n".join(texts), replace(game, properties=()), "--pf")
    return replace(game, constants=game.constants + read.constants, labels=game.labels + read.labels,
                   properties=read.properties)
