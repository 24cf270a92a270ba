"""The explored game's arrays built from the explorer's batches of choices (two passes, each
batch freed after its turn, so the batches and the finished arrays are never both whole)."""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field

import numpy as np

from scmgc.diagnostics import Diagnostic, SpecError
from scmgc.ir.expr import Expr, LabelRef
from scmgc.verify.compile import ExprCompiler
from scmgc.verify.explored import ExploredGame, index_dtype, narrowest
from scmgc.verify.semantics import DEADLOCK_ACTION, CommandTable


@dataclass
class Batch:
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


def assemble(table: CommandTable, codes: np.ndarray, initial: np.ndarray, batches: list[tuple[np.ndarray, Batch]],
             horizon_codes: np.ndarray | None = None) -> ExploredGame:
    """The explored game of the sorted state ``codes``, the ``initial`` codes and the choices of
    ``batches`` (``(source codes, Batch)``, emptied as they are copied); ``horizon_codes``: the
    states left unexpanded at a depth bound."""
    n_players = len(table.players)
    batches[:] = [(c, b) for c, b in batches if b.n_choices]  # in place: the caller holds the list
    return_freed_memory()  # the search's hash tables, before the arrays are built
    state_index = index_dtype(len(codes))
    # pass 1, per choice: its state, labels and transition count (emission order)
    src, action, joint, player, counts = [], [], [], [], []
    for batch_codes, b in batches:
        idx = np.searchsorted(codes, batch_codes).astype(state_index)
        src.append(idx[np.concatenate(b.src)])
        action.append(np.concatenate(b.action))
        if table.game.model_type == "csg":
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
    small = np.int16 if max(len(table.action_names), len(table.players), n_players) < 2**15 else np.int32
    choice_action = np.concatenate(action)[order].astype(small)
    if joint:
        choice_joint = np.concatenate(joint)[order].astype(np.int16 if max(
            (len(a) for a in table.player_actions), default=0) < 2**15 else np.int32)
    else:  # not a csg: no joint actions, a read-only view of zeros costs nothing
        choice_joint = np.broadcast_to(np.zeros(1, np.int16), (n_choices, n_players))
    choice_player = np.concatenate(player)[order]
    choice_player = (choice_player.astype(small) if table.game.model_type == "smg"
                     else np.broadcast_to(np.full(1, -1, np.int16), (n_choices,)))
    states = table.codes.decode(codes).astype(narrowest(table.lows, table.highs))
    # no command fires (in a csg: every player idle and no independent module moves): the
    # self-loop PRISM adds to fix a deadlock
    deadlock = np.zeros(len(codes), dtype=bool)
    deadlock[np.unique(src_a[order][choice_action == DEADLOCK_ACTION])] = True
    state_player = _owners(table, choice_offsets, choice_player, states) if table.game.model_type == "smg" \
        else np.broadcast_to(np.full(1, -1, np.int16), (len(codes),))
    init_idx = np.searchsorted(codes, initial)
    compiler = _property_compiler(table, init_idx, deadlock, len(codes))
    return ExploredGame(
        game=table.game, constants=table.constants, variables=table.names, lows=table.lows, highs=table.highs,
        states=states, initial=init_idx, choice_offsets=choice_offsets, trans_offsets=trans_offsets,
        targets=tt_u, probs=probs, action_names=table.action_names, choice_action=choice_action,
        players=table.players, player_actions=table.player_actions,
        choice_joint=choice_joint, choice_player=choice_player, state_player=state_player,
        deadlock=deadlock, compiler=compiler,
        horizon=np.isin(codes, horizon_codes) if horizon_codes is not None else np.zeros(len(codes), bool))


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
    return ExprCompiler(c.columns, c.constants, c.formulas, c.labels, extra, c.undefined, c.booleans)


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
