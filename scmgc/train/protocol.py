"""What the trainer, verify-policy and simulate rely on: an algorithm (:class:`TrainingAlgorithm`)
and the joint policy it trains (:class:`JointPolicy`). Every class the registry
(:mod:`scmgc.train.registry`) names implements the first; :class:`scmgc.train.policy.Actors`
implements the second, and so does ``simulate``'s random policy.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import torch


@runtime_checkable
class JointPolicy(Protocol):
    """Every agent's action distribution over its allowed actions, in one batch."""

    n_actions: int
    """Actions per agent (the width of a distribution; masks are cut to it)."""

    def log_probs(self, obs: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """(agents, N, actions) log-probabilities from per-agent ``obs`` (agents, N, d) and
        ``mask`` (agents, N, actions); a masked action has probability 0."""

    def agent_logits(self, i: int, obs: torch.Tensor) -> torch.Tensor:
        """(N, actions) unmasked logits of agent ``i`` from its ``obs`` (N, d): what agents that
        choose in turn (under an online shield) sample from, one agent at a time."""


@runtime_checkable
class TrainingAlgorithm(Protocol):
    """One algorithm's state and its update. Built as ``cls(config, collector, costs)``."""

    actors: Any
    """The joint policy (a :class:`JointPolicy` and a torch module: its parameters are trained)."""
    shared: bool
    """Whether one actor network serves all agents (the agent's index one-hot in its input)."""

    def iteration(self) -> dict[str, float]:
        """Collect one rollout and update on it; the statistics of a progress row (``losses/...``)."""

    def state_dict(self) -> dict[str, Any]:
        """Everything the next iteration depends on, as tensors and plain containers."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state_dict` (already checked for its structure by the trainer)."""
