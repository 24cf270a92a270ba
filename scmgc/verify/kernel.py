"""The one-step semantics of a game IR for a batch of states: which actions each agent has
enabled, and a sampled successor under one *chosen* joint action per state.

The explorer enumerates every joint action of every state; an environment takes one, so
:meth:`Kernel.step` evaluates only the guards and updates of the commands the chosen action can
fire. Both step the same :class:`~scmgc.verify.semantics.CommandTable` (its compiled guards and
updates, per-player actions, firing rules and checks), so there is one reading of a CSG, not two.

Agents, and what an agent's action index means, per model type:

- ``csg``: one agent per player; its actions are the explorer's ``player_actions`` (so shields
  and strategies index them alike). A player none of whose actions is enabled is idle (-1); a
  command labelled ``[a]`` fires when its player chose ``a``, one labelled ``[a1,b2]`` when the
  players chose ``a1`` and ``b2``; at most one command of a module fires.
- ``smg``: one agent per player: its labelled actions, then ``[]`` where its modules have
  unlabelled commands. Only the state's owner has enabled actions; the others are idle.
- ``mdp``: one agent ``agent`` with every action, then ``[]`` where there are unlabelled commands.

Where several commands offer the chosen action in one module (nondeterminism an mdp/smg action
does not resolve), one of those enabled is taken uniformly: a randomised scheduler the agent does
not control, which samples one of the model's choices. A state with no enabled choice keeps its
value (PRISM's deadlock self-loop).

Randomness comes in as uniforms in [0, 1), ``(N, n_uniforms)``, so a caller decides how it is
drawn (the envs draw it from counter-based streams, identical for one env and a vector of them).

>>> from scmgc.verify.examples import rps2
>>> k = Kernel(rps2(), {"k": 1})
>>> k.agents, k.agent_actions
(('player1', 'player2'), (('r1', 'p1', 's1'), ('r2', 'p2', 's2')))
>>> S = np.repeat(k.initial_states(), 2, axis=0)
>>> k.enabled(S)[0].astype(int).tolist()
[[1, 1, 1], [1, 1, 1]]
>>> k.step(S, np.array([[0, 1], [2, 1]]), np.zeros((2, k.n_uniforms))).states.tolist()  # win: player 2, 1
[[2], [1]]
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Mapping

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.ir.expr import Expr
from scmgc.ir.game import Game, RewardStructure
from scmgc.verify.compile import ExprCompiler, Scalar, constant_values
from scmgc.verify.errors import Unsupported
from scmgc.verify.semantics import NOTHING_FIRED, CommandTable, init_candidates, reward_label, state_dict
from scmgc.verify.shared_compile import SharedCompiler

#: The action name of an mdp/smg agent's unlabelled commands.
TAU = "[]"
IDLE = -1
#: Rejection-sampling attempts per round when drawing initial states from an ``init`` predicate.
INIT_ATTEMPTS = 64
INIT_ROUNDS = 64


@dataclass(frozen=True, eq=False)
class _Fired:
    """One command firing in ``rows``: its module, cumulative update probabilities (k, updates),
    and per update the values it assigns, ``(column, (k,) values)``."""

    command: int
    module: int
    rows: np.ndarray
    cum: np.ndarray
    values: tuple[tuple[tuple[int, np.ndarray], ...], ...]


@dataclass(frozen=True, eq=False)
class Plan:
    """What fires in a batch of states (see :meth:`Kernel.plan`) and the step's label."""

    states: np.ndarray
    fired: tuple[_Fired, ...]
    label: np.ndarray


@dataclass(frozen=True, eq=False)
class Step:
    """Successors of a batch: ``states`` (N, n_vars); ``label`` the action taken (mdp/smg: an
    index into ``Kernel.action_names``, -1 unlabelled; csg: -1), ``NOTHING_FIRED`` where no
    command fired."""

    states: np.ndarray
    label: np.ndarray


