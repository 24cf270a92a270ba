"""The spec's costs as training reads them: their names and limits, grouped as the env reports
them. Apart from the collector (and torch) so that `compile --target config`, which writes the
limits into a YAML file, imports no torch."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CostInfo:
    """The spec's costs as the env reports them: names, each one's limit, and which are hard
    (limit 0: the shield keeps them at 0)."""

    names: tuple[str, ...]
    limits: tuple[float, ...]

    @property
    def hard(self) -> tuple[str, ...]:
        return tuple(n for n, lim in zip(self.names, self.limits) if lim == 0)


def cost_info(game, overrides: dict[str, float] | None = None) -> CostInfo:
    """Cost groups of ``game`` (``collision_r1`` ... grouped as ``collision``, as the env groups them)."""
    from scmgc.envs.model_dynamics import attribution

    agents = tuple(p.name for p in game.players) or ("agent",)
    groups = attribution(game, agents, "cost")
    names, limits = [], []
    for g in groups:
        structures = [s for per in g.per_agent for s in per] + ([g.shared] if g.shared is not None else [])
        limit = next((s.limit for s in structures if s.limit is not None), None)
        names.append(g.name)
        limits.append(float((overrides or {}).get(g.name, 0.0 if limit is None else limit)))
    return CostInfo(tuple(names), tuple(limits))
