"""The environments a spec compiles to (docs/environment.md).

- the **model env** (:mod:`scmgc.envs.model_env`): the game IR itself, for every spec and any
  PRISM-games model (:func:`from_prism`);
- the **warehouse env** (:mod:`scmgc.envs.warehouse`): the concrete warehouse the model abstracts;
- :class:`Shielded`: either env with the verified shield's action masks, enforcing on request.

:func:`make_env` builds either from a spec file.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from scmgc.diagnostics import SpecError
from scmgc.envs.model_env import ModelEnv, ModelParallelEnv, ModelVectorEnv, from_prism, model_env  # noqa: F401
from scmgc.envs.shielded import Shielded, ShieldedVector  # noqa: F401

if TYPE_CHECKING:
    from scmgc.models import LoadedSpec

KINDS = ("warehouse", "model")


def make_env(spec: str | Path | LoadedSpec, kind: str = "warehouse", num_envs: int | None = None, *,
             parallel: bool = False, defines: dict[str, str] | None = None, model_type: str | None = None,
             **overrides):
    """The ``kind`` env of the spec (or PRISM model) ``spec``, a path or a :class:`scmgc.models.LoadedSpec`
    (a command passes the one it loaded: nothing is read again): a Gymnasium Env, a ``VectorEnv``
    of ``num_envs`` copies, or (``parallel``) a PettingZoo ParallelEnv.

    ``defines`` are the spec's constants (as ``-D``; with a path only); ``model_type`` picks a
    derived model for the model env (``mdp``, ``smg``; default the first the spec declares);
    ``overrides`` are the env's settings (``max_steps``, ...)."""
    from scmgc.models import LoadedSpec, load_spec

    if kind not in KINDS:
        raise SpecError(f"unknown env kind `{kind}`", hint="kind is one of: warehouse, model")
    if isinstance(spec, LoadedSpec):
        if defines:
            raise SpecError(f"`{spec.path}` is already loaded, with its own -D values; `defines` go with a path",
                            hint="load_spec(path, defines), or make_env(path, defines=...)")
    else:
        if not Path(spec).exists():
            raise SpecError(f"spec file `{spec}` does not exist")
        spec = load_spec(spec, defines)
    if kind == "model":
        game = spec.game(model_type)
        if not spec.is_prism:  # a warehouse spec's agents are its robots, as in the warehouse env
            from scmgc.lower.warehouse import robot_agents

            wh = spec.warehouse
            overrides.setdefault("agent_names", None if wh is None else robot_agents(game, wh))
        return model_env(game, None, num_envs, parallel, **overrides)
    from scmgc.envs import warehouse  # on demand: the model env does not need it

    if parallel:
        return warehouse.make_warehouse_parallel_env(spec, **overrides)
    return warehouse.make_warehouse_env(spec, num_envs, **overrides)
