"""The one-step semantics of a game IR for a batch of states: which actions each agent has
enabled, and a sampled successor under one *chosen* joint action per state.

The explorer enumerates every joint action of every state; an environment takes one, so
:meth:`Kernel.step` evaluates only the guards and updates of the commands the chosen action can
fire. Both read the model through the explorer's compiled commands (``scmgc.verify.explore``'s
guards, updates and per-player actions), so there is one reading of a CSG, not two.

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
from scmgc.ir.game import PROBABILITY_TOLERANCE, Game, RewardStructure
from scmgc.verify.compile import ExprCompiler, Scalar, constant_values
from scmgc.verify.errors import Unsupported
from scmgc.verify.explore import _command_name, _conjuncts, _describe, _Explorer
from scmgc.verify.shared_compile import SharedCompiler

#: The action name of an mdp/smg agent's unlabelled commands.
TAU = "[]"
IDLE = -1
#: ``Step.label`` of a state where nothing fired (its deadlock self-loop).
NOTHING_FIRED = -2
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
        prepared = _Explorer(game, constant_values(game, constants), compiler_type)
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
            raise Unsupported(f"{_command_name(*prepared.commands[primed[0]])} assigns a value that reads a "
                              f"successor value (x'); the model env does not step such updates yet (the explorer does)")
        if self.model_type == "csg":
            self._prepare_csg(prepared)
        else:
            self._prepare_product(prepared)

    # --- agents and actions ---

    def _prepare_csg(self, x: _Explorer) -> None:
        self.agents = tuple(p.name for p in self.game.players)
        self.agent_actions: tuple[tuple[str, ...], ...] = x.player_actions
        self._enablers = x.movers  # agent -> action -> commands whose guard makes it available

    def _prepare_product(self, x: _Explorer) -> None:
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
        row = [lo if v.init is None else int(self.compiler.evaluate(v.init))
               for v, lo in zip(self.game.all_variables(), self.lows.tolist())]
        S = np.array([row], dtype=np.int64)
        self._check_range(S, None, "the initial state")
        return S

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
        """The compiled ``init`` predicate and :meth:`_init_values`."""
        return self.compiler.compile(self.game.init), self._init_values()

    def _init_values(self) -> list[np.ndarray]:
        """Per variable, the values the ``init`` predicate's one-variable conjuncts allow (the
        candidates rejection sampling draws from; the whole predicate is checked after)."""
        values = [np.arange(lo, hi + 1, dtype=np.int64) for lo, hi in zip(self.lows.tolist(), self.highs.tolist())]
        column = {n: i for i, n in enumerate(self.variables)}
        for c in _conjuncts(self.game.init):
            reads = self._x._reads(c)
            if len(reads) != 1:
                continue
            i = column[next(iter(reads))]
            rows = np.repeat(self.lows[None, :], len(values[i]), axis=0)
            rows[:, i] = values[i]
            values[i] = values[i][_as_bool(self.compiler.compile(c)(rows), len(rows))]
            if not len(values[i]):
                raise SpecError(Diagnostic("no state satisfies the init predicate"))
        return values

    def state_dict(self, row: np.ndarray) -> dict[str, int | bool]:
        """One state as ``{variable: value}`` (booleans as bools)."""
        return {n: bool(v) if n in self.compiler.booleans else int(v) for n, v in zip(self.variables, row.tolist())}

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
        if self.model_type == "csg":
            return self.draw(self.plan(S, joint), uniforms)
        fired, label = self._fire_product(S, joint, uniforms)
        return self.draw(self._plan(S, fired, label), uniforms)

    def plan(self, S: np.ndarray, joint: np.ndarray) -> Plan:
        """csg: what ``joint`` fires in ``S`` and the distributions of those commands' updates,
        before any draw (a single env reuses the plan of a state and joint action it revisits)."""
        if self.model_type != "csg":
            raise ValueError("only a csg's commands are fixed by the joint action alone")
        return self._plan(S, self._fire_csg(S, joint), np.full(len(S), -1, np.int64))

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
                raise SpecError(Diagnostic(
                    f"{_command_name(*x.commands[ci])} writes a variable another command firing with it also writes "
                    f"(state {_describe(self.game, self.variables, S[j])})", x.commands[ci][1].span))
            if cols:
                written[rows[:, None], cols] = True
            X = S[rows]
            probs = np.stack([_on_rows(p, S, rows).astype(float, copy=False) for p, _ in x.updates[ci]], axis=1)
            self._check_distribution(ci, probs, X)
            values = tuple(tuple((col, x._as_column(_on_rows(f, S, rows), col, ci, X))
                                 for col, f in assigns) for _, assigns in x.updates[ci])
            resolved.append(_Fired(ci, x.cmd_module[ci], rows, np.cumsum(probs, axis=1), values))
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
        self._check_range(Y[changed], S[changed], None, [(f.command, f.rows) for f in plan.fired])
        return Step(Y, plan.label)

    def _fire_csg(self, S: np.ndarray, joint: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """The commands the chosen joint actions fire: (command, rows) pairs, by the explorer's
        own rules for one joint move (``_Explorer._joint_plan`` / ``_fired``: PRISM-games' — per
        module at most one command, a labelled one overriding an unlabelled one, more labels
        overriding fewer)."""
        x = self._x
        guards = _Guards(x, S)
        fired = []
        for combo, rows in _groups(joint):
            picks = [x._fired(S, rows, cands, guards, combo) for cands in x._joint_plan(combo)]
            covered = x._covered(rows, combo, picks)
            if not covered.all():
                j = int(rows[~covered][0])
                names = [self.agent_actions[pi][a] for pi, a in enumerate(combo) if a >= 0]
                raise SpecError(Diagnostic(
                    f"in state {_describe(self.game, self.variables, S[j])} no command carries out every action of "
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
            raise SpecError(Diagnostic(f"in state {_describe(self.game, self.variables, S[j])} several agents choose; "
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

    def _check_distribution(self, ci: int, probs: np.ndarray, X: np.ndarray) -> None:
        bad = (probs < 0).any(axis=1) | ~np.isfinite(probs).all(axis=1) | (np.abs(probs.sum(axis=1) - 1) > PROBABILITY_TOLERANCE)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise SpecError(Diagnostic(
                f"the probabilities of {_command_name(*self._x.commands[ci])} are {probs[j].tolist()} in state "
                f"{_describe(self.game, self.variables, X[j])}; they must be non-negative and sum to 1",
                self._x.commands[ci][1].span))

    def _check_range(self, Y: np.ndarray, X: np.ndarray | None, what: str | None, fired=()) -> None:
        out = (Y < self.lows) | (Y > self.highs)
        if not out.any():
            return
        j, col = (int(a[0]) for a in np.nonzero(out))
        rng = f"[{self.lows[col]}..{self.highs[col]}]"
        name = self.variables[col]
        if what is not None:
            raise SpecError(Diagnostic(f"{what} gives `{name}` the value {Y[j, col]}, outside its range {rng}"))
        ci = next((c for c, _ in fired if col in self._x.writes[c]), fired[0][0])
        raise SpecError(Diagnostic(
            f"{_command_name(*self._x.commands[ci])} sets `{name}` to {Y[j, col]}, outside its range {rng}, in state "
            f"{_describe(self.game, self.variables, X[j])}", self._x.commands[ci][1].span,
            hint="guard the command so the update stays in range, or widen the range"))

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
        if self.model_type != "csg":
            if not actions:
                return label == -1
            if len(actions) > 1:
                raise SpecError(Diagnostic(f"joint action [{','.join(actions)}] in a reward of a {self.model_type}"))
            return label == (self.action_names.index(actions[0]) if actions[0] in self.action_names else -3)
        if not actions:  # `[] g : r` of a csg: on every joint move (as the explorer), not a deadlock's loop
            return label != NOTHING_FIRED
        match = np.ones(len(joint), bool)
        for a in actions:
            owner = next((i for i, acts in enumerate(self.agent_actions) if a in acts), None)
            if owner is None:
                return np.zeros(len(joint), bool)
            match &= joint[:, owner] == self.agent_actions[owner].index(a)
        return match


class _Guards:
    """Guard values of a batch, each computed on first use (their shared parts once: SharedCompiler)."""

    def __init__(self, x: _Explorer, S: np.ndarray):
        self._guards, self._compiler, self._S, self._values = x.guards, x.compiler, S, {}

    def __getitem__(self, ci: int) -> np.ndarray:
        if ci not in self._values:
            with self._compiler.batch(self._S):
                self._values[ci] = _as_bool(self._guards[ci](self._S), len(self._S))
        return self._values[ci]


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
