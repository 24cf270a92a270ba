"""Per-update learning traces (``diagnostics: true``): RUN/diagnostics.csv, one row per update.

What the row holds (docs/learning-diagnosis.md reads them):

- from the rollout, for each agent i: ``entropy/i`` of its masked action distribution, ``kl/i``,
  KL(rollout policy || policy after the update) on the rollout's states, ``p/i/a`` the mean
  probability of each action a, ``allowed/i`` the mean number of actions its mask allows;
- ``intervened``: the fraction of valid steps at which the shield replaced the sampled joint action
  (the update then trains on an action that was not taken), ``reward_per_step`` (the team's),
  ``truncated`` and ``terminated``: episodes ended in the rollout each way;
- the algorithm's own (its ``diagnostics`` attribute, set by its last iteration): advantages
  before normalisation, explained variance of the critic, PPO's clip fraction, SCPO's accepted
  line searches, ...

The collector keeps each step's distribution only while tracing (``Collector.traces``), and
nothing here feeds back into training: a traced run's results are those of an untraced one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import torch

from scmgc.train.policy import masked_entropy
from scmgc.train.run_folder import append_row, write_atomic

DIAGNOSTICS_CSV = "diagnostics.csv"


def explained_variance(values: torch.Tensor, targets: torch.Tensor) -> float:
    """1 - Var(targets - values) / Var(targets): 1 a perfect critic, 0 one no better than the mean."""
    var = targets.var()
    return float("nan") if targets.numel() < 2 or var == 0 else float(1 - (targets - values).var() / var)


def advantage_stats(adv: torch.Tensor, values: torch.Tensor, targets: torch.Tensor, prefix: str = "") -> dict[str, float]:
    """Raw advantages' mean and std and the critic's explained variance, on valid samples."""
    return {f"{prefix}adv_mean": float(adv.mean()), f"{prefix}adv_std": float(adv.std()) if adv.numel() > 1 else 0.0,
            f"{prefix}explained_variance": explained_variance(values, targets)}


def rollout_stats(r, actors, agent_names: tuple[str, ...], action_names: tuple[str, ...]) -> dict[str, float]:
    """The rollout's columns (module docstring); ``actors`` after the update, for the KL."""
    valid = r.valid
    row: dict[str, float] = {}
    T, A, B = r.obs.shape[:3]
    with torch.no_grad():  # (agents, T, B, actions), as the rollout's distributions
        after = actors.log_probs(r.obs.transpose(0, 1).flatten(1, 2), r.masks.transpose(0, 1).flatten(1, 2))
    after, before = after.unflatten(1, (T, B)), r.dist.transpose(0, 1)
    for i, name in enumerate(agent_names):
        old, new = before[i][valid], after[i][valid]
        p = old.exp()
        row[f"entropy/{name}"] = float(masked_entropy(old).mean())
        row[f"kl/{name}"] = float((p * (old - new)).sum(-1).mean())
        row[f"allowed/{name}"] = float(r.masks[:, i][valid].float().sum(-1).mean())
        for a, action in enumerate(action_names[:p.shape[-1]]):
            row[f"p/{name}/{action}"] = float(p[:, a].mean())
    n = valid.sum().clamp(min=1)
    row["intervened"] = float((r.intervened & valid).sum() / n)
    row["reward_per_step"] = float(r.rewards.sum(-1)[valid].sum() / n)
    ended = r.ended & valid
    row["terminated"] = float((ended & r.terminated).sum())
    row["truncated"] = float((ended & ~r.terminated).sum())
    return row


def append(folder: Path, row: Mapping[str, Any]) -> None:
    """One row appended to RUN/diagnostics.csv (the header first, for a new file)."""
    append_row(Path(folder) / DIAGNOSTICS_CSV, row)


def truncate(folder: Path, updates: int) -> None:
    """Drop the rows after update ``updates`` (a resumed run writes them again) and a torn last row."""
    path = Path(folder) / DIAGNOSTICS_CSV
    if not path.exists():
        return
    lines = path.read_bytes().splitlines(keepends=True)
    keep = lines[:1] + [line for line in lines[1:] if line.endswith(b"\n") and int(line.split(b",", 1)[0]) <= updates]
    if keep != lines:
        write_atomic(path, b"".join(keep))
