"""Explicit-state exploration of a game IR into CSR-style arrays.

States are rows of a matrix (one column per variable, globals first, then each module's
variables) and are encoded as bit-packed codes (:class:`StateCodes`), the first variable most
significant, so that sorting codes sorts states lexicographically (PRISM's state order). Exploration is a BFS in
batches: every guard, probability and assignment is a compiled numpy function applied to the
whole frontier at once; new states are found with ``np.unique`` / ``np.isin``.

The result, :class:`ExploredGame`, stores ``state -> choices -> transitions`` as offsets:
the choices of state ``s`` are ``choice_offsets[s]:choice_offsets[s+1]``, the transitions of
choice ``c`` are ``trans_offsets[c]:trans_offsets[c+1]`` (``targets``, ``probs``). A choice is
labelled by its action (``mdp``/``smg``) or by one action (or idle, -1) per player (``csg``).

Semantics per model type are those of :mod:`scmgc.ir.game` (PRISM-games'). Deadlock states get
a self-loop, as PRISM does by default; they are marked in ``deadlock``.
"""

from __future__ import annotations

import ctypes
import itertools
from dataclasses import dataclass, field
from functools import cached_property
from typing import Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.ir.expr import Binary, Expr, LabelRef, Primed, Ref
from scmgc.ir.game import PROBABILITY_TOLERANCE as PROB_TOLERANCE
from scmgc.ir.game import BoolType, Command, Game
from scmgc.ir.players import csg_players
from scmgc.ir.printer import print_expr
from scmgc.progress import report
from scmgc.verify.compile import Compiled, ExprCompiler, Scalar, constant_values
from scmgc.verify.errors import Unsupported

#: ``choice_action`` of a self-loop added to a deadlock state, and of an unlabelled command.
DEADLOCK_ACTION = -2
UNLABELLED = -1
#: Most states an ``init ... endinit`` predicate may be enumerated over.
MAX_INIT_ENUMERATION = 10_000_000
BATCH = 1 << 15
#: Up to this many combinations of the players' actions, joint moves are enumerated directly.
DIRECT_JOINT_MOVES = 1024
#: Bits of a state code word (int64, kept non-negative).
WORD_BITS = 63


@dataclass(frozen=True, eq=False)
class ExploredGame:
    """The reachable part of a game as arrays (see the module docstring for the layout)."""

    game: Game
    constants: dict[str, Scalar]
    variables: tuple[str, ...]
    lows: np.ndarray
    highs: np.ndarray
    states: np.ndarray  # (n_states, n_vars), the narrowest int type of the ranges, sorted lexicographically
    initial: np.ndarray  # indices of the initial states
    choice_offsets: np.ndarray  # (n_states + 1,)
    trans_offsets: np.ndarray  # (n_choices + 1,)
    targets: np.ndarray  # (n_transitions,) state indices
    probs: np.ndarray  # (n_transitions,)
    action_names: tuple[str, ...]  # mdp/smg: names indexed by choice_action
    choice_action: np.ndarray  # (n_choices,) index into action_names, UNLABELLED or DEADLOCK_ACTION
    players: tuple[str, ...]
    player_actions: tuple[tuple[str, ...], ...]  # csg: each player's actions
    choice_joint: np.ndarray  # csg: (n_choices, n_players) index into player_actions[i], -1 idle
    choice_player: np.ndarray  # smg: (n_choices,) owning player, -1 none
    state_player: np.ndarray  # smg: (n_states,) owning player, -1 none (a single choice)
    deadlock: np.ndarray  # (n_states,) bool
    compiler: ExprCompiler = field(repr=False)
    #: (n_states,) bool: states at the depth bound of ``explore(..., depth=k)``, not expanded.
    horizon: np.ndarray | None = None

    @property
    def model_type(self) -> str:
        return self.game.model_type

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_choices(self) -> int:
        return len(self.trans_offsets) - 1

    @property
    def n_transitions(self) -> int:
        return len(self.targets)

    @cached_property
    def choice_state(self) -> np.ndarray:
        """The source state of every choice (int32 where the states fit)."""
        return np.repeat(np.arange(self.n_states, dtype=index_dtype(self.n_states)), np.diff(self.choice_offsets))

    @cached_property
    def matrix(self) -> sp.csr_matrix:
        """Choices x states transition probabilities, sharing ``probs``, ``targets`` and
        ``trans_offsets`` (no copy where their index types agree, as :func:`explore` builds them)."""
        return sp.csr_matrix((self.probs, self.targets, self.trans_offsets), shape=(self.n_choices, self.n_states),
                             copy=False)

    @cached_property
    def predecessors(self) -> sp.csr_matrix:
        """States x choices: the choices with a transition into each state (the reverse map,
        built on first use: backward searches touch only the edges into the states they add)."""
        pattern = sp.csr_matrix((np.ones(self.n_transitions, np.int8), self.targets, self.trans_offsets),
                                shape=(self.n_choices, self.n_states))
        return pattern.T.tocsr()

    def evaluate(self, e: Expr) -> np.ndarray:
        """Value of a state expression (variables, constants, formulas, labels) in every state."""
        value = self.compiler.compile(e)(self.states)
        return np.broadcast_to(np.asarray(value), (self.n_states,)).copy()

    def state_dict(self, index: int) -> dict[str, int | bool]:
        """One state as ``{variable: value}``."""
        return _state_dict(self.game, self.variables, self.states[index])


def index_dtype(n: int) -> type:
    """The narrowest of int32 / int64 holding indices below ``n`` (and scipy's index types).

    >>> index_dtype(10**6).__name__, index_dtype(2**31).__name__
    ('int32', 'int64')
    """
    return np.int32 if n < np.iinfo(np.int32).max else np.int64


