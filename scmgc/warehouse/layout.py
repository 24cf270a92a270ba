"""Warehouse layouts: rware's grid text, rware's parametric generator, and the layout graph.

The grid alphabet is rware's (``.`` corridor, ``x`` shelf, ``g`` goal; upper case accepted as rware
does) plus ``#`` for a wall. Coordinates are ``(x, y)``: x the column from the left, y the row from
the top (the first grid line is row 0), as in rware.

>>> lay = parse_grid('''
...     .g.
...     x#x
... ''')
>>> lay.width, lay.height, lay.goals, sorted(lay.shelves), sorted(lay.walls)
(3, 2, ((1, 0),), [(0, 1), (2, 1)], [(1, 1)])
>>> layout_text(lay)
'.g.\\nx#x'
"""

from __future__ import annotations

from typing import Iterable

import networkx as nx

from scmgc.diagnostics import Diagnostic, DiagnosticBag, Span, SpecError, spec_value
from scmgc.warehouse.model import Coord, Layout

CORRIDOR, SHELF, GOAL, WALL = ".", "x", "g", "#"
BUILTIN_ZONES = ("corridor", "goal", "shelf")

#: (min x, max x, min y, max y), corners inclusive.
Rect = tuple[int, int, int, int]


def parse_grid(text: str, span: Span | None = None, zones: dict[str, list[Coord]] | None = None) -> Layout:
    """The layout a grid text describes.

    ``span`` is where ``text`` starts in the spec file; every problem (ragged rows, unknown
    characters, no goal, bad zone cells) is reported together, each at the offending character.
    Blank lines around the grid and the indentation common to its rows are ignored, so a
    triple-quoted block may be indented like the code around it."""
    bag = DiagnosticBag()
    raw = text.split("\n")
    numbered = [(i, line.rstrip()) for i, line in enumerate(raw)]
    while numbered and not numbered[0][1].strip():
        numbered.pop(0)
    while numbered and not numbered[-1][1].strip():
        numbered.pop()
    if not numbered:
        raise SpecError(Diagnostic("the layout grid is empty", span,
                                   hint="draw the grid row by row: `.` corridor, `x` shelf, `g` goal, `#` wall"))
    indent = min(len(line) - len(line.lstrip(" \t")) for _, line in numbered)

    def where(row_index: int, offset: int) -> Span | None:
        """Span of character ``offset`` (0-based, in the raw line) of raw line ``row_index``."""
        if span is None:
            return None
        column = (span.column if row_index == 0 else 1) + offset
        return Span(span.file, span.line + row_index, column, span.line + row_index, column + 1)

    rows = [(i, line[indent:]) for i, line in numbered]
    width = len(rows[0][1])
    shelves: set[Coord] = set()
    goals: list[Coord] = []
    walls: set[Coord] = set()
    for y, (i, row) in enumerate(rows):
        if len(row) != width:
            at = min(len(row), width)
            bag.error(f"grid row {y} has {len(row)} cells, but row 0 has {width}", where(i, indent + at),
                      hint="every row of a layout must have the same width (pad with `.` or `#`)")
        for x, ch in enumerate(row):
            kind = ch.lower()
            if kind == SHELF:
                shelves.add((x, y))
            elif kind == GOAL:
                goals.append((x, y))
            elif kind == WALL:
                walls.add((x, y))
            elif kind != CORRIDOR:
                bag.error(f"unknown layout character {ch!r}", where(i, indent + x),
                          hint="use `.` corridor, `x` shelf, `g` goal, `#` wall")
    if not goals and not bag.errors:
        bag.error("the layout has no goal cell", where(rows[0][0], indent),
                  hint="mark at least one delivery cell with `g`")
    bag.raise_if_errors()
    return _build(width, len(rows), shelves, goals, walls, zones, span)


