"""Who owns what in a concurrent game: each player's modules and actions, as PRISM-games reads a
csg's ``player`` blocks. The explorer, the model-type passes and the envs share this reading."""

from __future__ import annotations

from dataclasses import dataclass

from scmgc.diagnostics import SpecError
from scmgc.ir.expr import Lit
from scmgc.ir.game import Command, Game


@dataclass(frozen=True)
class Players:
    """Who owns what in a csg: each player's modules and its actions in first-use order."""

    names: tuple[str, ...]
    modules: dict[str, tuple[str, ...]]
    actions: dict[str, tuple[str, ...]]

    def owner(self, module: str) -> str | None:
        return next((p for p, ms in self.modules.items() if module in ms), None)

    def can_idle(self, game: Game, player: str) -> bool:
        """False only when some action of ``player`` is enabled everywhere (guard ``true``)."""
        return not any(isinstance(c.guard, Lit) and c.guard.value is True for c in self.commands(game, player))

    def commands(self, game: Game, player: str) -> list[Command]:
        return [c for m in self.modules[player] for c in game.module(m).commands]


def csg_players(game: Game) -> Players:
    """The players of a csg with their modules (listed, or — for a player listing only actions —
    the modules whose commands are all labelled with single actions of that player) and their
    actions."""
    modules: dict[str, tuple[str, ...]] = {p.name: p.modules for p in game.players}
    listed = {a: p.name for p in game.players if not p.modules for a in p.actions}
    owned = {m for ms in modules.values() for m in ms}
    for m in game.modules:
        owners = {listed.get(c.actions[0]) if len(c.actions) == 1 else None for c in m.commands}
        if m.name not in owned and m.commands and len(owners) == 1 and None not in owners:
            owner = owners.pop()
            modules[owner] = modules[owner] + (m.name,)
    actions: dict[str, tuple[str, ...]] = {}
    for p in game.players:
        seen: dict[str, None] = {}
        for m in modules[p.name]:
            module = game.module(m)
            for c in module.commands:
                if not c.actions:
                    raise SpecError(f"csg: command of module `{m}` (player `{p.name}`) has no action label",
                                    c.span, hint="in a csg every command of a player's module is labelled with "
                                                 "one of its actions (PRISM-games)")
                seen.setdefault(c.actions[0], None)
        actions[p.name] = tuple(seen)
    return Players(tuple(p.name for p in game.players), modules, actions)
