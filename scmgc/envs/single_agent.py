"""The single-agent view of a multi-agent env, for single-agent libraries (Stable-Baselines3, CleanRL).

:class:`SingleAgent` wraps a model env or a warehouse env (one copy, Gymnasium) as one agent that
controls the whole team (docs/environment.md, "The single-agent view"):

- action: ``MultiDiscrete([n_1, ..., n_k])``, the joint action, one entry per agent in agent order;
- observation: a float32 ``Box``: the warehouse env's per-robot observations flattened
  (:func:`gymnasium.spaces.flatten`) and concatenated in robot order; the model env's state once
  (every agent observes the same state, so repeating it would add nothing);
- reward: the team reward, one float, the sum of the agents' rewards (what SCPO and the other
  trainers optimise);
- info: the wrapped env's, plus ``"team_cost"``: cost name -> this step's sum over the agents.

Terminated, truncated, seeding and snapshots are the wrapped env's.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class SingleAgent(gym.Env):
    """One agent choosing the joint action of a multi-agent env and earning the team reward.

    An env of its own holding the multi-agent one as ``env`` (not a ``gym.Wrapper``: it is the env
    single-agent code checks and trains on, so Gymnasium's checker should check it, not the inner)."""

    def __init__(self, env: gym.Env):
        self.env = env
        self.metadata = env.metadata
        self.render_mode = env.render_mode
        if not (isinstance(env.action_space, spaces.Tuple)
                and all(isinstance(s, spaces.Discrete) for s in env.action_space.spaces)):
            raise TypeError(f"the single-agent view takes a Tuple of Discrete actions, not {env.action_space}")
        self.action_space = spaces.MultiDiscrete([s.n for s in env.action_space.spaces])
        # the warehouse env observes per robot (a Tuple); the model env one shared state vector
        self._per_agent = isinstance(env.observation_space, spaces.Tuple)
        flat = spaces.flatten_space(getattr(env, "bounded_observation_space", env.observation_space))
        self.observation_space = spaces.Box(flat.low.astype(np.float32), flat.high.astype(np.float32), flat.shape,
                                            np.float32)

    def _observe(self, obs) -> np.ndarray:
        inner = self.env.observation_space
        return np.asarray(spaces.flatten(inner, obs if not self._per_agent else tuple(obs)), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs, info = self.env.reset(seed=seed, options=options)
        return self._observe(obs), info

    def step(self, action):
        joint = tuple(int(a) for a in np.asarray(action, dtype=np.int64).reshape(-1))
        obs, rewards, terminated, truncated, info = self.env.step(joint)
        info = {**info, "team_cost": {k: float(np.sum(v)) for k, v in info.get("cost", {}).items()}}
        return self._observe(obs), float(np.sum(rewards)), bool(terminated), bool(truncated), info

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()

    def snapshot(self) -> dict:
        """The wrapped env's snapshot (``reset(options={"state": ...})`` takes it back)."""
        return self.env.snapshot()
