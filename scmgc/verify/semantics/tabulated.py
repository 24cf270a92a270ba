"""Compiled state functions of a few narrow variables, tabulated once over every combination of
their values and then looked up: a deep expression (mdsm's ``mod(time,K)=1 ? ... : (mod(time,K)=2
? ...`` chains) costs a numpy call per node per batch, a table one gather.

Exact: the compiled functions are elementwise, so a state's entry is what evaluating it gives;
where evaluating the table raises (e.g. ``mod`` by a variable that is 0 only in combinations no
state reaches), the function is left as it is and raises, or not, exactly as before."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from scmgc.diagnostics import SpecError

#: The most combinations a table may have (a table costs one evaluation over all of them).
TABLE_LIMIT = 1 << 12

Compiled = Callable[[np.ndarray], object]


def tabulated(f: Compiled, columns: list[int], lows: np.ndarray, highs: np.ndarray) -> Compiled | None:
    """``f`` as a lookup in a table over the values of ``columns`` (the only ones it reads), or
    None where that would not pay or not be exact (no columns, too many combinations, an error).

    >>> f = tabulated(lambda S: S[:, 0] * 10 + S[:, 2], [0, 2], np.array([1, 0, 0]), np.array([2, 5, 3]))
    >>> f(np.array([[1, 4, 0], [2, 0, 3]])).tolist()
    [10, 23]
    """
    if not columns:
        return None
    columns = sorted(columns)
    sizes = [int(highs[c]) - int(lows[c]) + 1 for c in columns]
    if math.prod(sizes) > TABLE_LIMIT:  # (Python ints: wide ranges' product would wrap in int64)
        return None
    size = math.prod(sizes)
    strides = np.ones(len(columns), dtype=np.int64)  # the last column varies fastest
    for i in range(len(columns) - 2, -1, -1):
        strides[i] = strides[i + 1] * sizes[i + 1]
    combination = np.arange(size)
    grids = [np.tile(lows, (size, 1)), np.tile(highs, (size, 1))]
    for grid in grids:
        for col, stride, width in zip(columns, strides, sizes):
            grid[:, col] = lows[col] + (combination // stride) % width
    try:
        values, check = (np.asarray(f(grid)) for grid in grids)
    except SpecError:
        return None
    if values.shape != (size,):  # not a value per state (a constant): nothing to look up
        return None
    # the other variables at their lowest and at their highest: the same table, or ``columns``
    # missed something ``f`` reads (then it stays as it is)
    if check.shape != values.shape or not np.array_equal(values, check, equal_nan=values.dtype.kind == "f"):
        return None
    offset = int(np.dot(lows[columns], strides))

    if len(columns) == 1:
        col = columns[0]
        return lambda S: values[S[:, col] - offset]

    def lookup(S: np.ndarray):
        return values[S[:, columns] @ strides - offset]
    return lookup
