"""The explored game's arrays built from the explorer's batches of choices (a pass counting each
state's choices, one placing the choices and one the transitions, each batch freed after its
turn, so the batches and the finished arrays are never both whole)."""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.ir.expr import Expr, LabelRef
from scmgc.verify.compile import ExprCompiler
from scmgc.verify.explored import ExploredGame, index_dtype, narrowest
from scmgc.verify.semantics import DEADLOCK_ACTION, CommandTable
from scmgc.verify.unique import unique


@dataclass
class Batch:
    """Choices and transitions generated from one batch of source states (local indices).

    The choices come in runs, one per :meth:`emit`: the states of a run share its labels, so a
    run's labels are stored once (a choice's labels are made in :func:`assemble`, straight in
    their final order and type)."""

    #: per run: its source states
    src: list[np.ndarray] = field(default_factory=list)
    #: per run: its action, its player and (csg) its joint move
    labels: list[tuple[int, int, np.ndarray | None]] = field(default_factory=list)
    t_choice: list[np.ndarray] = field(default_factory=list)
    t_code: list[np.ndarray] = field(default_factory=list)
    t_prob: list[np.ndarray] = field(default_factory=list)
    n_choices: int = 0
    #: csg: some joint move was dropped where a chosen action had no command (PRISM-games' rule)
    dropped_moves: bool = False

    def joint_rows(self) -> np.ndarray:
        """Every choice's joint move (csg), in the order the choices were made."""
        rows = np.array([joint for _, _, joint in self.labels], dtype=np.int64)
        return np.repeat(rows, [len(s) for s in self.src], axis=0)


def assemble(table: CommandTable, codes: np.ndarray, initial: np.ndarray, batches: list[tuple[np.ndarray, Batch]],
             horizon_codes: np.ndarray | None = None) -> ExploredGame:
    """The explored game of the sorted state ``codes``, the ``initial`` codes and the choices of
    ``batches`` (``(source codes, Batch)``, emptied as they are copied); ``horizon_codes``: the
    states left unexpanded at a depth bound.

    Each state is expanded in one batch, so a choice's final place (its state's, the choices of
    one state in the order they were made) is found within its batch: a stable sort of the
    batch's local state indices, not of every choice of the game."""
    n_players = len(table.players)
    model_type = table.game.model_type
    batches[:] = [(c, b) for c, b in batches if b.n_choices]  # in place: the caller holds the list
    return_freed_memory()  # the search's hash tables, before the arrays are built
    n = len(codes)
    state_index = index_dtype(n)
    where = [np.searchsorted(codes, batch_codes).astype(state_index) for batch_codes, _ in batches]
    # pass 1: every state's number of choices
    per_state = np.zeros(n, np.int64)
    runs = []
    for idx, (_, b) in zip(where, batches):
        runs.append(np.array([len(s) for s in b.src], np.int64))
        b.src = [np.concatenate(b.src)]
        per_state[idx] = np.bincount(b.src[0], minlength=len(idx))
    choice_offsets = np.zeros(n + 1, np.int64)
    np.cumsum(per_state, out=choice_offsets[1:])
    del per_state
    n_choices = int(choice_offsets[-1])
    # pass 2, per choice: its final place, labels and transition count
    small = np.int16 if max(len(table.action_names), len(table.players), n_players) < 2**15 else np.int32
    joint_type = np.int16 if max((len(a) for a in table.player_actions), default=0) < 2**15 else np.int32
    choice_action = np.empty(n_choices, small)
    choice_joint = np.empty((n_choices, n_players), joint_type) if model_type == "csg" else \
        np.broadcast_to(np.zeros(1, np.int16), (n_choices, n_players))  # no joint actions: a view costs nothing
    choice_player = np.empty(n_choices, small) if model_type == "smg" else \
        np.broadcast_to(np.full(1, -1, np.int16), (n_choices,))
    lengths = np.empty(n_choices, np.int32)
    deadlock = np.zeros(n, dtype=bool)
    places = []
    for idx, sizes, (_, b) in zip(where, runs, batches):
        local = b.src.pop()
        place = _places(local, len(idx), choice_offsets[idx])
        places.append(place)
        action = np.array([a for a, _, _ in b.labels], small)
        choice_action[place] = np.repeat(action, sizes)
        if model_type == "csg":
            _scatter_rows(choice_joint, place, np.repeat(np.array([j for _, _, j in b.labels], joint_type), sizes, axis=0))
        if model_type == "smg":
            choice_player[place] = np.repeat(np.array([p for _, p, _ in b.labels], small), sizes)
        # no command fires (in a csg: every player idle and no independent module moves): the
        # self-loop PRISM adds to fix a deadlock
        stuck = np.repeat(action == DEADLOCK_ACTION, sizes)
        deadlock[idx[local[stuck]]] = True
        lengths[place] = np.bincount(np.concatenate(b.t_choice), minlength=b.n_choices)
        b.labels = []
        del local, stuck
    trans_index = index_dtype(int(lengths.sum(dtype=np.int64)))
    trans_offsets = np.zeros(n_choices + 1, trans_index)
    np.cumsum(lengths, out=trans_offsets[1:])
    del lengths
    # pass 3, per transition: scattered straight into place, each batch freed after its turn,
    # so the batches and the finished arrays are never both whole
    tt_u = np.empty(trans_offsets[-1], state_index)
    probs = np.empty(trans_offsets[-1])
    while batches:
        _, b = batches.pop(0)
        place = places.pop(0)
        local = np.concatenate(b.t_choice)
        first = np.zeros(b.n_choices + 1, np.int64)
        np.cumsum(np.bincount(local, minlength=b.n_choices), out=first[1:])
        dest = trans_offsets[place[local]] + (np.arange(len(local)) - first[local])
        tt_u[dest] = np.searchsorted(codes, np.concatenate(b.t_code))
        probs[dest] = np.concatenate(b.t_prob)
        del b, place, local, dest
    # trans_offsets, targets and probs are what `matrix` shares: no copy of them
    states = table.codes.decode(codes).astype(narrowest(table.lows, table.highs))
    state_player = _owners(table, choice_offsets, choice_player, states) if model_type == "smg" \
        else np.broadcast_to(np.full(1, -1, np.int16), (n,))
    init_idx = np.searchsorted(codes, initial)
    compiler = _property_compiler(table, init_idx, deadlock, n)
    return ExploredGame(
        game=table.game, constants=table.constants, variables=table.names, lows=table.lows, highs=table.highs,
        states=states, initial=init_idx, choice_offsets=choice_offsets, trans_offsets=trans_offsets,
        targets=tt_u, probs=probs, action_names=table.action_names, choice_action=choice_action,
        players=table.players, player_actions=table.player_actions,
        choice_joint=choice_joint, choice_player=choice_player, state_player=state_player,
        deadlock=deadlock, compiler=compiler,
        horizon=np.isin(codes, horizon_codes) if horizon_codes is not None else np.zeros(n, bool))


