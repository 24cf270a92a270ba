"""The algorithms scmgc trains: name -> (config class, algorithm class, one-line description).

Everything that lists algorithms reads this table: config resolution, the trainer, the run
folder's check of ``algo``, ``scmgc train --algo`` and ``scmgc sweep --algos``. Adding an
algorithm is one :func:`register` call below (its class implements
:class:`scmgc.train.protocol.TrainingAlgorithm`).

>>> names()
('scpo', 'mappo-lag', 'seac', 'snac', 'iac', 'mappo', 'ippo')
>>> lookup("seac").config.__name__, lookup("seac").algorithm_class().__name__
('A2CConfig', 'SEAC')
>>> lookup("ppo")
Traceback (most recent call last):
...
scmgc.diagnostics.SpecError: error: unknown algorithm `ppo`
  hint: one of: scpo, mappo-lag, seac, snac, iac, mappo, ippo
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import import_module

from scmgc.diagnostics import SpecError
from scmgc.train.config_classes import (
    A2CConfig, CommonConfig, IPPOConfig, MAPPOConfig, MAPPOLagConfig, SCPOConfig,
)


@dataclass(frozen=True)
class Algorithm:
    """One registered algorithm. ``implementation`` is ``module:Class``, imported on first use (the
    algorithms import torch; the CLI lists their names without it)."""

    name: str
    config: type[CommonConfig]
    implementation: str
    description: str

    def algorithm_class(self) -> type:
        module, _, cls = self.implementation.partition(":")
        return getattr(import_module(module), cls)


_REGISTRY: dict[str, Algorithm] = {}


def register(name: str, config: type[CommonConfig], implementation: str, description: str) -> None:
    if name in _REGISTRY:
        raise ValueError(f"algorithm `{name}` is registered twice")
    _REGISTRY[name] = Algorithm(name, config, implementation, description)


register("scpo", SCPOConfig, "scmgc.train.scpo:SCPO",
         "SCPO, the paper's Algorithm 1: per-agent trust-region steps with a recovery step, shielded")
register("mappo-lag", MAPPOLagConfig, "scmgc.train.mappo_lag:MAPPOLag",
         "MAPPO-Lagrangian: clipped PPO on the Lagrangian advantage, sequential agent updates")
register("seac", A2CConfig, "scmgc.train.seac:SEAC", "SEAC: A2C learning from every agent's experience")
register("snac", A2CConfig, "scmgc.train.snac:SNAC", "SNAC: A2C with one network shared by all agents")
register("iac", A2CConfig, "scmgc.train.iac:IAC", "IAC: independent A2C learners")
register("mappo", MAPPOConfig, "scmgc.train.ppo:MAPPO",
         "MAPPO: clipped PPO, one shared actor and a centralised critic, unconstrained (EPyMARL's)")
register("ippo", IPPOConfig, "scmgc.train.ppo:IPPO",
         "IPPO: clipped PPO, one shared actor and a critic of the agent's own observation, unconstrained")


def names() -> tuple[str, ...]:
    """Every algorithm's name, in registration order (the order of help texts and docs)."""
    return tuple(_REGISTRY)


def lookup(name: str) -> Algorithm:
    """The algorithm called ``name``, or an error listing the names."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise SpecError(f"unknown algorithm `{str(name)[:60]}`", hint=f"one of: {', '.join(names())}") from None


def config_classes() -> tuple[type[CommonConfig], ...]:
    """The distinct config classes, in registration order."""
    return tuple(dict.fromkeys(a.config for a in _REGISTRY.values()))
