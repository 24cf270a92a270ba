"""Layouts that compile but cannot mean what their author meant: no shelf to carry, or goals
and shelves that no robot can reach from where it starts (walls cut them off). These are
warnings, not errors: the model is well-defined, but every carry property of it is 0.

>>> from scmgc.warehouse.layout import parse_grid
>>> from scmgc.warehouse.model import Robot
>>> [d.message for d in layout_warnings(parse_grid("..#g\\n..#x"), (Robot("r1", (0, 0)),))]
['goal (3, 0) cannot be reached from any robot start: walls cut it off', 'shelf (3, 1) cannot be reached from any robot start: walls cut it off']
"""

from __future__ import annotations

import networkx as nx

from scmgc.diagnostics import Diagnostic, Severity
from scmgc.warehouse.layout import layout_graph
from scmgc.warehouse.model import Coord, Layout, Robot


def start_cells(layout: Layout, robot: Robot) -> set[Coord]:
    """Where ``robot`` may start: its cell, its zone's cells, or (``random``) any free corridor."""
    if isinstance(robot.start, tuple):
        return {robot.start}
    if robot.start == "random":
        return set(layout.zone("corridor") or ())
    return set(layout.zone(robot.start) or ())


def _cells(kind: str, cells: list[Coord]) -> str:
    if len(cells) == 1:
        return f"{kind} {cells[0]} cannot"
    shown = ", ".join(map(str, cells[:3])) + (f" and {len(cells) - 3} more" if len(cells) > 3 else "")
    return f"{len(cells)} {kind}s ({shown}) cannot"


def layout_warnings(layout: Layout, robots: tuple[Robot, ...]) -> list[Diagnostic]:
    def warning(message: str, hint: str | None = None) -> Diagnostic:
        return Diagnostic(message, layout.span, Severity.WARNING, hint, code="layout")

    out = []
    if not layout.shelves:
        out.append(warning("the layout has no shelf cells: no robot can load, so every carry property is 0",
                           "mark shelves with `x` in the grid (or use more shelf columns in `parametric`)"))
    if not layout.goals:
        out.append(warning("the layout has no goal cells: no robot can deliver", "mark goals with `g` in the grid"))
    graph = layout_graph(layout)
    starts = {c for r in robots for c in start_cells(layout, r) if c in graph}
    reachable = {c for part in nx.connected_components(graph) if part & starts for c in part}
    if starts:
        for kind, cells in (("goal", list(layout.goals)), ("shelf", sorted(layout.shelves))):
            cut_off = [c for c in cells if c not in reachable]
            if cut_off:
                out.append(warning(f"{_cells(kind, cut_off)} be reached from any robot start: walls cut "
                                   f"{'it' if len(cut_off) == 1 else 'them'} off"))
    return out
