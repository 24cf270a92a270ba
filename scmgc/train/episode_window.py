"""The rolling episode window progress rows report (as SB3's ``ep_info_buffer``): the last
:data:`WINDOW` finished episodes' team return, per-cost totals, lengths and per-agent returns.

A row averages the window, not only the episodes that ended since the previous row, so a row
between two episode ends repeats the window's means instead of being NaN; a row is NaN only
before any episode has ended (its ``episodes`` count is then 0, the reason).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

#: How many finished episodes a progress row averages (SB3's default ``stats_window_size``).
WINDOW = 100


class EpisodeWindow:
    """The last ``size`` finished episodes; :meth:`means` averages them."""

    def __init__(self, n_costs: int, size: int = WINDOW, n_agents: int = 0):
        self.n_costs, self.size, self.n_agents = n_costs, size, n_agents
        self.returns: deque[float] = deque(maxlen=size)
        self.costs: deque[list[float]] = deque(maxlen=size)
        self.lengths: deque[int] = deque(maxlen=size)
        self.agent_returns: deque[list[float]] = deque(maxlen=size)

    def add(self, returns, costs, lengths, agent_returns=None) -> None:
        """Finished episodes; ``agent_returns`` (one list per episode) unknown: NaN."""
        self.returns.extend(returns)
        self.costs.extend(list(c) for c in costs)
        self.lengths.extend(lengths)
        if agent_returns is None:
            agent_returns = [[math.nan] * self.n_agents for _ in returns]
        self.agent_returns.extend(list(a) for a in agent_returns)

    def means(self) -> dict[str, Any]:
        """``return``, ``costs`` (one per cost), ``length`` and ``agent_returns`` (one per agent):
        the window's means (NaN while empty)."""
        def mean(xs) -> float:
            return float(np.mean(xs)) if xs else math.nan  # np.mean, as the rows always were

        return {"return": mean(self.returns),
                "costs": [mean([c[k] for c in self.costs]) for k in range(self.n_costs)],
                "length": mean(self.lengths),
                "agent_returns": [mean([a[i] for a in self.agent_returns]) for i in range(self.n_agents)]}

    def state_dict(self) -> dict[str, list]:
        return {"returns": list(self.returns), "costs": [list(c) for c in self.costs], "lengths": list(self.lengths),
                "agent_returns": [list(a) for a in self.agent_returns]}

    def load_state_dict(self, state: dict[str, list]) -> None:
        """A saved window (already checked by run_folder); a checkpoint from before the window holds
        the episodes since its last row and no lengths, which start the window (one from before
        per-agent returns: NaN for those episodes' agents)."""
        self.returns.clear(), self.costs.clear(), self.lengths.clear(), self.agent_returns.clear()
        self.add(state["returns"], state["costs"], state.get("lengths", []), state.get("agent_returns"))
