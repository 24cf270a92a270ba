"""Concurrent games: the per-state zero-sum matrix games of a coalition against the others.

In state ``s`` the choices are all joint actions; the coalition's joint action picks a row, the
others' a column, and the entry is the choice value. A state's value is the value of its matrix
game (mixed strategies). States are grouped by matrix shape and each group's games are solved
as one batch (:mod:`scmgc.verify.matrix_games`: saddle points, closed forms, remembered supports,
one LP for the rest), so an iteration's cost is array work, not a solver call per state.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from scmgc.verify.errors import Unsupported
from scmgc.verify.explore import ExploredGame
from scmgc.verify.matrix_games import SupportCache, batch_values, matrix_game_values, solve_matrix_games

__all__ = ["Concurrent", "matrix_game_values", "solve_matrix_games"]


@dataclass(frozen=True, eq=False)
class Concurrent:
    """``game`` with ``coalition`` (player indices) maximising if ``maximise`` else minimising."""

    game: ExploredGame
    coalition: frozenset[int]
    maximise: bool

    def flipped(self) -> "Concurrent":
        return Concurrent(self.game, self.coalition, not self.maximise)

    @cached_property
    def _layout(self) -> list[tuple[np.ndarray, np.ndarray, int, int]]:
        """Per matrix shape (m, k): the states and, for each, their choices as an (m, k) grid."""
        g = self.game
        cs = g.choice_state
        starts = g.choice_offsets[:-1]
        local, counts = [], []
        for i in range(len(g.players)):
            key = cs * (len(g.player_actions[i]) + 2) + (g.choice_joint[:, i] + 1)
            _, ids = np.unique(key, return_inverse=True)
            ids = ids.reshape(-1)
            first = np.minimum.reduceat(ids, starts)
            loc = ids - first[cs]
            local.append(loc)
            counts.append(np.maximum.reduceat(loc, starts) + 1)
        rows = np.zeros(g.n_choices, np.int64)
        cols = np.zeros(g.n_choices, np.int64)
        m = np.ones(g.n_states, np.int64)
        k = np.ones(g.n_states, np.int64)
        for i in range(len(g.players)):
            if i in self.coalition:
                rows = rows * counts[i][cs] + local[i]
                m = m * counts[i]
            else:
                cols = cols * counts[i][cs] + local[i]
                k = k * counts[i]
        if not np.array_equal(m * k, np.diff(g.choice_offsets)):
            raise Unsupported("a state's joint actions are not the product of the players' actions")
        groups = []
        for mm, kk in {(int(a), int(b)) for a, b in zip(m, k)}:
            states = np.flatnonzero((m == mm) & (k == kk))
            grid = np.empty((len(states), mm, kk), np.int64)
            sel = np.isin(cs, states)
            pos = np.searchsorted(states, cs[sel])
            grid[pos, rows[sel], cols[sel]] = np.flatnonzero(sel)
            groups.append((states, grid, mm, kk))
        return groups

    @cached_property
    def _caches(self) -> list[SupportCache]:
        return [SupportCache.empty(len(states), mm, kk) for states, _, mm, kk in self._layout]

    def groups(self, rows_are_coalition: bool = True) -> list[tuple[np.ndarray, np.ndarray]]:
        """(states, choice grid) per matrix shape; the grid's rows are the coalition's joint
        actions, or the others' if not ``rows_are_coalition``."""
        return [(states, grid if rows_are_coalition else grid.transpose(0, 2, 1))
                for states, grid, _, _ in self._layout]

    def optimise(self, q: np.ndarray) -> np.ndarray:
        values = np.empty(self.game.n_states)
        sign = 1.0 if self.maximise else -1.0
        for (states, grid, _, _), cache in zip(self._layout, self._caches):
            values[states] = sign * batch_values(sign * q[grid], cache)
        return values
