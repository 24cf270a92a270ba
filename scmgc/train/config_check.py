"""A resolved config checked against its spec and the machine, before anything is allocated:
cost limits that name no cost of the spec (a warning naming the spec's costs), and the memory
the sizes (``num_envs``, the rollout length, ``hidden``) need (an error with the estimate when
it exceeds the memory available).

The estimate is a lower bound of what training holds at its peak, from the env's real
dimensions (one copy of the env is built to read them): the rollout buffers (built as lists of
steps, then stacked: twice), the critics' replay, the activations of one update over the whole
batch, the networks with their gradients and Adam's two moments, and the env copies' arrays.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Mapping

from scmgc.diagnostics import Diagnostic, Severity, Span, SpecError, did_you_mean, warn
from scmgc.train.config import CommonConfig, ConstrainedConfig

FLOAT = 4  # torch's float32
WORD = 8  # numpy's int64 / float64


@dataclass(frozen=True)
class Dims:
    """What the memory depends on besides the config: the env's sizes and the spec's costs."""

    agents: int
    obs_dim: int
    state_dim: int
    actions: int
    costs: int


def env_dims(spec, env_kind: str, n_costs: int, game=None) -> Dims:
    """The dimensions of ``spec``'s ``env_kind`` env, read off one copy of it (as the collector reads them)."""
    import numpy as np

    from scmgc.envs import make_env

    env = make_env(spec, env_kind, 1, model_type=None if game is None else game.model_type)
    try:
        nvec = np.asarray(env.action_space.nvec).reshape(-1)
        shape = env.single_observation_space.shape
    finally:
        env.close()
    agents = len(nvec)
    obs_dim = int(shape[-1])
    state_dim = obs_dim * (agents if len(shape) == 2 else 1)
    return Dims(agents, obs_dim, state_dim, int(nvec.max()), n_costs)


def _mlp_params(n_in: int, n_out: int, hidden: int) -> int:
    return n_in * hidden + hidden + hidden * hidden + hidden + hidden * n_out + n_out


def estimate_bytes(cfg: CommonConfig, d: Dims) -> dict[str, int]:
    """Bytes per part (``batch``: what grows with ``num_envs`` x the rollout length;
    ``networks``: what grows with ``hidden``)."""
    constrained = isinstance(cfg, ConstrainedConfig)
    T = getattr(cfg, "rollout_length", None) or getattr(cfg, "n_steps", 1)
    B, A, h = cfg.num_envs, d.agents, cfg.hidden
    per_step = (FLOAT * A * d.obs_dim + FLOAT * d.state_dim + A * d.actions + WORD * A + FLOAT * A
                + WORD * A * (1 + d.costs) + 3)
    rollout = 2 * (T + 1) * B * per_step
    replay = (cfg.replay_rollouts if constrained else 0) * T * B * (FLOAT * (d.state_dim + 1 + d.costs * A) + 1)
    activations = 3 * FLOAT * 2 * h * T * B * (A + 1)
    env = B * WORD * 2 * (A * d.obs_dim + d.state_dim + A * d.actions)
    actors = A * _mlp_params(d.obs_dim, d.actions, h)
    critics = (_mlp_params(d.state_dim, 1, h) + _mlp_params(d.state_dim, max(1, d.costs * A), h) if constrained
               else A * _mlp_params(d.obs_dim, 1, h))
    networks = 4 * FLOAT * (actors + critics)  # parameters, gradients, Adam's two moments
    return {"batch": rollout + replay + activations + env, "networks": networks}


def available_bytes() -> int | None:
    """Memory available to a new allocation: /proc/meminfo's MemAvailable, else the free physical
    pages; None where neither is known (then nothing is checked)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _size(n: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n / 1024:.0f} KiB"


def check_memory(algo: str, cfg: CommonConfig, dims: Dims, spans: Mapping[str, Span],
                 available: int | None) -> None:
    """A SpecError, at the setting that dominates, when the config needs more than ``available``."""
    parts = estimate_bytes(cfg, dims)
    need = sum(parts.values())
    if available is None or need <= available:
        return
    steps = "rollout_length" if hasattr(cfg, "rollout_length") else "n_steps"
    if parts["networks"] > parts["batch"]:
        field, sizes = "hidden", f"hidden = {cfg.hidden}"
    else:
        field, sizes = "num_envs", f"num_envs = {cfg.num_envs}, {steps} = {getattr(cfg, steps)}"
    raise SpecError(f"`train {algo}` needs about {_size(need)} of memory ({sizes}), but this machine has "
                    f"{_size(available)} available", spans.get(field) or spans.get(steps),
                    hint=f"lower `{field}`; memory grows with num_envs x {steps} and with hidden squared")


def check_cost_names(algo: str, cost_limit: Mapping[str, float], costs: tuple[str, ...],
                     spans: Mapping[str, Span]) -> None:
    """A warning for each ``cost_limit`` entry that names no cost of the spec (it would be ignored)."""
    for name in cost_limit:
        if name not in costs:
            hint = did_you_mean(name, costs) or (f"the spec's costs: {', '.join(costs)}" if costs
                                                 else "the spec declares no cost")
            warn(Diagnostic(f"`cost_limit` of `train {algo}` names `{name[:60]}`, which is not a cost of the spec "
                            f"(costs: {', '.join(costs) or 'none'}); its limit is ignored",
                            spans.get("cost_limit"), Severity.WARNING, hint))


def check_against_spec(spec, algo: str, cfg: CommonConfig, env_kind: str,
                       spans: Mapping[str, Span]) -> None:
    """Both checks for ``scmgc train`` and ``sweep`` (``spec``: a path or a
    :class:`scmgc.models.LoadedSpec`): the spec's costs, then the memory."""
    from scmgc.models import loaded
    from scmgc.train.collector import training_game
    from scmgc.train.costs import cost_info

    spec = loaded(spec)
    game = training_game(spec)
    costs = cost_info(game).names
    check_cost_names(algo, cfg.cost_limit, costs, spans)
    check_memory(algo, cfg, env_dims(spec, env_kind, len(costs), game), spans, available_bytes())
