"""Fixtures shared by test modules."""

from __future__ import annotations

from pathlib import Path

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


#: PRISM-games' test suite and real logs: GPL data kept outside the repository, beside the clone
#: (../shared/reference/README.md). CI has a copy, so its absence is an error, never a skip.
SHARED_REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference"


@pytest.fixture(scope="session")
def shared_reference() -> Path:
    """``../shared/reference``; a test that needs it fails, naming the path, where it is missing."""
    if not SHARED_REFERENCE.is_dir():
        pytest.fail(f"{SHARED_REFERENCE} not found: the PRISM-games reference data must sit beside the "
                    "clone (copy shared/ next to the repository, see docs/testing.md)", pytrace=False)
    return SHARED_REFERENCE
