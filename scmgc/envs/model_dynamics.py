"""The batched dynamics every model env shares: B copies of a game IR as arrays.

One step of copy ``i`` from state ``S[i]`` under joint action ``joint[i]``: the joint action is
made a choice of the model (:meth:`scmgc.verify.kernel.Kernel.legal`), the successor is drawn
with the kernel from the copy's own random stream, and the step earns, per agent, the model's
reward and cost structures: the transition rewards of the joint action (matched as the verifier
matches them) plus the state rewards of the state *entered*. Over an episode that is PRISM's
cumulative reward ``C`` of the path without the initial state's state reward and with the last
state's: the shift puts the cost of entering a collision state on the step whose action caused
it, where a learner can attribute it.

**Attribution to agents.** Agents are the model's players (mdp: one agent). A structure whose
``agent`` is set (the lowering's ``collision_r1``, ``delivery_r2``) is charged to the player
that owns that robot, and grouped under its spec name (``collision``, ``delivery``); a structure
with no per-agent part (``safety_violations`` of the paper's listing) is every agent's. An
agent's reward is the sum over the reward groups; ``cost`` maps each cost group to per-agent
values. The totals the lowering also emits (``collision`` = sum of ``collision_r*``) are not
counted again.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from scmgc.ir.game import Game, RewardStructure
from scmgc.verify.compile import Scalar
from scmgc.verify.kernel import INIT_ATTEMPTS, NOTHING_FIRED, Kernel
from scmgc.envs import streams

DEFAULT_MAX_STEPS = 500
#: Most entries a single env remembers per cache (masks, plans, state rewards of a state).
MASK_CACHE = 1 << 16


@dataclass(frozen=True, eq=False)
class Outcome:
    """One step of N copies: next ``states``; ``rewards`` (N, agents); ``costs`` name -> (N, agents);
    ``replaced`` (N, agents): the agents whose disabled choice was replaced; ``stuck`` (N,): no
    command fired (a deadlock's self-loop)."""

    states: np.ndarray
    rewards: np.ndarray
    costs: dict[str, np.ndarray]
    replaced: np.ndarray
    stuck: np.ndarray


@dataclass(frozen=True)
class Emitted:
    """Numpy functions an emitted env module carries: per structure name ``f(S, A, taken, S2)``
    (what one step from ``S`` under joint action ``A``, mdp/smg label ``taken``, into ``S2``
    earns), per label name ``f(S)``."""

    structures: Mapping[str, Callable]
    labels: Mapping[str, Callable]


@dataclass(frozen=True)
class Group:
    """A spec-level reward or cost: per agent the structures charged to it (``shared``: every agent's)."""

    name: str
    per_agent: tuple[tuple[RewardStructure, ...], ...]
    shared: RewardStructure | None


def attribution(game: Game, agents: tuple[str, ...], kind: str) -> tuple[Group, ...]:
    """The ``kind`` ("reward"/"cost") structures of ``game`` grouped by spec name, charged to ``agents``."""
    structures = [rs for rs in game.rewards if rs.kind == kind]
    owner = {}
    for rs in structures:
        if rs.agent is not None:
            owner[rs.name] = _agent_index(game, agents, rs.agent)
    groups: dict[str, dict] = {}
    for rs in structures:
        if rs.agent is not None and owner[rs.name] is not None:
            base = rs.name.removesuffix(f"_{rs.agent}")
            groups.setdefault(base, {"per": [[] for _ in agents], "shared": None})["per"][owner[rs.name]].append(rs)
        else:
            groups.setdefault(rs.name, {"per": [[] for _ in agents], "shared": None})["shared"] = rs
    out = []
    for name, g in groups.items():
        split = any(g["per"])
        out.append(Group(name, tuple(tuple(p) for p in g["per"]), None if split else g["shared"]))
    return tuple(out)


def _agent_index(game: Game, agents: tuple[str, ...], robot: str) -> int | None:
    """The agent (player) a structure charged to ``robot`` belongs to: the player named so, or
    the one owning the robot's module (``robot_<name>``, or a module named ``robot``)."""
    if len(agents) == 1:
        return 0
    for i, p in enumerate(game.players):
        if p.name == robot or f"robot_{robot}" in p.modules or robot in p.modules:
            return agents.index(p.name) if p.name in agents else None
    return None


class ModelDynamics:
    """The model's step, rewards and costs for batches of states (see the module docstring)."""

    def __init__(self, game: Game, constants: Mapping[str, Scalar] | None = None, max_steps: int = DEFAULT_MAX_STEPS,
                 emitted: Emitted | None = None):
        if max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, not {max_steps}")
        self.game = game
        self.kernel = Kernel(game, constants)
        self.max_steps = int(max_steps)
        self.agents = self.kernel.agents
        self.rewards = attribution(game, self.agents, "reward")
        self.costs = attribution(game, self.agents, "cost")
        self._labels = [(lab.name, self.kernel.compiler.compile(lab.expr)) for lab in game.labels]
        self._structures: dict = {}
        self._mask_cache: dict[bytes, np.ndarray] = {}
        self._plans: dict[bytes, tuple] = {}
        self._entered: dict[bytes, dict[str, np.ndarray]] = {}
        self._label_cache: dict[bytes, dict[str, np.ndarray]] = {}
        if emitted is not None:
            self._use(emitted)

    def _use(self, emitted: Emitted) -> None:
        """Evaluate structures and labels with an emitted module's numpy functions."""
        names = {rs.name for rs in self.game.rewards}
        if set(emitted.structures) != names or set(emitted.labels) != {lab.name for lab in self.game.labels}:
            raise ValueError("the emitted structures and labels are not the model's: recompile the env")
        self._structures = dict(emitted.structures)
        self._labels = list(emitted.labels.items())

    @property
    def n_actions(self) -> tuple[int, ...]:
        """Size of each agent's action space (at least 1: an agent without actions is always idle)."""
        return tuple(max(1, len(a)) for a in self.kernel.agent_actions)

    def initial(self, keys: np.ndarray) -> np.ndarray:
        """An initial state per key (drawn from the key's own stream)."""
        n_vars = len(self.kernel.variables)

        def draw(r: int) -> np.ndarray:
            block = INIT_ATTEMPTS * n_vars
            u = streams.uniforms(keys, np.full(len(keys), r * block), block, streams.INIT_SALT)
            return u.reshape(len(keys), INIT_ATTEMPTS, n_vars)
        return self.kernel.sample_initial(len(keys), draw)

    def masks(self, S: np.ndarray) -> np.ndarray:
        """``(N, agents, max_actions)``: the actions each agent has enabled (one state's are
        remembered: a single env revisits few states, and evaluating every guard is its cost)."""
        if len(S) == 1:
            return self._remembered(self._mask_cache, S[0], lambda: self._masks(S)).copy()
        return self._masks(S)

    def _masks(self, S: np.ndarray) -> np.ndarray:
        m = self.kernel.enabled(S)
        width = max(self.n_actions)
        if m.shape[2] < width:
            m = np.concatenate([m, np.zeros((len(S), m.shape[1], width - m.shape[2]), bool)], axis=2)
        return m

    def step(self, S: np.ndarray, joint: np.ndarray, enabled: np.ndarray, keys: np.ndarray, t: np.ndarray) -> Outcome:
        """One step of every copy from ``S`` (``enabled``: its masks) at step ``t`` of its stream."""
        k = self.kernel
        joint, replaced = k.legal(joint, enabled[:, :, :max(1, k.max_actions)])
        u = streams.uniforms(keys, t.astype(np.uint64) * np.uint64(k.n_uniforms), k.n_uniforms)
        if len(S) == 1 and k.model_type == "csg":
            plan, moving = self._remembered_plan(S, joint)
            step = k.draw(plan, u)
            entered = self._remembered(self._entered, step.states, lambda: self._state_parts(step.states))
        else:
            step = k.step(S, joint, u)
            moving, entered = self._moving_parts(S, joint, step.label), self._state_parts(step.states)
        earned = {}
        for name, fn in self._structures.items():
            earned[name] = np.broadcast_to(fn(S, joint, step.label, step.states), (len(S),))
        for name, part in moving.items():
            earned[name] = part + entered[name]
        rewards = np.zeros((len(S), len(self.agents)))
        for g in self.rewards:
            rewards += self._group(g, earned)
        costs = {g.name: self._group(g, earned) for g in self.costs}
        return Outcome(step.states, rewards, costs, replaced, step.label == NOTHING_FIRED)

    # What one step earns of a structure: its transition rewards ("moving": the joint action's in
    # the state left), plus the state rewards of the state entered (so a collision's cost lands
    # on the step whose action caused it). A single env remembers both per state (and joint action).

    def _moving_parts(self, S: np.ndarray, joint: np.ndarray, label: np.ndarray) -> dict[str, np.ndarray]:
        return {rs.name: self.kernel.transition_reward(rs, S, joint, label)
                for rs in self.game.rewards if rs.name not in self._structures}

    def _state_parts(self, S: np.ndarray) -> dict[str, np.ndarray]:
        return {rs.name: self.kernel.state_reward(rs, S) for rs in self.game.rewards if rs.name not in self._structures}

    def _remembered_plan(self, S: np.ndarray, joint: np.ndarray):
        def make():
            plan = self.kernel.plan(S.copy(), joint.copy())
            return plan, self._moving_parts(S, joint, plan.label)
        return self._remembered(self._plans, np.concatenate([S[0], joint[0]]), make)

    @staticmethod
    def _remembered(cache: dict, row: np.ndarray, make):
        key = row.tobytes()
        value = cache.get(key)
        if value is None:
            if len(cache) >= MASK_CACHE:
                cache.clear()
            value = cache[key] = make()
        return value

    def _group(self, g: Group, earned: dict[str, np.ndarray]) -> np.ndarray:
        """(N, agents): what each agent earns of group ``g`` in one step."""
        if g.shared is not None:
            return np.repeat(np.asarray(earned[g.shared.name])[:, None], len(self.agents), axis=1)
        n = len(next(iter(earned.values())))
        out = np.zeros((n, len(self.agents)))
        for i, structures in enumerate(g.per_agent):
            for rs in structures:
                out[:, i] += earned[rs.name]
        return out

    def labels(self, S: np.ndarray) -> dict[str, np.ndarray]:
        """Each label's value in every state of ``S`` (one state's are remembered)."""
        if len(S) == 1:
            return self._remembered(self._label_cache, S[0], lambda: self._label_values(S))
        return self._label_values(S)

    def _label_values(self, S: np.ndarray) -> dict[str, np.ndarray]:
        return {name: np.broadcast_to(np.asarray(f(S), dtype=bool), (len(S),)) for name, f in self._labels}
