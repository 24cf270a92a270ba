"""``load_policy(run)``: the joint policy of a run folder's checkpoint, without building the
training env, the collector, the critics or the algorithm (verify-policy and simulate need only
the actors and the observation encoder). One unshielded copy of the run's env is made to read its
observation and action spaces, and closed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from scmgc.diagnostics import SpecError
from scmgc.train import registry, run_folder
from scmgc.train.config_classes import CommonConfig
from scmgc.train.policy import Actors, ObsEncoder


@dataclass(frozen=True, eq=False)
class SavedPolicy:
    """A run's policy after ``updates`` updates: its ``actors`` and the ``encoder`` of its env's
    observations; ``meta`` and ``config`` are the run's (spec, algorithm, env, seed, settings)."""

    run: Path
    meta: run_folder.RunMeta
    config: CommonConfig
    updates: int
    actors: Actors
    encoder: ObsEncoder


def load_policy(run: Path, updates: int | None = None, meta: run_folder.RunMeta | None = None) -> SavedPolicy:
    """The policy of run folder ``run`` at checkpoint ``updates`` (default: the latest); the folder
    is left as it is. A checkpoint whose actors do not fit the run's env and config is an error."""
    meta = meta or run_folder.read_run(run)
    cfg = meta.resolved()
    ckpt = run_folder.read_checkpoint(run, updates)
    space, n_agents, n_actions = _spaces(Path(meta.spec), meta.env, cfg.max_steps)
    encoder = ObsEncoder(space, n_agents)
    shared = registry.lookup(meta.algo).algorithm_class().shared
    with torch.random.fork_rng(devices=[]):  # the networks' initialisation leaves the caller's stream alone
        actors = Actors(n_agents, encoder.obs_dim, n_actions, cfg.hidden, shared)
    try:
        actors.load_state_dict(ckpt.state["algorithm"]["actors"])
    except (RuntimeError, KeyError, TypeError, ValueError, AttributeError) as err:
        lines = [line.strip() for line in str(err).splitlines() if line.strip()] or [type(err).__name__]
        reason = lines[len(lines) > 1 and lines[0].startswith("Error(s) in loading")][:160]  # torch's header: the cause is next
        raise SpecError(f"`{ckpt.path}`: its actors do not fit run `{run}` ({meta.algo}): {reason}",
                        hint="a checkpoint of another spec, algorithm or config, or a damaged one") from None
    return SavedPolicy(Path(run), meta, cfg, ckpt.updates, actors, encoder)


def _spaces(spec: Path, env_kind: str, max_steps: int):
    """(observation space of one copy, agents, actions per agent) of the run's env."""
    from scmgc.envs import make_env

    env = make_env(spec, env_kind, 1, max_steps=max_steps)
    try:
        nvec = np.asarray(env.action_space.nvec).reshape(-1)
        return env.single_observation_space, len(nvec), int(nvec.max())
    finally:
        env.close()