def narrowest(lows: np.ndarray, highs: np.ndarray) -> type:
    """The smallest signed integer type holding every value between ``lows`` and ``highs``.

    >>> narrowest(np.array([0, -1]), np.array([127, 5])).__name__, narrowest(np.array([0]), np.array([128])).__name__
    ('int8', 'int16')
    """
    lo, hi = (int(lows.min()), int(highs.max())) if len(lows) else (0, 0)
    return next(t for t in (np.int8, np.int16, np.int32, np.int64) if np.iinfo(t).min <= lo and hi <= np.iinfo(t).max)


def explore(game: Game, constants: Mapping[str, Scalar] | None = None, depth: int | None = None) -> ExploredGame:
    """Explore the reachable states of ``game`` (undefined constants taken from ``constants``).

    ``depth``: stop after that many BFS rounds; the states first found in the last round are not
    expanded and get a self-loop (marked in ``horizon`` and, like a deadlock, in ``deadlock``)."""
    values = constant_values(game, constants)
    explored = _Explorer(game, values).run(depth)
    _return_freed_memory()
    return explored


def _return_freed_memory() -> None:
    """Hand the exploration's freed hash tables and batches back to the operating system: glibc
    keeps freed heap memory for reuse, which left ~100 bytes per transition resident after a
    large exploration (docs/benchmarks.md, *Memory*). A no-op where there is no glibc."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


def _conjuncts(e: Expr) -> list[Expr]:
    if isinstance(e, Binary) and e.op == "&":
        return _conjuncts(e.left) + _conjuncts(e.right)
    return [e]


def _state_dict(game: Game, names: Sequence[str], row: np.ndarray) -> dict[str, int | bool]:
    out: dict[str, int | bool] = {}
    for name, v in zip(names, row):
        var = game.variable(name)
        out[name] = bool(v) if var is not None and isinstance(var.type, BoolType) else int(v)
    return out


def _describe(game: Game, names: Sequence[str], row: np.ndarray) -> str:
    return "(" + ", ".join(f"{k}={str(v).lower() if isinstance(v, bool) else v}"
                           for k, v in _state_dict(game, names, row).items()) + ")"


def _command_name(module: str, c: Command) -> str:
    label = ",".join(c.actions)
    where = c.origin or (str(c.span) if c.span else None)
    return f"command [{label}] {print_expr(c.guard)} -> ... of module {module}" + (f" ({where})" if where else "")


def _merge_targets(codes: np.ndarray, probs: np.ndarray) -> np.ndarray:
    """``probs`` (updates x states) with the updates of a state that reach one target merged into
    the first of them (the others get 0, which drops them): one transition per target.

    >>> _merge_targets(np.array([[5, 1], [7, 1], [5, 2]]), np.array([[.2, .5], [.3, .25], [.5, .25]])).tolist()
    [[0.7, 0.75], [0.3, 0.0], [0.0, 0.25]]
    """
    m, k = codes.shape
    if m == 1:
        return probs
    if m <= 8:  # a few updates: pairwise comparisons beat a sort
        merged = probs.copy()
        for i in range(1, m):
            for j in range(i):
                same = (codes[i] == codes[j]) & (merged[j] > 0)
                if same.any():
                    merged[j] += np.where(same, merged[i], 0.0)
                    merged[i] = np.where(same, 0.0, merged[i])
        return merged
    order = np.argsort(codes, axis=0, kind="stable")  # stable: a run starts at its first update
    sorted_codes = np.take_along_axis(codes, order, 0)
    starts = np.ones((m, k), dtype=bool)
    starts[1:] = sorted_codes[1:] != sorted_codes[:-1]
    run = np.cumsum(starts, axis=0) - 1 + np.arange(k) * m
    totals = np.bincount(run.ravel(), weights=np.take_along_axis(probs, order, 0).ravel(), minlength=m * k)
    merged = np.empty_like(probs)
    np.put_along_axis(merged, order, np.where(starts, totals[run], 0.0), 0)
    return merged


class StateCodes:
    """States packed into integer codes, each variable in just the bits its range needs (the first
    variable most significant), so that sorting codes sorts states lexicographically (PRISM's
    order) and the size of a code follows the variables' bits, not the product of their ranges.
    Up to 63 bits a code is one int64; beyond, several words viewed as one big-endian byte string
    (numpy's ``V`` dtype, which ``np.unique``, ``searchsorted`` and ``isin`` order bytewise).

    >>> codes = StateCodes(np.array([0, 0]), np.array([1, 2]))
    >>> codes.encode(np.array([[1, 0], [0, 2]])).tolist(), codes.decode(np.array([4, 2])).tolist()
    ([4, 2], [[1, 0], [0, 2]])
    >>> wide = StateCodes(np.zeros(3, np.int64), np.array([2**40, 2**40, 1]))
    >>> S = np.array([[2**40, 5, 1], [3, 2**40, 0]])
    >>> wide.words, wide.decode(wide.encode(S)).tolist() == S.tolist()
    (2, True)
    """

    def __init__(self, lows: np.ndarray, highs: np.ndarray):
        self.lows = lows
        bits = [int(span).bit_length() for span in highs - lows]
        word, used, self.word_of, self.shift = 0, 0, [], []
        for b in bits:
            if used + b > WORD_BITS:
                word, used = word + 1, 0
            self.word_of.append(word)
            self.shift.append(used)
            used += b
        self.words = word + 1
        # within a word the first variable is the most significant: shift from the word's top
        tops = [sum(b for b, w in zip(bits, self.word_of) if w == word) for word in range(self.words)]
        self.shift = np.array([tops[w] - s - b for w, s, b in zip(self.word_of, self.shift, bits)], dtype=np.int64)
        self.word_of = np.array(self.word_of, dtype=np.int64)
        self.mask = np.array([(1 << b) - 1 for b in bits], dtype=np.int64)
        self.columns = [np.flatnonzero(self.word_of == w) for w in range(self.words)]

    def encode(self, S: np.ndarray) -> np.ndarray:
        if not S.shape[1]:
            return np.zeros(len(S), np.int64)
        fields = (S - self.lows) << self.shift
        words = np.stack([fields[:, cols].sum(axis=1) for cols in self.columns], axis=1)
        if self.words == 1:
            return words[:, 0]
        return np.ascontiguousarray(words.astype(">i8")).view(f"V{8 * self.words}").ravel()

    def decode(self, codes: np.ndarray) -> np.ndarray:
        if self.words == 1:
            words = np.asarray(codes, dtype=np.int64)[:, None]
        else:
            words = np.ascontiguousarray(codes).view(">i8").reshape(len(codes), self.words).astype(np.int64)
        return ((words[:, self.word_of] >> self.shift) & self.mask) + self.lows


@dataclass
class _Batch:
    """Choices and transitions generated from one batch of source states (local indices)."""

    src: list[np.ndarray] = field(default_factory=list)
    action: list[np.ndarray] = field(default_factory=list)
    joint: list[np.ndarray] = field(default_factory=list)
    player: list[np.ndarray] = field(default_factory=list)
    t_choice: list[np.ndarray] = field(default_factory=list)
    t_code: list[np.ndarray] = field(default_factory=list)
    t_prob: list[np.ndarray] = field(default_factory=list)
    n_choices: int = 0
    #: csg: some joint move was dropped where a chosen action had no command (PRISM-games' rule)
    dropped_moves: bool = False


class _Explorer:
    def __init__(self, game: Game, constants: dict[str, Scalar], compiler_type: type[ExprCompiler] = ExprCompiler):
        self.game = game
        self.constants = constants
        variables = game.all_variables()
        self.names = tuple(v.name for v in variables)
        columns = {n: i for i, n in enumerate(self.names)}
        undefined = frozenset(c.name for c in game.constants) - set(constants)
        booleans = frozenset(v.name for v in variables if isinstance(v.type, BoolType))
        self.compiler = compiler_type(columns, constants, {f.name: f.expr for f in game.formulas},
                                     {lab.name: lab.expr for lab in game.labels}, undefined=undefined,
                                     booleans=booleans)
        lows, highs = [], []
        for v in variables:
            if isinstance(v.type, BoolType):
                lo, hi = 0, 1
            else:
                lo, hi = int(self.compiler.evaluate(v.type.lo)), int(self.compiler.evaluate(v.type.hi))
                if hi < lo:
                    raise SpecError(Diagnostic(f"variable `{v.name}` has an empty range [{lo}..{hi}]", v.span))
            lows.append(lo)
            highs.append(hi)
        self.lows = np.array(lows, dtype=np.int64)
        self.highs = np.array(highs, dtype=np.int64)
        self.codes = StateCodes(self.lows, self.highs)
        self.players = tuple(p.name for p in game.players)
        self._prepare_commands()

    # --- encoding ---

    def encode(self, S: np.ndarray) -> np.ndarray:
        return self.codes.encode(S)

    def decode(self, codes: np.ndarray) -> np.ndarray:
        return self.codes.decode(codes)

    # --- commands ---

    def _prepare_commands(self) -> None:
        g, comp = self.game, self.compiler
        self.commands: list[tuple[str, Command]] = []
        self.guards: list[Compiled] = []
        self.updates: list[list[tuple[Compiled, list[tuple[int, Compiled]]]]] = []
        self.cmd_module: list[int] = []
        self.writes: list[set[int]] = []
        #: (command, update, column) -> columns whose successor values the assignment reads
        self.primed_deps: dict[tuple[int, int, int], set[int]] = {}
        columns = {n: i for i, n in enumerate(self.names)}
        for mi, m in enumerate(g.modules):
            for c in m.commands:
                self.commands.append((m.name, c))
                self.cmd_module.append(mi)
                self.guards.append(comp.compile(c.guard))
                ups, written = [], set()
                for u in c.updates:
                    assigns, seen = [], set()
                    for a in u.assignments:
                        if a.variable not in columns:
                            raise SpecError(Diagnostic(f"{_command_name(m.name, c)} assigns unknown variable `{a.variable}`", c.span))
                        if a.variable in seen:
                            raise SpecError(Diagnostic(f"{_command_name(m.name, c)} assigns `{a.variable}` twice in one update", c.span))
                        seen.add(a.variable)
                        assigns.append((columns[a.variable], comp.compile(a.value)))
                    written |= {col for col, _ in assigns}
                    for a in u.assignments:
                        primed = {columns[n.name] for n in a.value.walk() if isinstance(n, Primed)}
                        if primed:
                            self.primed_deps[(len(self.commands) - 1, len(ups), columns[a.variable])] = primed
                    ups.append((comp.compile(u.probability), assigns))
                self.updates.append(ups)
                self.writes.append(written)
        self.action_names = g.actions()
        if g.model_type == "csg":
            self._prepare_csg()
            return
        self.unlabelled = [ci for ci, (_, c) in enumerate(self.commands) if not c.actions]
        # action -> module -> its commands with that action (one pass: models derived by to-mdp
        # have thousands of actions and commands)
        by_action: dict[str, dict[int, list[int]]] = {a: {} for a in self.action_names}
        for ci, (_, c) in enumerate(self.commands):
            if len(c.actions) > 1:
                raise SpecError(Diagnostic(f"{_command_name(*self.commands[ci])} has a joint action label, "
                                           f"which only a csg may have", c.span))
            if c.actions:
                by_action[c.actions[0]].setdefault(self.cmd_module[ci], []).append(ci)
        self.sync: list[list[list[int]]] = [list(by_action[a].values()) for a in self.action_names]
        player_index = {p.name: i for i, p in enumerate(g.players)}
        self.action_player = np.array(
            [player_index[p.name] if (p := g.player_of_action(a)) else -1 for a in self.action_names], dtype=np.int64)
        module_player = {mod: i for i, p in enumerate(g.players) for mod in p.modules}
        self.cmd_player = [module_player.get(self.commands[ci][0], -1) for ci in range(len(self.commands))]

    def _prepare_csg(self) -> None:
        """PRISM-games' reading of a csg (``simulator/Updater.java``): a command of a player's
        module is labelled, its first action the player's own; any other labels (``[a1,b2]``) and
        the labels of modules no player owns must be players' actions; only those modules may
        have unlabelled commands (independent moves, taking part in every joint move)."""
        g = self.game
        owned = csg_players(g).modules  # raises for an unlabelled command of a player's module
        module_index = {m.name: mi for mi, m in enumerate(g.modules)}
        player_actions, owners = [], {}
        self.module_player = [-1] * len(g.modules)
        for pi, p in enumerate(g.players):
            acts: dict[str, None] = dict.fromkeys(p.actions)
            for name in owned[p.name]:
                self.module_player[module_index[name]] = pi
                for c in g.modules[module_index[name]].commands:
                    acts.setdefault(c.actions[0], None)
            for a in acts:
                if a in owners:
                    raise SpecError(Diagnostic(f"action `{a}` belongs to players {g.players[owners[a]].name} and "
                                               f"{p.name}; in a csg the players' actions must be distinct", p.span))
                owners[a] = pi
            player_actions.append(tuple(acts))
        self.player_actions = tuple(player_actions)
        for ci, (m, c) in enumerate(self.commands):
            mp = self.module_player[self.cmd_module[ci]]
            for a in c.actions:
                if a not in owners:
                    raise SpecError(Diagnostic(f"{_command_name(m, c)} uses action `{a}`, which no player has",
                                               c.span, hint="list the action or its module in a player"))
            if mp >= 0 and owners[c.actions[0]] != mp:
                raise SpecError(Diagnostic(
                    f"{_command_name(m, c)} is in a module of player {g.players[mp].name} but its first action "
                    f"belongs to player {g.players[owners[c.actions[0]]].name}", c.span,
                    hint="in a csg the first label of a player's command is that player's own action"))
            per_player = [owners[a] for a in c.actions]
            if len(set(per_player)) != len(per_player):
                raise SpecError(Diagnostic(f"{_command_name(m, c)} names two actions of one player", c.span))
        # player -> action -> the player's commands with that first label: what makes a move available
        self.movers = [[[ci for ci, (m, c) in enumerate(self.commands)
                         if self.module_player[self.cmd_module[ci]] == pi and c.actions[0] == a] for a in acts]
                       for pi, acts in enumerate(self.player_actions)]
        self.module_cmds = [[ci for ci in range(len(self.commands)) if self.cmd_module[ci] == mi]
                            for mi in range(len(g.modules))]
        # each command's first action (its index among all players' actions), -1 for index -1 (none fired)
        action_ids = {a: i for i, a in enumerate(a for acts in self.player_actions for a in acts)}
        self.action_ids = action_ids
        self.first_action = np.array([action_ids[c.actions[0]] if c.actions else -1 for _, c in self.commands] + [-1],
                                     dtype=np.int64)
        self._joint_plans: dict[tuple[int, ...], list[list[tuple[int, tuple[int, ...]]]]] = {}

    def _joint_plan(self, combo: tuple[int, ...]) -> list[list[tuple[int, tuple[int, ...]]]]:
        """For one joint move: per module, each command whose labels the move contains, with the
        commands that override it when enabled (PRISM-games: a labelled command overrides an
        unlabelled one, and one with more labels overrides one with the same first action)."""
        if combo not in self._joint_plans:
            chosen = {self.player_actions[pi][a] for pi, a in enumerate(combo) if a >= 0}
            plan = []
            for cmds in self.module_cmds:
                cands = [ci for ci in cmds if set(self.commands[ci][1].actions) <= chosen]
                acts = {ci: self.commands[ci][1].actions for ci in cands}
                plan.append([(ci, tuple(d for d in cands if d != ci and acts[d] and (
                    not acts[ci] or (acts[d][0] == acts[ci][0] and len(acts[d]) > len(acts[ci])))))
                    for ci in cands])
            self._joint_plans[combo] = plan
        return self._joint_plans[combo]

    # --- exploration ---

    def initial_codes(self) -> np.ndarray:
        g = self.game
        if g.init is not None:
            rows = self._enumerate_init(g.init)
            if not len(rows):
                raise SpecError(Diagnostic("no state satisfies the init predicate"))
            return self.encode(rows)
        row = []
        for v, lo in zip(g.all_variables(), self.lows):
            if v.init is None:
                row.append(int(lo))
            else:
                row.append(int(self.compiler.evaluate(v.init)))
        S = np.array([row], dtype=np.int64)
        self._check_range(S, "the initial state", None)
        return self.encode(S)

    def _enumerate_init(self, init: Expr) -> np.ndarray:
        """All states satisfying ``init``, built one variable at a time: each conjunct of ``init``
        filters the partial states as soon as the variables it reads are assigned."""
        pending = [(c, self._reads(c)) for c in _conjuncts(init)]
        rows = np.zeros((1, 0), dtype=np.int64)
        for i, name in enumerate(self.names):
            values = np.arange(self.lows[i], self.highs[i] + 1, dtype=np.int64)
            rows = np.hstack([np.repeat(rows, len(values), axis=0), np.tile(values, len(rows))[:, None]])
            if len(rows) > MAX_INIT_ENUMERATION:
                raise Unsupported(f"the init predicate admits more than {MAX_INIT_ENUMERATION} partial states "
                                  f"(after {i + 1} of {len(self.names)} variables); constrain it further or give "
                                  f"variables initial values")
            assigned = set(self.names[:i + 1])
            ready = [c for c, reads in pending if reads <= assigned]
            pending = [(c, reads) for c, reads in pending if not reads <= assigned]
            for c in ready:
                keep = np.broadcast_to(np.asarray(self.compiler.compile(c)(rows), dtype=bool), (len(rows),))
                rows = rows[keep]
        return rows

    def _reads(self, e: Expr) -> set[str]:
        """Variables ``e`` reads, through formulas and labels."""
        out: set[str] = set()
        for node in e.walk():
            if isinstance(node, Ref):
                if node.name in self.compiler.columns:
                    out.add(node.name)
                elif node.name in self.compiler.formulas:
                    out |= self._reads(self.compiler.formulas[node.name])
            elif isinstance(node, LabelRef) and node.name in self.compiler.labels:
                out |= self._reads(self.compiler.labels[node.name])
        return out

    def run(self, depth: int | None = None) -> ExploredGame:
        visited = np.unique(self.initial_codes())
        initial = visited
        frontier = visited
        batches: list[tuple[np.ndarray, _Batch]] = []
        rounds = 0
        while len(frontier):
            if depth is not None and rounds == depth:
                batches += self._horizon(frontier)
                return self._assemble(visited, initial, batches, frontier)
            rounds += 1
            found = []
            for start in range(0, len(frontier), BATCH):
                codes = frontier[start:start + BATCH]
                batch = self.successors(self.decode(codes))
                batches.append((codes, batch))
                if batch.t_code:
                    found.append(np.unique(np.concatenate(batch.t_code)))
            if not found:
                break
            new = np.unique(np.concatenate(found))
            new = new[~np.isin(new, visited, assume_unique=True)]
            visited = np.union1d(visited, new)
            frontier = new
            report("exploring", states=len(visited), frontier=len(frontier), depth=rounds)
        return self._assemble(visited, initial, batches)

    def _horizon(self, frontier: np.ndarray) -> list[tuple[np.ndarray, _Batch]]:
        """Self-loops for the unexpanded states at the depth bound."""
        out = []
        for start in range(0, len(frontier), BATCH):
            codes = frontier[start:start + BATCH]
            batch = _Batch()
            self._emit(batch, np.arange(len(codes)), DEADLOCK_ACTION, -1, None, codes[None, :], np.ones((1, len(codes))))
            out.append((codes, batch))
        return out

    def _assemble(self, codes: np.ndarray, initial: np.ndarray, batches,
                  horizon_codes: np.ndarray | None = None) -> ExploredGame:
        n_players = len(self.players)
        batches[:] = [(c, b) for c, b in batches if b.n_choices]  # in place: the caller holds the list
        _return_freed_memory()  # the search's hash tables, before the arrays are built
        state_index = index_dtype(len(codes))
        # pass 1, per choice: its state, labels and transition count (emission order)
        src, action, joint, player, counts = [], [], [], [], []
        for batch_codes, b in batches:
            idx = np.searchsorted(codes, batch_codes).astype(state_index)
            src.append(idx[np.concatenate(b.src)])
            action.append(np.concatenate(b.action))
            if self.game.model_type == "csg":
                joint.append(np.concatenate(b.joint))
            player.append(np.concatenate(b.player))
            counts.append(np.bincount(np.concatenate(b.t_choice), minlength=b.n_choices).astype(np.int32))
            b.src, b.action, b.joint, b.player = [], [], [], []  # copied: freed now
        src_a = np.concatenate(src)
        del src
        n_choices = len(src_a)
        order = np.argsort(src_a, kind="stable").astype(index_dtype(n_choices))
        lengths = np.concatenate(counts)
        del counts
        trans_index = index_dtype(int(lengths.sum(dtype=np.int64)))
        trans_offsets = np.zeros(n_choices + 1, trans_index)
        np.cumsum(lengths[order], out=trans_offsets[1:])
        # where each choice's transitions start in the final (state-sorted) order
        start = np.empty(n_choices, trans_index)
        start[order] = trans_offsets[:-1]
        # pass 2, per transition: scattered straight into place, each batch freed after its turn,
        # so the batches and the finished arrays are never both whole
        tt_u = np.empty(trans_offsets[-1], state_index)
        probs = np.empty(trans_offsets[-1])
        base = 0
        while batches:
            _, b = batches.pop(0)
            local = np.concatenate(b.t_choice)
            first = np.concatenate([[0], np.cumsum(lengths[base:base + b.n_choices])])
            dest = start[base + local] + (np.arange(len(local)) - first[local])
            tt_u[dest] = np.searchsorted(codes, np.concatenate(b.t_code))
            probs[dest] = np.concatenate(b.t_prob)
            base += b.n_choices
            del b, local, dest
        del start, lengths
        # trans_offsets, targets and probs are what `matrix` shares: no copy of them
        choice_offsets = np.searchsorted(src_a[order], np.arange(len(codes) + 1))
        small = np.int16 if max(len(self.action_names), len(self.players), n_players) < 2**15 else np.int32
        choice_action = np.concatenate(action)[order].astype(small)
        if joint:
            choice_joint = np.concatenate(joint)[order].astype(np.int16 if max(
                (len(a) for a in getattr(self, "player_actions", ())), default=0) < 2**15 else np.int32)
        else:  # not a csg: no joint actions, a read-only view of zeros costs nothing
            choice_joint = np.broadcast_to(np.zeros(1, np.int16), (n_choices, n_players))
        choice_player = np.concatenate(player)[order]
        choice_player = (choice_player.astype(small) if self.game.model_type == "smg"
                         else np.broadcast_to(np.full(1, -1, np.int16), (n_choices,)))
        states = self.decode(codes).astype(narrowest(self.lows, self.highs))
        # no command fires (in a csg: every player idle and no independent module moves): the
        # self-loop PRISM adds to fix a deadlock
        deadlock = np.zeros(len(codes), dtype=bool)
        deadlock[np.unique(src_a[order][choice_action == DEADLOCK_ACTION])] = True
        state_player = self._owners(choice_offsets, choice_player, states) if self.game.model_type == "smg" \
            else np.broadcast_to(np.full(1, -1, np.int16), (len(codes),))
        init_idx = np.searchsorted(codes, initial)
        compiler = self._property_compiler(init_idx, deadlock, len(codes))
        return ExploredGame(
            game=self.game, constants=self.constants, variables=self.names, lows=self.lows, highs=self.highs,
            states=states, initial=init_idx, choice_offsets=choice_offsets, trans_offsets=trans_offsets,
            targets=tt_u, probs=probs, action_names=self.action_names, choice_action=choice_action,
            players=self.players, player_actions=getattr(self, "player_actions", ()),
            choice_joint=choice_joint, choice_player=choice_player, state_player=state_player,
            deadlock=deadlock, compiler=compiler,
            horizon=np.isin(codes, horizon_codes) if horizon_codes is not None else np.zeros(len(codes), bool))

    def _property_compiler(self, init_idx: np.ndarray, deadlock: np.ndarray, n: int) -> ExprCompiler:
        init_mask = np.zeros(n, dtype=bool)
        init_mask[init_idx] = True
        builtin = {"init": init_mask, "deadlock": deadlock}

        def extra(e: Expr):
            if isinstance(e, LabelRef) and e.name in builtin:
                vec = builtin[e.name]
                return lambda S: vec
            return None
        c = self.compiler
        return ExprCompiler(c.columns, c.constants, c.formulas, c.labels, extra, c.undefined, c.booleans)

    def _owners(self, choice_offsets: np.ndarray, choice_player: np.ndarray, states: np.ndarray) -> np.ndarray:
        n = len(choice_offsets) - 1
        cs = np.repeat(np.arange(n), np.diff(choice_offsets))
        owned = choice_player >= 0
        hi = np.full(n, -1, np.int64)
        lo = np.full(n, np.iinfo(np.int64).max, np.int64)
        np.maximum.at(hi, cs[owned], choice_player[owned])
        np.minimum.at(lo, cs[owned], choice_player[owned])
        clash = (hi >= 0) & (lo != hi)
        if clash.any():
            s = int(np.flatnonzero(clash)[0])
            raise SpecError(Diagnostic(
                f"state {_describe(self.game, self.names, states[s])} has choices of players "
                f"{self.players[lo[s]]} and {self.players[hi[s]]}; in an smg one player must own each state",
                hint="make the guards of different players' commands exclusive, or use a csg"))
        unowned_many = (hi < 0) & (np.diff(choice_offsets) > 1)
        if unowned_many.any():
            s = int(np.flatnonzero(unowned_many)[0])
            raise SpecError(Diagnostic(
                f"state {_describe(self.game, self.names, states[s])} has several choices that no player owns",
                hint="assign the modules/actions of these commands to a player"))
        return hi

    # --- successors of one batch ---

    def successors(self, S: np.ndarray) -> _Batch:
        batch = _Batch()
        guard_values = [np.broadcast_to(np.asarray(g(S), dtype=bool), (len(S),)) for g in self.guards]
        if self.game.model_type == "csg":
            self._csg_choices(S, guard_values, batch)
            if batch.dropped_moves:
                self._check_full_product(S, batch)
        else:
            self._product_choices(S, guard_values, batch)
        has = np.zeros(len(S), dtype=bool)
        for src in batch.src:
            has[src] = True
        stuck = np.flatnonzero(~has)
        if len(stuck):
            # PRISM's default: a deadlock state gets a self-loop
            k = len(stuck)
            self._emit(batch, stuck, DEADLOCK_ACTION, -1, None, self.encode(S[stuck])[None, :], np.ones((1, k)))
        return batch

    def _product_choices(self, S: np.ndarray, guard_values, batch: _Batch) -> None:
        everyone = np.arange(len(S))
        for ci in self.unlabelled:
            idx = everyone[guard_values[ci]]
            if len(idx):
                self._expand(S, idx, (ci,), UNLABELLED, self.cmd_player[ci], None, batch)
        for ai, modules in enumerate(self.sync):
            groups: list[tuple[np.ndarray, tuple[int, ...]]] = [(everyone, ())]
            for cmds in modules:
                groups = [(idx[guard_values[ci][idx]], chosen + (ci,)) for idx, chosen in groups for ci in cmds]
                groups = [(idx, chosen) for idx, chosen in groups if len(idx)]
            for idx, chosen in groups:
                self._expand(S, idx, chosen, ai, int(self.action_player[ai]), None, batch)

    def _csg_choices(self, S: np.ndarray, guard_values, batch: _Batch) -> None:
        """One choice per joint move (one available action, or idle when none is, per player) in
        which some command fires; in each module at most one command fires (PRISM-games' rule)."""
        n = len(S)
        moves = []
        for per_action in self.movers:
            en = np.zeros((n, len(per_action)), dtype=bool)
            for ai, cmds in enumerate(per_action):
                for ci in cmds:
                    en[:, ai] |= guard_values[ci]
            moves.append(en)
        # Joint moves, each over all states where it is available: either every combination of
        # one action (or idle) per player, or — when that product is far larger than the moves
        # the states really have (user-centric: 7 players) — per group of states with the same
        # available actions, only their products. Whichever makes fewer numpy passes.
        everything = int(np.prod([len(a) + 1 for a in self.player_actions]))
        if everything > DIRECT_JOINT_MOVES:
            available = np.concatenate(moves, axis=1)
            signatures, group = np.unique(available, axis=0, return_inverse=True)
            starts = np.cumsum([0] + [len(a) for a in self.player_actions])
            options = [[np.flatnonzero(sig[lo:hi]).tolist() or [-1] for lo, hi in zip(starts[:-1], starts[1:])]
                       for sig in signatures]
            grouped = sum(int(np.prod([len(o) for o in opts])) for opts in options)
        if everything <= DIRECT_JOINT_MOVES or everything <= grouped:
            idle = [~en.any(axis=1) for en in moves]
            for combo in itertools.product(*[range(-1, len(a)) for a in self.player_actions]):
                valid = np.ones(n, dtype=bool)
                for pi, a in enumerate(combo):
                    valid &= moves[pi][:, a] if a >= 0 else idle[pi]
                if valid.any():
                    self._joint_choices(S, np.flatnonzero(valid), combo, guard_values, batch)
            return
        order = np.argsort(group.ravel(), kind="stable")
        bounds = np.searchsorted(group.ravel()[order], np.arange(len(signatures) + 1))
        for gi, opts in enumerate(options):
            members = order[bounds[gi]:bounds[gi + 1]]
            for combo in itertools.product(*opts):
                self._joint_choices(S, members, combo, guard_values, batch)

    def _joint_choices(self, S: np.ndarray, idx: np.ndarray, combo: tuple[int, ...], guard_values,
                       batch: _Batch) -> None:
        """The choices of joint move ``combo`` in states ``S[idx]``, where it is available."""
        picks = [self._fired(S, idx, cands, guard_values, combo) for cands in self._joint_plan(combo)]
        covered = self._covered(idx, combo, picks)
        if not covered.all():
            # PRISM-games drops a joint move in which some chosen action no command of its player
            # carries out (with a warning), and then insists the rest be a full product
            batch.dropped_moves = True
            keep = np.flatnonzero(covered)
            if not len(keep):
                return
            idx, picks = idx[keep], [pick[keep] for pick in picks]
        joint = np.array(combo, dtype=np.int64)
        # states of this joint move split by which command fires in each module
        rows = np.stack(picks, axis=1)
        if (rows == rows[0]).all():
            fired_sets, which = rows[:1], np.zeros(len(idx), np.int64)
        else:
            fired_sets, which = np.unique(rows, axis=0, return_inverse=True)
            which = which.ravel()
        for wi, row in enumerate(fired_sets):
            fired = tuple(int(c) for c in row if c >= 0)
            if fired:  # nothing fires: no choice (a deadlock when no other move exists)
                self._expand(S, idx if len(fired_sets) == 1 else idx[which == wi], fired, UNLABELLED, -1, joint,
                             batch)

    def _fired(self, S, idx, cands, guard_values, combo) -> np.ndarray:
        """The command of one module that fires for ``combo`` in each state of ``idx`` (-1: none)."""
        pick = np.full(len(idx), -1, np.int64)
        for ci, overriders in cands:
            on = guard_values[ci][idx].copy()
            for d in overriders:
                on &= ~guard_values[d][idx]
            clash = on & (pick >= 0)
            if clash.any():
                other = int(pick[clash][0])
                raise SpecError(Diagnostic(
                    f"in state {_describe(self.game, self.names, S[idx[clash][0]])} both "
                    f"{_command_name(*self.commands[other])} and {_command_name(*self.commands[ci])} "
                    f"fire for joint action [{self._move_text(combo)}]; a module has one command per joint action",
                    self.commands[ci][1].span, hint="make their guards exclusive, or give one more labels"))
            pick[on] = ci
        return pick

    def _covered(self, idx, combo, picks) -> np.ndarray:
        """Where every chosen action is carried out by a command of its player that fires."""
        covered = np.ones(len(idx), dtype=bool)
        for pi, a in enumerate(combo):
            if a < 0:
                continue
            action = self.action_ids[self.player_actions[pi][a]]
            mine = np.zeros(len(idx), dtype=bool)
            for mi, pick in enumerate(picks):
                if self.module_player[mi] == pi:
                    mine |= self.first_action[pick] == action
            covered &= mine
        return covered

    def _check_full_product(self, S: np.ndarray, batch: _Batch) -> None:
        """After dropped joint moves, PRISM-games requires every state's joint moves to be all
        combinations of the actions they use ("Missing specification for action product")."""
        src, joint = np.concatenate(batch.src), np.concatenate(batch.joint)
        n = len(S)
        choices = np.bincount(src, minlength=n)
        product = np.ones(n, dtype=np.int64)
        width = max((len(a) for a in self.player_actions), default=0) + 2
        for pi in range(joint.shape[1]):
            pairs = np.unique(src * width + joint[:, pi] + 1)
            product *= np.bincount(pairs // width, minlength=n)
        bad = np.flatnonzero((choices > 0) & (product != choices))
        if len(bad):
            s = int(bad[0])
            moves = sorted({tuple(row) for row in joint[src == s].tolist()})
            shown = ", ".join("[" + self._move_text(m) + "]" for m in moves)
            raise SpecError(Diagnostic(
                f"in state {_describe(self.game, self.names, S[s])} the joint moves ({shown}) are not every "
                f"combination of the actions they use: some chosen action is carried out by no command of its "
                f"player (PRISM-games: missing specification for action product)",
                hint="add commands for the joint moves the players' joint labels leave out"))

    def _move_text(self, combo: tuple[int, ...]) -> str:
        return ",".join(self.player_actions[pi][a] for pi, a in enumerate(combo) if a >= 0)

    def _expand(self, S: np.ndarray, idx: np.ndarray, cmds: tuple[int, ...], action: int, player: int,
                joint: np.ndarray | None, batch: _Batch) -> None:
        """Choices for states ``S[idx]`` firing ``cmds`` together: the product of their updates."""
        for i, a in enumerate(cmds):
            for b in cmds[i + 1:]:
                both = self.writes[a] & self.writes[b]
                if both:
                    var = self.names[min(both)]
                    raise SpecError(Diagnostic(
                        f"{_command_name(*self.commands[a])} and {_command_name(*self.commands[b])} both write "
                        f"`{var}` when they synchronise (e.g. in state {_describe(self.game, self.names, S[idx[0]])})",
                        self.commands[b][1].span))
        X = S[idx]
        k = len(idx)
        per_cmd = []
        for ci in cmds:
            options = []
            total = np.zeros(k)
            for ui, (prob, assigns) in enumerate(self.updates[ci]):
                p = np.broadcast_to(np.asarray(prob(X), dtype=float), (k,))
                if (p < 0).any() or not np.isfinite(p).all():
                    j = int(np.flatnonzero((p < 0) | ~np.isfinite(p))[0])
                    raise SpecError(Diagnostic(
                        f"{_command_name(*self.commands[ci])} has probability {p[j]} in state "
                        f"{_describe(self.game, self.names, X[j])}", self.commands[ci][1].span))
                total = total + p
                options.append((p, [(col, f, deps) if (deps := self.primed_deps.get((ci, ui, col))) else
                                    (col, np.broadcast_to(np.asarray(f(X)), (k,)), None) for col, f in assigns]))
            bad = np.abs(total - 1.0) > PROB_TOLERANCE
            if bad.any():
                j = int(np.flatnonzero(bad)[0])
                raise SpecError(Diagnostic(
                    f"the probabilities of {_command_name(*self.commands[ci])} sum to {total[j]:g}, not 1, in state "
                    f"{_describe(self.game, self.names, X[j])}", self.commands[ci][1].span))
            per_cmd.append(options)
        # every combination of one update per command at once: rows combination-major
        # (itertools.product's order: the last command varies fastest)
        sizes = [len(options) for options in per_cmd]
        m = int(np.prod(sizes))
        rows = np.arange(m * k).reshape(m, k)
        XX = np.tile(X, (m, 1)) if m > 1 else X
        Y, p = XX.copy(), np.ones(m * k)
        deferred = []
        stride = m
        for options, ci in zip(per_cmd, cmds):
            stride //= len(options)
            which = (np.arange(m) // stride) % len(options)
            for o, (q, assigns) in enumerate(options):
                combos = np.flatnonzero(which == o)
                at = rows[combos].ravel() if m > 1 else slice(None)  # (a slice is cheaper)
                p[at] *= np.tile(q, len(combos)) if m > 1 else q
                for col, value, deps in assigns:
                    if deps:
                        deferred.append((col, value, deps, ci, at))
                    else:
                        column = self._as_column(value, col, ci, X)
                        Y[at, col] = np.tile(column, len(combos)) if m > 1 else column
        if deferred:
            self._assign_primed(XX, Y, deferred)
        self._check_range(Y, None, cmds, XX)
        codes, probs = self.encode(Y).reshape(m, k), p.reshape(m, k)
        self._emit(batch, idx, action, player, joint, codes, _merge_targets(codes, probs))

    def _assign_primed(self, X: np.ndarray, Y: np.ndarray, deferred: list) -> None:
        """Assignments reading successor values (``x'``), each once the values it reads are final
        (PRISM-games' order: an assignment waits for those of the variables it primes; here over
        all update combinations together, so a cycle in their union is reported)."""
        while deferred:
            waiting = {col for col, *_ in deferred}
            ready = [d for d in deferred if not d[2] & waiting]
            if not ready:
                names = ", ".join(sorted(self.names[c] for c in waiting))
                raise SpecError(Diagnostic(f"cyclic updates: the values of {names} read each other's successor "
                                           f"values", self.commands[deferred[0][3]][1].span))
            for col, f, _, ci, at in ready:
                XY = np.hstack([X[at], Y[at]])
                Y[at, col] = self._as_column(np.broadcast_to(np.asarray(f(XY)), (len(XY),)), col, ci, X[at])
            done = {col for col, *_ in ready}
            deferred = [d for d in deferred if d[0] not in done]

    def _as_column(self, value: np.ndarray, col: int, ci: int, X: np.ndarray) -> np.ndarray:
        if value.dtype.kind == "f":
            frac = value != np.floor(value)
            if frac.any():
                j = int(np.flatnonzero(frac)[0])
                raise SpecError(Diagnostic(
                    f"{_command_name(*self.commands[ci])} assigns the non-integer {value[j]} to "
                    f"`{self.names[col]}` in state {_describe(self.game, self.names, X[j])}", self.commands[ci][1].span))
        return value.astype(np.int64)

    def _check_range(self, Y: np.ndarray, what: str | None, cmds, X: np.ndarray | None = None) -> None:
        out = (Y < self.lows) | (Y > self.highs)
        if not out.any():
            return
        j, col = (int(a[0]) for a in np.nonzero(out))
        name = self.names[col]
        rng = f"[{self.lows[col]}..{self.highs[col]}]"
        if what is not None:
            raise SpecError(Diagnostic(f"{what} gives `{name}` the value {Y[j, col]}, outside its range {rng}"))
        ci = next((c for c in cmds if col in self.writes[c]), cmds[0])
        raise SpecError(Diagnostic(
            f"{_command_name(*self.commands[ci])} sets `{name}` to {Y[j, col]}, outside its range {rng}, "
            f"in state {_describe(self.game, self.names, X[j])}", self.commands[ci][1].span,
            hint="guard the command so the update stays in range, or widen the range"))

    def _emit(self, batch: _Batch, idx: np.ndarray, action: int, player: int, joint: np.ndarray | None,
              codes: np.ndarray, probs: np.ndarray) -> None:
        """Record ``len(idx)`` choices, each with ``codes.shape[0]`` candidate transitions."""
        k = len(idx)
        batch.src.append(idx.astype(np.int32))  # within a batch of BATCH states
        batch.action.append(np.full(k, action, np.int32))
        batch.player.append(np.full(k, player, np.int32))
        if self.game.model_type == "csg":
            row = joint if joint is not None else np.full(len(self.players), -1, np.int64)
            batch.joint.append(np.broadcast_to(row, (k, len(row))))
        # choice-major, so each choice's transitions are contiguous
        codes, probs = codes.T, probs.T
        local = np.broadcast_to((np.arange(k, dtype=np.int32) + batch.n_choices)[:, None], codes.shape)
        keep = probs > 0
        batch.t_choice.append(local[keep])
        batch.t_code.append(codes[keep])
        batch.t_prob.append(probs[keep])
        batch.n_choices += k