def parametric(shelf_columns: int, column_height: int, shelf_rows: int,
               zones: dict[str, list[Coord]] | None = None, span: Span | None = None) -> Layout:
    """rware's generated layout (``Warehouse._make_layout_from_params``), cell for cell.

    The grid is ``3 * shelf_columns + 1`` wide and ``(column_height + 1) * shelf_rows + 2`` high;
    every third column and every ``column_height + 1``-th row is a corridor, the bottom row holds
    the two goals in the middle, and the two middle columns above them stay free for queuing.

    >>> tiny = parametric(3, 8, 1)          # rware-tiny
    >>> tiny.width, tiny.height, tiny.goals, len(tiny.shelves)
    (10, 11, ((4, 10), (5, 10)), 32)
    """
    bag = DiagnosticBag()
    for name, value, least in (("shelf_columns", shelf_columns, 1), ("column_height", column_height, 1),
                               ("shelf_rows", shelf_rows, 1)):
        if not isinstance(value, int) or isinstance(value, bool) or value < least:
            bag.error(f"`{name}` must be a positive integer, not {spec_value(value)}", span)
    if not bag.errors and shelf_columns % 2 == 0:
        bag.error(f"`shelf_columns` must be odd (rware's generator needs a middle column), not {shelf_columns}",
                  span, hint=f"use {shelf_columns - 1} or {shelf_columns + 1}")
    bag.raise_if_errors()
    height = (column_height + 1) * shelf_rows + 2
    width = 3 * shelf_columns + 1
    middle = (width // 2 - 1, width // 2)

    def highway(x: int, y: int) -> bool:
        return (x % 3 == 0 or y % (column_height + 1) == 0 or y == height - 1
                or (y > height - (column_height + 3) and x in middle))

    shelves = {(x, y) for y in range(height) for x in range(width) if not highway(x, y)}
    goals = [(middle[0], height - 1), (middle[1], height - 1)]
    return _build(width, height, shelves, goals, set(), zones, span)


def layout_text(layout: Layout) -> str:
    """The grid text of ``layout`` (rows joined by newlines), as :func:`parse_grid` and rware read it."""
    goals = set(layout.goals)

    def char(cell: Coord) -> str:
        if cell in layout.walls:
            return WALL
        if cell in goals:
            return GOAL
        return SHELF if cell in layout.shelves else CORRIDOR

    return "\n".join("".join(char((x, y)) for x in range(layout.width)) for y in range(layout.height))


def cell_kind(layout: Layout, cell: Coord) -> str:
    """``corridor``, ``shelf``, ``goal`` or ``wall``."""
    if cell in layout.walls:
        return "wall"
    if cell in layout.goals:
        return "goal"
    return "shelf" if cell in layout.shelves else "corridor"


def layout_graph(layout: Layout) -> nx.Graph:
    """Cells a robot may stand on (all but walls), joined to their 4-neighbours; node attribute
    ``kind`` is ``corridor``, ``shelf`` or ``goal``.

    >>> g = layout_graph(parse_grid(".g\\n#x"))
    >>> sorted(g.nodes(data="kind")), sorted(g.edges())
    ([((0, 0), 'corridor'), ((1, 0), 'goal'), ((1, 1), 'shelf')], [((0, 0), (1, 0)), ((1, 0), (1, 1))])
    """
    graph = nx.Graph()
    for cell in layout.cells():
        graph.add_node(cell, kind=cell_kind(layout, cell))
    for x, y in layout.cells():
        for nb in ((x + 1, y), (x, y + 1)):
            if nb in graph:
                graph.add_edge((x, y), nb)
    return graph


def in_grid(layout: Layout, cell: Coord) -> bool:
    return 0 <= cell[0] < layout.width and 0 <= cell[1] < layout.height


def cover_rectangles(cells: Iterable[Coord], dont_care: Iterable[Coord] = ()) -> list[Rect]:
    """Few axis-aligned rectangles whose union contains ``cells`` and nothing else but
    ``dont_care`` cells (greedy: grow right, then down, from the first uncovered cell).

    >>> cover_rectangles({(4, 10), (5, 10)})
    [(4, 5, 10, 10)]
    >>> cover_rectangles({(0, 0), (1, 0), (0, 1)})
    [(0, 1, 0, 0), (0, 0, 1, 1)]
    """
    todo = set(cells)
    allowed = todo | set(dont_care)
    rects: list[Rect] = []
    for x0, y0 in sorted(todo, key=lambda c: (c[1], c[0])):
        if (x0, y0) not in todo:
            continue
        x1 = x0
        while (x1 + 1, y0) in allowed:
            x1 += 1
        y1 = y0
        while all((x, y1 + 1) in allowed for x in range(x0, x1 + 1)):
            y1 += 1
        rects.append((x0, x1, y0, y1))
        todo -= {(x, y) for x in range(x0, x1 + 1) for y in range(y0, y1 + 1)}
    return rects


# --- helpers -------------------------------------------------------------------------------------


def _build(width: int, height: int, shelves: set[Coord], goals: list[Coord], walls: set[Coord],
           zones: dict[str, list[Coord]] | None, span: Span | None) -> Layout:
    """The layout with its built-in and user zones; bad zones raise :class:`SpecError`."""
    bag = DiagnosticBag()
    corridor = {(x, y) for y in range(height) for x in range(width)} - shelves - set(goals) - walls
    named: dict[str, frozenset[Coord]] = {"corridor": frozenset(corridor), "goal": frozenset(goals),
                                          "shelf": frozenset(shelves)}
    for name, cells in (zones or {}).items():
        if name in BUILTIN_ZONES:
            bag.error(f"zone `{name}` is built in", span, hint=f"pick another name; {', '.join(BUILTIN_ZONES)} are predefined")
            continue
        bad = [c for c in cells if not (0 <= c[0] < width and 0 <= c[1] < height) or c in walls]
        for c in bad:
            what = "is a wall" if c in walls else f"lies outside the {width}x{height} grid"
            bag.error(f"zone `{name}`: cell {c} {what}", span,
                      hint=f"cells range over x in 0..{width - 1}, y in 0..{height - 1} and must not be walls")
        if not cells:
            bag.error(f"zone `{name}` has no cells", span)
        named[name] = frozenset(cells)
    bag.raise_if_errors()
    return Layout(width, height, frozenset(shelves), tuple(goals), frozenset(walls),
                  tuple(sorted(named.items())), span)