def _scatter_rows(out: np.ndarray, place: np.ndarray, rows: np.ndarray) -> None:
    """``out[place] = rows`` for C-contiguous 2-D arrays, each row moved as one item (numpy copies
    a fancy-indexed row element by element, 4x slower on the joint moves of 23 M choices).

    >>> out = np.zeros((3, 2), np.int16); _scatter_rows(out, np.array([2, 0]), np.array([[1, 2], [3, 4]], np.int16))
    >>> out.tolist()
    [[3, 4], [0, 0], [1, 2]]
    """
    if out.shape[1] == 0:
        return
    row = np.dtype(f"V{out.itemsize * out.shape[1]}")
    out.view(row)[:, 0][place] = np.ascontiguousarray(rows, out.dtype).view(row)[:, 0]


def _places(local: np.ndarray, n_local: int, offsets: np.ndarray) -> np.ndarray:
    """Where each choice of a batch goes in the game's choice order: its state's first choice
    (``offsets`` of the batch's states) plus how many choices of that state were made before it.

    >>> _places(np.array([1, 0, 1, 0]), 2, np.array([10, 4])).tolist()
    [4, 10, 5, 11]
    """
    # local indices are below BATCH: 16 bits, where numpy's stable sort is a radix sort
    order = np.argsort(local.astype(np.int16) if n_local <= 2**15 else local, kind="stable")
    counts = np.bincount(local, minlength=n_local)
    shift = offsets - (np.cumsum(counts) - counts)  # a state's final first place minus its first in the sort
    place = np.empty(len(local), offsets.dtype)
    place[order] = np.arange(len(local)) + shift[local[order]]
    return place


def _property_compiler(table: CommandTable, init_idx: np.ndarray, deadlock: np.ndarray, n: int) -> ExprCompiler:
    """The state compiler with the built-in labels `init` and `deadlock` of the explored states."""
    init_mask = np.zeros(n, dtype=bool)
    init_mask[init_idx] = True
    builtin = {"init": init_mask, "deadlock": deadlock}

    def extra(e: Expr):
        if isinstance(e, LabelRef) and e.name in builtin:
            vec = builtin[e.name]
            return lambda S: vec
        return None
    c = table.compiler
    return ExprCompiler(c.columns, c.constants, c.formulas, c.labels, extra, c.undefined, c.booleans,
                        memoize=True)  # the labels' vectors are fixed


def _owners(table: CommandTable, choice_offsets: np.ndarray, choice_player: np.ndarray, states: np.ndarray) -> np.ndarray:
    """smg: the player owning each state's choices (-1: none); two owners is an error."""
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
            f"state {table.describe(states[s])} has choices of players "
            f"{table.players[lo[s]]} and {table.players[hi[s]]}; in an smg one player must own each state",
            hint="make the guards of different players' commands exclusive, or use a csg"))
    unowned_many = (hi < 0) & (np.diff(choice_offsets) > 1)
    if unowned_many.any():
        s = int(np.flatnonzero(unowned_many)[0])
        raise SpecError(Diagnostic(
            f"state {table.describe(states[s])} has several choices that no player owns",
            hint="assign the modules/actions of these commands to a player"))
    return hi


def return_freed_memory() -> None:
    """Hand the exploration's freed hash tables and batches back to the operating system: glibc
    keeps freed heap memory for reuse, which left ~100 bytes per transition resident after a
    large exploration (docs/benchmarks.md, *Memory*). A no-op where there is no glibc."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass
