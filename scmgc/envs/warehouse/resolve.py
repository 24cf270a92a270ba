"""rware's conflict resolution of simultaneous moves, vectorised over a batch of copies.

rware 2.0.0 (``Warehouse.step``) draws an edge from every robot's cell to its target cell (a
robot that does not move: a self-loop) and, per weakly connected component of that graph,
commits the robots on the component's cycle if it has one (a self-loop commits the robot that
stays; a cycle of two, a swap, commits nobody), else the robots on networkx's longest path of
the component (a chain into a free cell). Every other robot's move is cancelled.

Every robot has exactly one outgoing edge, so the graph is functional: a component holds at most
one cycle, and a component without one is a tree whose root is a free cell. Both are computed
here with pointer jumping over ``(B, n)`` arrays. The one place where rware's result depends on
more than the graph is a tie between chains of equal length into one cell: networkx takes the
first predecessor in its node order, which is insertion order (robot order) unless the component
is less than half of the graph, where it is CPython's set order of cell tuples. The first case is
computed here; for the second (rare: two equal chains into one cell while other robots move
elsewhere) the copies concerned are resolved by :func:`rware_commits`, rware's own algorithm on
networkx, so the result is rware's exactly.

>>> starts = np.array([[0, 1, 5, 7]])          # cells of four robots
>>> targets = np.array([[1, 2, 7, 5]])         # a chain 0 -> 1 -> 2 and a swap 5 <-> 7
>>> resolve(starts, targets).tolist()
[[True, True, False, False]]
>>> rware_commits([(0, 0), (1, 0), (5, 0), (7, 0)], [(1, 0), (2, 0), (7, 0), (5, 0)])
[True, True, False, False]
"""

from __future__ import annotations

from typing import Sequence

import networkx as nx
import numpy as np


def resolve(starts: np.ndarray, targets: np.ndarray, width: int = 1 << 16) -> np.ndarray:
    """Which robots' moves rware commits: ``starts``/``targets`` are (B, n) cell ids (distinct
    starts per copy; a robot that stays has target = start); ``width`` decodes cell ids into the
    ``(x, y)`` tuples rware's graph uses (``id = y * width + x``), needed only for exact ties."""
    # most copies' robots meet no other robot: all their moves commit
    meets = ((targets[:, :, None] == starts[:, None, :]) & (targets != starts)[:, :, None]).any(axis=2)
    shares = (targets[:, :, None] == targets[:, None, :]).sum(axis=2) > 1
    conflict = (meets | shares).any(axis=1)
    committed = np.ones(starts.shape, dtype=bool)
    if conflict.any():
        committed[conflict] = _resolve_conflicts(starts[conflict], targets[conflict], width)
    return committed


def _resolve_conflicts(starts: np.ndarray, targets: np.ndarray, width: int) -> np.ndarray:
    B, n = starts.shape
    agents = np.arange(n)
    same = targets[:, :, None] == starts[:, None, :]          # [b, i, j]: i targets j's cell
    nxt = np.where(same.any(axis=2), same.argmax(axis=2), -1)  # the robot i moves onto, -1: a free cell
    rows = np.arange(B)[:, None]

    # cycles: i is on one iff following the pointers comes back to i
    cycle_len = np.zeros((B, n), dtype=np.int64)
    cur = nxt.copy()
    for k in range(1, n + 1):
        back = (cur == agents) & (cycle_len == 0)
        cycle_len[back] = k
        cur = np.where(cur >= 0, nxt[rows, np.maximum(cur, 0)], -1)
    in_cycle_component = cur >= 0  # n + 1 pointer steps never reached a free cell

    # trees: heights (longest chain into each robot), the root cell of each robot's chain
    feeds = (nxt[:, :, None] == agents) & (nxt != agents)[:, :, None]  # [b, j, i]: j moves onto i
    height = np.zeros((B, n), dtype=np.int64)
    for _ in range(n):
        height = np.where(feeds, height[:, :, None] + 1, 0).max(axis=1)
    last = np.broadcast_to(agents, (B, n)).copy()
    for _ in range(n):
        step = nxt[rows, last]
        last = np.where(step >= 0, step, last)
    root = targets[rows, last]

    # per target node (a robot, or a free cell), networkx keeps the first of its longest chains
    order = np.where(feeds, 2 * agents[None, :, None] + 1, 2 * n + 2).min(axis=1)
    order = np.minimum(order, 2 * agents)  # position of each robot's cell in the graph's node order
    node = np.where(nxt >= 0, nxt, n + targets)
    rivals = node[:, :, None] == node[:, None, :]  # [b, j, k]: j and k enter the same node
    score = height * (4 * n + 4) - order
    chosen = score == np.where(rivals, score[:, None, :], np.iinfo(np.int64).min).max(axis=2)
    committed_tree = chosen & (nxt < 0)
    for _ in range(n):
        committed_tree = chosen & ((nxt < 0) | committed_tree[rows, np.maximum(nxt, 0)])

    committed = np.where(in_cycle_component, (cycle_len > 0) & (cycle_len != 2), committed_tree)

    # ties decided by set order: a tie on the committed path in a component under half the graph
    best = np.where(rivals, height[:, None, :], -1).max(axis=2)
    tied = committed & ~in_cycle_component & ((rivals & (height[:, None, :] == best[:, :, None])).sum(axis=2) > 1)
    if tied.any():
        free_targets = np.where(nxt < 0, targets, -1)
        srt = np.sort(free_targets, axis=1)
        n_nodes = n + ((srt[:, 1:] != srt[:, :-1]) & (srt[:, 1:] >= 0)).sum(axis=1) + (srt[:, 0] >= 0)
        component = (root[:, :, None] == root[:, None, :]) & ~in_cycle_component[:, None, :]
        size = component.sum(axis=2) + 1
        for b in np.flatnonzero((tied & (2 * size < n_nodes[:, None])).any(axis=1)):
            cells = [(int(c % width), int(c // width)) for c in starts[b]], [(int(c % width), int(c // width)) for c in targets[b]]
            committed[b] = rware_commits(*cells)
    return committed


def rware_commits(starts: Sequence[tuple[int, int]], targets: Sequence[tuple[int, int]]) -> list[bool]:
    """rware 2.0.0's resolution for one copy, on networkx as rware runs it: ``starts`` and
    ``targets`` are robots' ``(x, y)`` cells in robot order; True where the move is committed."""
    graph = nx.DiGraph()
    for start, target in zip(starts, targets):
        graph.add_edge(start, target)
    owner = {cell: i for i, cell in enumerate(starts)}
    committed: set[int] = set()
    for comp in (graph.subgraph(c).copy() for c in nx.weakly_connected_components(graph)):
        try:
            cycle = nx.algorithms.find_cycle(comp)
            if len(cycle) == 2:
                continue  # a swap: physically impossible, nobody moves
            committed.update(owner[edge[0]] for edge in cycle if edge[0] in owner)
        except nx.NetworkXNoCycle:
            committed.update(owner[cell] for cell in nx.algorithms.dag_longest_path(comp) if cell in owner)
    return [i in committed for i in range(len(starts))]
