"""The warehouse env: the concrete system a warehouse spec's verification model abstracts.

Heading kinematics is rware 2.0.0's dynamics and observations exactly; absolute kinematics is the
lowering's semantics (``scmgc/lower/warehouse.py``). B copies step in one numpy call. See
docs/environment-warehouse.md.

>>> env = make_warehouse_env(_SPECS / "rware-tiny-2ag.scmg")
>>> obs, info = env.reset(seed=0)
>>> len(obs), obs[0].shape, env.action_space
(2, (71,), Tuple(Discrete(5), Discrete(5)))
>>> obs, rewards, terminated, truncated, info = env.step((1, 2))
>>> sorted(info["cost"]), len(rewards), terminated
(['collision'], 2, False)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from scmgc.envs.warehouse.envs import WarehouseEnv, WarehouseParallelEnv, WarehouseVectorEnv
from scmgc.warehouse.model import Warehouse

_SPECS = Path(__file__).resolve().parents[3] / "specs"


def make_warehouse_env(spec: str | Path | Warehouse, num_envs: int | None = None, **overrides: Any):
    """A Gymnasium env (``num_envs`` None) or a ``VectorEnv`` of ``num_envs`` copies of the
    warehouse of ``spec`` (a spec path or a :class:`~scmgc.warehouse.model.Warehouse`);
    ``overrides``: max_steps, max_inactivity_steps, reward_type, sensor_range, observation,
    request_queue_size, render_mode."""
    if num_envs is None:
        return WarehouseEnv(spec, **overrides)
    return WarehouseVectorEnv(spec, num_envs, **overrides)


def make_warehouse_parallel_env(spec: str | Path | Warehouse, **overrides: Any) -> WarehouseParallelEnv:
    """The PettingZoo ``ParallelEnv`` of the warehouse of ``spec`` (agents: the robots' names)."""
    return WarehouseParallelEnv(spec, **overrides)


__all__ = ["WarehouseEnv", "WarehouseParallelEnv", "WarehouseVectorEnv", "make_warehouse_env",
           "make_warehouse_parallel_env"]