class Kernel:
    """Enabled actions and sampled successors of ``game`` (undefined constants from ``constants``)."""

    def __init__(self, game: Game, constants: Mapping[str, Scalar] | None = None,
                 compiler_type: type[ExprCompiler] = SharedCompiler):
        # Shared subexpressions: a refined guard's forbid conditions are evaluated once a batch.
        prepared = CommandTable(game, constant_values(game, constants), compiler_type)
        self.game = game
        self.model_type = game.model_type
        self._x = prepared
        c = prepared.compiler
        #: The compiler of state expressions (no property-only labels such as ``init``).
        self.compiler = ExprCompiler(c.columns, c.constants, c.formulas, c.labels, None, c.undefined, c.booleans)
        self.constants = dict(prepared.constants)
        self.variables: tuple[str, ...] = prepared.names
        self.lows, self.highs = prepared.lows, prepared.highs
        self.action_names: tuple[str, ...] = prepared.action_names
        self.n_modules = len(game.modules)
        self._reward_items: dict[str, list] = {}
        #: Per module two uniforms: one picks among its offering commands, one the update.
        self.n_uniforms = 2 * max(1, self.n_modules)
        primed = sorted({ci for ci, _, _ in prepared.primed_deps})
        if primed:
            raise Unsupported(f"{prepared.command_name(primed[0])} assigns a value that reads a "
                              f"successor value (x'); the model env does not step such updates yet (the explorer does)")
        if self.model_type == "csg":
            self._prepare_csg(prepared)
        else:
            self._prepare_product(prepared)

    # --- agents and actions ---

    def _prepare_csg(self, x: CommandTable) -> None:
        self.agents = tuple(p.name for p in self.game.players)
        self.agent_actions: tuple[tuple[str, ...], ...] = x.player_actions
        self._enablers = x.movers  # agent -> action -> commands whose guard makes it available

    def _prepare_product(self, x: CommandTable) -> None:
        g = self.game
        if self.model_type == "mdp":
            owned = [(list(self.action_names), list(x.unlabelled))]
            self.agents = ("agent",)
        else:
            unowned = [a for a, p in zip(self.action_names, x.action_player) if p < 0]
            if unowned:
                raise Unsupported(f"action `{unowned[0]}` of this smg belongs to no player, so no agent can choose it")
            owned = []
            for pi, p in enumerate(g.players):
                acts = [a for a, ap in zip(self.action_names, x.action_player) if ap == pi]
                owned.append((acts, [ci for ci in x.unlabelled if x.cmd_player[ci] == pi]))
            self.agents = tuple(p.name for p in g.players)
        self.agent_actions = tuple(tuple(acts) + ((TAU,) if tau else ()) for acts, tau in owned)
        index = {a: i for i, a in enumerate(self.action_names)}
        #: agent -> action -> (global action index or -1 for TAU, per module the offering commands)
        self._offers: list[list[tuple[int, list[list[int]]]]] = []
        for acts, tau in owned:
            row = [(index[a], x.sync[index[a]]) for a in acts]
            if tau:
                row.append((-1, [tau]))  # unlabelled commands interleave: one pool, pick one
            self._offers.append(row)

    @property
    def n_agents(self) -> int:
        return len(self.agents)

    @property
    def max_actions(self) -> int:
        return max((len(a) for a in self.agent_actions), default=0)

    # --- states ---

    def initial_states(self) -> np.ndarray:
        """The initial state (no ``init`` predicate), as one row."""
        if self.game.init is not None:
            raise SpecError("this model's initial states are an `init ... endinit` predicate; draw them with "
                            "Kernel.sample_initial")
        return self._x.initial_state()

    def sample_initial(self, n: int, draw) -> np.ndarray:
        """``n`` initial states, one per random stream: ``draw(round)`` returns uniforms
        ``(n, INIT_ATTEMPTS, n_vars)`` for that round. Without an ``init`` predicate every stream
        gets the initial state; with one, a state uniform over those satisfying it (rejection
        sampling from the values its one-variable conjuncts allow)."""
        if self.game.init is None:
            return np.repeat(self.initial_states(), n, axis=0)
        init, values = self._init
        sizes = np.array([len(v) for v in values], dtype=float)
        out = np.zeros((n, len(self.variables)), np.int64)
        todo = np.ones(n, bool)
        for r in range(INIT_ROUNDS):
            u = draw(r)
            pick = np.minimum(np.floor(u * sizes).astype(np.int64), (sizes - 1).astype(np.int64))
            cand = np.stack([values[i][pick[..., i]] for i in range(len(values))], axis=-1)  # (N, attempts, n_vars)
            flat = cand.reshape(-1, cand.shape[-1])
            ok = np.broadcast_to(np.asarray(init(flat), dtype=bool), (len(flat),)).reshape(cand.shape[:2])
            hit = ok.any(axis=1) & todo
            first = np.argmax(ok, axis=1)
            out[hit] = cand[hit, first[hit]]
            todo &= ~hit
            if not todo.any():
                return out
        raise Unsupported(f"no state satisfying the init predicate was found in {INIT_ROUNDS * INIT_ATTEMPTS} "
                          f"uniform draws from the variables' ranges; the env cannot sample this model's initial "
                          f"states (narrow the ranges or give variables initial values)")

    @cached_property
    def _init(self):
        """The compiled ``init`` predicate and, per variable, the values its one-variable
        conjuncts allow (:func:`~scmgc.verify.semantics.init_candidates`)."""
        return (self.compiler.compile(self.game.init),
                init_candidates(self.compiler, self.variables, self.lows, self.highs, self.game.init))

    def state_dict(self, row: np.ndarray) -> dict[str, int | bool]:
        """One state as ``{variable: value}`` (booleans as bools)."""
        return state_dict(self.game, self.variables, row)

    def evaluate(self, e: Expr, S: np.ndarray) -> np.ndarray:
        """A state expression (variables, constants, formulas, labels) in every row of ``S``."""
        return np.broadcast_to(np.asarray(self.compiler.compile(e)(S)), (len(S),))

    # --- enabled actions ---

    def enabled(self, S: np.ndarray) -> np.ndarray:
        """``(N, n_agents, max_actions)`` bool: which of its actions each agent may choose."""
        n = len(S)
        out = np.zeros((n, self.n_agents, self.max_actions), bool)
        guards = _Guards(self._x, S)
        if self.model_type == "csg":
            for pi, per_action in enumerate(self._enablers):
                for ai, cmds in enumerate(per_action):
                    for ci in cmds:
                        out[:, pi, ai] |= guards[ci]
            return out
        for pi, offers in enumerate(self._offers):
            for ai, (g, modules) in enumerate(offers):
                if g < 0:  # unlabelled: any one of them
                    on = np.zeros(n, bool)
                    for ci in modules[0]:
                        on |= guards[ci]
                else:  # synchronised: every module with the action offers an enabled command
                    on = np.ones(n, bool)
                    for cmds in modules:
                        any_cmd = np.zeros(n, bool)
                        for ci in cmds:
                            any_cmd |= guards[ci]
                        on &= any_cmd
                out[:, pi, ai] = on
        return out

    @staticmethod
    def legal(joint: np.ndarray, enabled: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``joint`` made a choice of the model: an agent with nothing enabled is idle; one that
        chose a disabled action takes its first enabled one. Returns (joint, replaced (N, agents))."""
        joint = np.asarray(joint, dtype=np.int64)
        has = enabled.any(axis=2)
        if not enabled.shape[2]:
            return np.full(joint.shape, IDLE, np.int64), np.zeros(joint.shape, bool)
        inside = (joint >= 0) & (joint < enabled.shape[2])
        picked = np.take_along_axis(enabled, np.where(inside, joint, 0)[:, :, None], axis=2)[:, :, 0]
        ok = inside & picked
        fixed = np.where(has, np.where(ok, joint, np.argmax(enabled, axis=2)), IDLE)
        return fixed, has & ~ok

    # --- successors ---

    def step(self, S: np.ndarray, joint: np.ndarray, uniforms: np.ndarray) -> Step:
        """Successors of ``S`` under ``joint`` ((N, n_agents), a legal choice: see :meth:`legal`),
        sampled with ``uniforms`` ((N, n_uniforms) in [0, 1))."""
        S = np.asarray(S, dtype=np.int64)
        joint = np.asarray(joint, dtype=np.int64)
        return self.draw(self.plan(S, joint, uniforms), uniforms)

    def plan(self, S: np.ndarray, joint: np.ndarray, uniforms: np.ndarray | None = None) -> Plan:
        """What ``joint`` fires in ``S`` and the distributions of those commands' updates, before
        any draw (a single env reuses the plan of a state and joint action it revisits). A csg's
        commands are fixed by the joint action alone; an mdp/smg's, where several offer the
        action in one module, by the scheduler's pick from ``uniforms`` (column ``2 * module``)."""
        if self.model_type == "csg":
            return self._plan(S, self._fire_csg(S, joint), np.full(len(S), -1, np.int64))
        if uniforms is None:
            raise ValueError(f"an {self.model_type}'s commands are picked with uniforms: pass them to plan")
        fired, label = self._fire_product(S, joint, uniforms)
        return self._plan(S, fired, label)

    def _plan(self, S: np.ndarray, fired: list[tuple[int, np.ndarray]], label: np.ndarray) -> Plan:
        with self._x.compiler.batch(S):  # the updates read the parts they share with the guards
            return self._resolve(S, fired, label)

    def _resolve(self, S: np.ndarray, fired: list[tuple[int, np.ndarray]], label: np.ndarray) -> Plan:
        x = self._x
        written = np.zeros(S.shape, bool)
        resolved = []
        for ci, rows in fired:
            cols = sorted(x.writes[ci])
            already = written[rows][:, cols].any(axis=1) if cols else None
            if already is not None and already.any():
                j = int(rows[already][0])
                x.check_writes(_firing_in(fired, j), S[j])  # raises: the explorer's message
            if cols:
                written[rows[:, None], cols] = True
            X = S[rows]
            probs = [_on_rows(p, S, rows).astype(float, copy=False) for p, _ in x.updates[ci]]
            x.check_distribution(ci, probs, X)
            values = tuple(tuple((col, x.as_integers(_on_rows(f, S, rows), col, ci, X))
                                 for col, f in assigns) for _, assigns in x.updates[ci])
            resolved.append(_Fired(ci, x.cmd_module[ci], rows, np.cumsum(np.stack(probs, axis=1), axis=1), values))
        label = label.copy()
        nothing = np.ones(len(S), bool)
        for _, rows in fired:
            nothing[rows] = False
        label[nothing] = NOTHING_FIRED
        return Plan(S, tuple(resolved), label)

    def draw(self, plan: Plan, uniforms: np.ndarray) -> Step:
        """A successor of each state of ``plan``: each fired command's update drawn with its
        module's uniform (column ``2 * module + 1``)."""
        S = plan.states
        Y = S.copy()
        changed = np.zeros(len(S), bool)
        for f in plan.fired:
            u = uniforms[f.rows, 2 * f.module + 1] * f.cum[:, -1]
            choice = np.minimum((f.cum <= u[:, None]).sum(axis=1), f.cum.shape[1] - 1)
            for ui, assigns in enumerate(f.values):
                if not assigns:
                    continue
                sel = choice == ui
                if not sel.any():
                    continue
                target = f.rows[sel]
                for col, v in assigns:
                    Y[target, col] = v[sel]
                changed[target] = True
        rows = np.flatnonzero(changed)
        fired = [(f.command, f.rows) for f in plan.fired]
        self._x.check_range(Y[rows], S[rows], lambda j: _firing_in(fired, int(rows[j])))
        return Step(Y, plan.label)

    def _fire_csg(self, S: np.ndarray, joint: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """The commands the chosen joint actions fire: (command, rows) pairs, by the explorer's
        own rules for one joint move (``CommandTable.joint_plan`` / ``fired``: PRISM-games' — per
        module at most one command, a labelled one overriding an unlabelled one, more labels
        overriding fewer)."""
        x = self._x
        guards = _Guards(x, S)
        fired = []
        for combo, rows in _groups(joint):
            picks = [x.fired(S, rows, cands, guards, combo) for cands in x.joint_plan(combo)]
            covered = x.covered(rows, combo, picks)
            if not covered.all():
                j = int(rows[~covered][0])
                names = [self.agent_actions[pi][a] for pi, a in enumerate(combo) if a >= 0]
                raise SpecError(Diagnostic(
                    f"in state {x.describe(S[j])} no command carries out every action of "
                    f"the joint action [{','.join(names)}]; PRISM-games drops such a joint move, so it is not a "
                    f"move of the model"))
            for pick in picks:
                for ci in np.unique(pick[pick >= 0]).tolist():
                    fired.append((ci, rows[pick == ci]))
        return fired

    def _fire_product(self, S: np.ndarray, joint: np.ndarray, uniforms: np.ndarray):
        """mdp/smg: the deciding agent's action, one offering command per synchronising module."""
        n = len(S)
        label = np.full(n, -1, np.int64)
        acting = joint >= 0
        if (acting.sum(axis=1) > 1).any():
            j = int(np.flatnonzero(acting.sum(axis=1) > 1)[0])
            raise SpecError(Diagnostic(f"in state {self._x.describe(S[j])} several agents choose; "
                                       f"in an {self.model_type} one agent decides each state"))
        fired = []
        for pi, offers in enumerate(self._offers):
            for (ai,), rows in _groups(joint[:, [pi]]):
                if ai < 0:
                    continue
                g, modules = offers[ai]
                label[rows] = g
                for mi, cmds in enumerate(modules):
                    if g < 0:
                        col = 0
                    else:
                        col = self._x.cmd_module[cmds[0]]
                    X = S[rows]
                    on = np.stack([_as_bool(self._x.guards[ci](X), len(rows)) for ci in cmds], axis=1)
                    count = on.sum(axis=1)
                    live = count > 0
                    nth = np.floor(uniforms[rows, 2 * col] * count).astype(np.int64)
                    which = np.argmax(np.cumsum(on, axis=1) > nth[:, None], axis=1)
                    for k, ci in enumerate(cmds):
                        sel = rows[live & (which == k)]
                        if len(sel):
                            fired.append((ci, sel))
        return fired, label

    # --- rewards ---

    def state_reward(self, rs: RewardStructure, S: np.ndarray) -> np.ndarray:
        """The state rewards of ``rs`` in every state of ``S`` (items without actions)."""
        return self._reward_sum(rs, S, lambda actions: actions is None)

    def transition_reward(self, rs: RewardStructure, S: np.ndarray, joint: np.ndarray, label: np.ndarray) -> np.ndarray:
        """The transition rewards of ``rs`` for the joint action taken in ``S`` (csg: ``joint``;
        mdp/smg: the step's ``label``), matched as the verifier matches them
        (:mod:`scmgc.verify.properties`: ``[a1,b2]`` when those players chose those actions)."""
        return self._reward_sum(rs, S, lambda actions: None if actions is None else self._labelled(actions, joint, label))

    def _reward_sum(self, rs: RewardStructure, S: np.ndarray, applies) -> np.ndarray:
        n = len(S)
        total = np.zeros(n)
        if rs.name not in self._reward_items:
            self._reward_items[rs.name] = [(self.compiler.compile(i.guard), self.compiler.compile(i.value), i.actions)
                                           for i in rs.items]
        for guard_f, value_f, actions in self._reward_items[rs.name]:
            match = applies(actions)
            if match is None or match is False:
                continue
            guard = _as_bool(guard_f(S), n)
            if match is not True:
                guard = guard & match
            if guard.any():
                total += np.where(guard, np.broadcast_to(np.asarray(value_f(S), dtype=float), (n,)), 0.0)
        return total

    def _labelled(self, actions: tuple[str, ...], joint: np.ndarray, label: np.ndarray) -> np.ndarray:
        rule = reward_label(self.model_type, actions, self.action_names, self.agent_actions)
        return rule.matches(label, joint)


class _Guards:
    """Guard values of a batch, each computed on first use (their shared parts once: SharedCompiler)."""

    def __init__(self, x: CommandTable, S: np.ndarray):
        self._guards, self._compiler, self._S, self._values = x.guards, x.compiler, S, {}

    def __getitem__(self, ci: int) -> np.ndarray:
        if ci not in self._values:
            with self._compiler.batch(self._S):
                self._values[ci] = _as_bool(self._guards[ci](self._S), len(self._S))
        return self._values[ci]


def _firing_in(fired: list[tuple[int, np.ndarray]], row: int) -> list[int]:
    """The commands of ``fired`` ((command, rows) pairs, module order) that fire in ``row``."""
    return [ci for ci, rows in fired if (rows == row).any()]


def _on_rows(f, S: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``f(S[rows])``, computed as ``f(S)[rows]`` so that, in a batch scope of ``S``, its parts
    shared with the batch's guards are read, not evaluated again; where ``f`` cannot be evaluated
    on some row outside ``rows`` (an operator error), on ``S[rows]`` alone."""
    try:
        return np.broadcast_to(np.asarray(f(S)), (len(S),))[rows]
    except SpecError:
        X = S[rows]
        return np.broadcast_to(np.asarray(f(X)), (len(X),))


def _groups(keys: np.ndarray):
    """``(key tuple, rows)`` for each distinct row of ``keys`` (N, k)."""
    if len(keys) == 1:
        return [(tuple(keys[0].tolist()), np.zeros(1, np.int64))]
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(inverse, kind="stable")
    bounds = np.cumsum(np.bincount(inverse, minlength=len(uniq)))[:-1]
    return [(tuple(u), rows) for u, rows in zip(uniq.tolist(), np.split(order, bounds))]


def _as_bool(value, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=bool), (n,))
