"""The pass pipeline: small registered rewrites of the game IR, each in its own module.

A pass is a function ``Game -> Game`` registered under a kebab-case name with :func:`register`.
:func:`run_passes` runs a selection in order and validates the IR after every pass, so a broken
rewrite is caught at the pass that broke it (xDSL's discipline).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable

from scmgc.diagnostics import SpecError
from scmgc.ir.game import Game

PassFn = Callable[[Game], Game]

#: The one table of pass names. The pass deriving each model type from the csg the front end
#: produces, with the model types it derives that type from (to-mdp also reads an smg).
DERIVING_PASSES: dict[str, tuple[str, tuple[str, ...]]] = {"mdp": ("to-mdp", ("csg", "smg")), "smg": ("to-smg", ("csg",))}
#: The refinement passes ``scmgc refine --passes`` chooses from, in the order the loop runs them.
REFINEMENT_PASSES: tuple[str, ...] = ("guard-strengthening", "action-elimination")


@dataclass(frozen=True)
class Pass:
    name: str
    fn: PassFn
    doc: str


REGISTRY: dict[str, Pass] = {}


def register(name: str) -> Callable[[PassFn], PassFn]:
    """Decorator registering ``fn`` as the pass ``name`` (kebab-case, unique)."""

    def deco(fn: PassFn) -> PassFn:
        if name in REGISTRY:
            raise ValueError(f"pass {name!r} registered twice")
        REGISTRY[name] = Pass(name, fn, (fn.__doc__ or "").strip().splitlines()[0] if fn.__doc__ else "")
        return fn

    return deco


def get_pass(name: str) -> Pass:
    if name not in REGISTRY:
        _load_pass_module(name)
    if name not in REGISTRY:
        _load_builtin_passes()
    if name not in REGISTRY:
        from scmgc.diagnostics import did_you_mean

        raise SpecError(f"unknown pass `{name}`; " + (did_you_mean(name, REGISTRY) or f"known: {', '.join(sorted(REGISTRY))}"))
    return REGISTRY[name]


def run_passes(game: Game, names: Iterable[str]) -> Game:
    """Run the named passes in order, validating after each one."""
    from scmgc.ir.validate import validate_or_raise

    for name in names:
        game = get_pass(name).fn(game)
        validate_or_raise(game, after=name)
    return game


def derive(game: Game, model_type: str | None) -> Game:
    """``game`` as ``model_type`` (None, or its own type: unchanged), by the pass of
    :data:`DERIVING_PASSES` that derives it."""
    if model_type is None or model_type == game.model_type:
        return game
    name, sources = DERIVING_PASSES.get(model_type, ("", ()))
    if game.model_type not in sources:
        raise SpecError(f"cannot derive a {model_type} from a {game.model_type}",
                        hint="the passes derive an mdp or an smg from a csg, and an mdp from an smg")
    return run_passes(game, [name])


def _load_pass_module(name: str) -> None:
    """Import the module a pass is named after (``to-mdp``: ``passes/to_mdp.py``), where there is
    one, and no other: deriving an mdp then loads no refinement pass, nor the checker and scipy
    those import (0.3 s of CPU in a process that derives a model but checks none: a Storm run, a
    compile)."""
    import importlib
    import importlib.util

    module = name.replace("-", "_")
    if module.isidentifier() and importlib.util.find_spec(f"{__name__}.{module}") is not None:
        importlib.import_module(f"{__name__}.{module}")


def _load_builtin_passes() -> None:
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{info.name}")
