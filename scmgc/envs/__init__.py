"""The environments a spec compiles to (docs/environment.md).

- the **model env** (:mod:`scmgc.envs.model_env`): the game IR itself, for every spec and any
  PRISM-games model (:func:`from_prism`);
- the **warehouse env** (:mod:`scmgc.envs.warehouse`): the concrete warehouse the model abstracts;
- :class:`Shielded`: either env with the verified shield's action masks, enforcing on request.

:func:`make_env` builds either from a spec file.
"""

from __future__ import annotations

from pathlib import Path

from scmgc.diagnostics import SpecError
from scmgc.envs.model_env import ModelEnv, ModelParallelEnv, ModelVectorEnv, from_prism, model_env  # noqa: F401
from scmgc.envs.shielded import Shielded, ShieldedVector  # noqa: F401

KINDS = ("warehouse", "model")


def make_env(spec_path: str | Path, kind: str = "warehouse", num_envs: int | None = None, *,
             parallel: bool = False, defines: dict[str, str] | None = None, model_type: str | None = None,
             **overrides):
    """The ``kind`` env of the spec (or PRISM model) at ``spec_path``: a Gymnasium Env, a
    ``VectorEnv`` of ``num_envs`` copies, or (``parallel``) a PettingZoo ParallelEnv.

    ``defines`` are the spec's constants (as ``-D``); ``model_type`` picks a derived model for the
    model env (``mdp``, ``smg``); ``overrides`` are the env's settings (``max_steps``, ...)."""
    path = Path(spec_path)
    if kind not in KINDS:
        raise SpecError(f"unknown env kind `{kind}`", hint="kind is one of: warehouse, model")
    if not path.exists():
        raise SpecError(f"spec file `{path}` does not exist")
    if kind == "model":
        from scmgc.models import compile_game, is_prism_model

        game = compile_game(path, defines, model_type)
        if not is_prism_model(path):  # a warehouse spec's agents are its robots, as in the warehouse env
            from scmgc.frontend import check
            from scmgc.warehouse.lower import robot_agents

            wh = check(path, defines).warehouse
            overrides.setdefault("agent_names", None if wh is None else robot_agents(game, wh))
        return model_env(game, None, num_envs, parallel, **overrides)
    from scmgc.envs import warehouse  # on demand: the model env does not need it
    spec = path
    if defines:
        from scmgc.frontend import check

        spec = check(path, defines).warehouse
        if spec is None:
            raise SpecError(f"{path} has no warehouse layer, so it has no warehouse env", hint='use kind="model"')
    if parallel:
        return warehouse.make_warehouse_parallel_env(spec, **overrides)
    return warehouse.make_warehouse_env(spec, num_envs, **overrides)
