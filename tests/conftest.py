"""Fixtures shared by test modules."""

from __future__ import annotations

import pytest

SMALL_GRID = '''scmg t
layout small = """
  .....
  .x.x.
  ..g..
"""
'''


@pytest.fixture
def grid_spec():
    """``grid_spec(rest)``: a spec on a 5x3 grid (two shelves, one goal) followed by ``rest``;
    ``rest`` defaults to two robots in opposite corners."""
    def make(rest: str = "robot r1 at (0, 0)\nrobot r2 at (4, 2)\n") -> str:
        return SMALL_GRID + rest
    return make
