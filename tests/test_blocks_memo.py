"""The topological blocks of a region are computed once per explored game and reused by the
other properties (:data:`scmgc.verify.solve_mdp._BLOCKS`): the values checked together are those
checked each on a fresh exploration, and the reused blocks are those computed afresh."""

from pathlib import Path

import numpy as np
import pytest

from scmgc import models
from scmgc.prism_import import parse_properties
from scmgc.verify import explore, topological
from scmgc.verify.check import check_explored
from scmgc.verify.solve_mdp import _BLOCKS

GRID = Path(__file__).parent / "fixtures" / "csg" / "grid_crossing.prism"
#: Two coalitions over one region (the same target), then another target.
PROPS = ['<<a>> R{"timeA"}min=? [ F "goalA" ]', '<<a,b>> R{"timeA"}min=? [ F "goalA" ]',
         '<<a>> Pmax=? [ !"crash" U "goalA" ]', '<<a>> R{"timeA"}min=? [ F "goalB" ]']


def checked(props: list[str]):
    game, _, _ = models.load_for_check(GRID, None, {})
    explored = explore(game)
    results = check_explored(explored, parse_properties("\n".join(props), game))
    return explored, [r.value for r in results]


def test_values_together_equal_each_alone():
    explored, together = checked(PROPS)
    alone = [checked([p])[1][0] for p in PROPS]
    assert together == alone  # exactly: the same blocks, the same iterations
    regions = _BLOCKS[explored]
    assert 1 <= len(regions) < len(PROPS)  # some region was reused
    for key, parts in regions.items():
        free = np.frombuffer(key, dtype=bool)
        fresh = topological.blocks(explored.matrix, explored.choice_state, free)
        assert len(parts) == len(fresh) and all(np.array_equal(a, b) for a, b in zip(parts, fresh))


def test_the_memo_goes_with_the_game():
    """The memo holds its games weakly: a game no one uses is freed, its blocks with it."""
    import gc
    import weakref

    explored, _ = checked(PROPS[:1])
    assert explored in _BLOCKS
    alive = weakref.ref(explored)
    del explored
    gc.collect()
    assert alive() is None
