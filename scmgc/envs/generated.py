"""The runtime of the modules ``scmgc compile SPEC --target gym`` emits (``<name>_env.py``).

An emitted module holds the spec as constants (variables, agents, actions, costs, rewards, the
warehouse layout), its cost, reward and label expressions as numpy functions, and the game IR as
a literal (:mod:`scmgc.envs.literal`) that the kernel steps. Its env classes are the
model env (:mod:`scmgc.envs.model_env`) over that game, evaluating the emitted functions, and,
for a warehouse spec, the warehouse env (:mod:`scmgc.envs.warehouse`) of the spec's warehouse
layer, carried as a literal too.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Mapping

import gymnasium
import numpy as np

from scmgc.envs.literal import from_table
from scmgc.envs.model_dynamics import Emitted
from scmgc.envs.model_env import ModelEnv, ModelParallelEnv, ModelVectorEnv
from scmgc.envs.warehouse import WarehouseEnv, WarehouseParallelEnv, WarehouseVectorEnv
from scmgc.ir.operators import CALLS


class rt:  # noqa: N801 (the short namespace emitted expressions call)
    """PRISM's functions and operators numpy lacks, exactly as the verifier computes them."""

    implies = staticmethod(lambda a, b: np.logical_or(np.logical_not(a), b))
    min = staticmethod(CALLS["min"])
    max = staticmethod(CALLS["max"])
    floor = staticmethod(CALLS["floor"])
    ceil = staticmethod(CALLS["ceil"])
    round = staticmethod(CALLS["round"])
    pow = staticmethod(CALLS["pow"])
    mod = staticmethod(CALLS["mod"])
    log = staticmethod(CALLS["log"])


@dataclass(eq=False)
class EmittedModel:
    """What an emitted module hands the runtime: its game literal, variables, numpy functions and
    episode length (the game is read from the literal once, on first use)."""

    name: str
    game_literal: dict  # a node table (scmgc.envs.literal.to_table)
    variables: tuple[str, ...]
    structures: Mapping[str, Callable]
    labels: Mapping[str, Callable]
    max_steps: int
    agents: tuple[str, ...] | None = None  # the agents' names (None: the players')

    @cached_property
    def game(self):
        game = from_table(self.game_literal)
        if tuple(v.name for v in game.all_variables()) != tuple(self.variables):
            raise ValueError(f"the emitted env of {self.name}: its GAME and VARIABLES disagree; recompile it")
        return game

    @property
    def emitted(self) -> Emitted:
        return Emitted(self.structures, self.labels)

    def settings(self, given: dict) -> dict:
        return {"max_steps": self.max_steps, "agent_names": self.agents, **given}


class GeneratedEnv(ModelEnv):
    """The Gymnasium env of an emitted module."""

    def __init__(self, model: EmittedModel, **settings):
        super().__init__(model.game, None, emitted=model.emitted, **model.settings(settings))


class GeneratedParallelEnv(ModelParallelEnv):
    """The PettingZoo ParallelEnv of an emitted module."""

    def __init__(self, model: EmittedModel, **settings):
        super().__init__(model.game, None, emitted=model.emitted, **model.settings(settings))


def vector_env(model: EmittedModel, num_envs: int, **settings) -> ModelVectorEnv:
    """B copies of an emitted module's env, stepped together."""
    return ModelVectorEnv(model.game, num_envs, None, emitted=model.emitted, **model.settings(settings))


class GeneratedWarehouseEnv(WarehouseEnv):
    """The warehouse env of an emitted module (its ``WAREHOUSE`` literal)."""

    def __init__(self, warehouse_literal: dict, **settings):
        super().__init__(from_table(warehouse_literal), **settings)


class GeneratedWarehouseParallelEnv(WarehouseParallelEnv):
    """The warehouse ParallelEnv of an emitted module."""

    def __init__(self, warehouse_literal: dict, **settings):
        super().__init__(from_table(warehouse_literal), **settings)


def warehouse_vector_env(warehouse_literal: dict, num_envs: int, **settings) -> WarehouseVectorEnv:
    """B copies of an emitted module's warehouse env, stepped together."""
    return WarehouseVectorEnv(from_table(warehouse_literal), num_envs, **settings)


def register(env_id: str, entry_point) -> None:
    """Register ``env_id`` with Gymnasium (again, silently, when a module is re-imported)."""
    if env_id in gymnasium.registry:
        del gymnasium.registry[env_id]
    gymnasium.register(id=env_id, entry_point=entry_point)
