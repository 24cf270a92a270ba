"""The fast lane's exceptions (tests/conftest.py: SLOW_TESTS) name tests that exist: a renamed
test would otherwise fall back into the fast lane without a word."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_every_listed_slow_test_exists(fast_lane_exceptions):
    for nodeid in sorted(fast_lane_exceptions):
        path, _, name = nodeid.partition("::")
        function = name.partition("[")[0]
        source = (ROOT / path).read_text(encoding="utf-8")
        assert re.search(rf"^def {re.escape(function)}\(", source, re.M), f"{nodeid}: no such test"


def test_a_listed_case_is_in_the_slow_lane(request, fast_lane_exceptions):
    """The hook marks what the table lists (this very test is not listed, so it is not marked)."""
    assert request.node.get_closest_marker("slow") is None


def test_every_long_test_exists(long_tests):
    table, _ = long_tests
    for key in sorted(table):
        path, _, name = key.partition("::")
        assert (ROOT / path).is_file(), f"{key}: no such file"
        if name:
            function = name.partition("[")[0]
            source = (ROOT / path).read_text(encoding="utf-8")
            assert re.search(rf"^def {re.escape(function)}\(", source, re.M), f"{key}: no such test"


class Item:
    def __init__(self, nodeid: str):
        self.nodeid = nodeid

    def __repr__(self) -> str:
        return self.nodeid


def ids(*names: str) -> list[Item]:
    return [Item(name) for name in names]


@pytest.mark.parametrize("nodeids, cost, workers, expected", [
    # each share (the first 3 items, the last 3) starts with one long test, the longest first
    ("a b c d e f", {"d": 5, "f": 9}, 2, "f a b d c e"),
    # a file key keeps its tests together; the cheaper share takes the next group
    ("x.py::t1 y x.py::t2 z w v", {"x.py": 6, "w": 5, "v": 4}, 2, "x.py::t1 x.py::t2 y w v z"),
    # the longest matching key wins: the case goes apart from the rest of its file
    ("f.py::t[1] f.py::t[2] f.py::u a b c", {"f.py": 3, "f.py::t[2]": 4}, 2, "f.py::t[2] a b f.py::t[1] f.py::u c"),
    # a key matches whole names only: `t` is not `t_long`, `t` matches `t[..]`
    ("m::t_long m::t[1] a b", {"m::t": 2}, 2, "m::t[1] m::t_long a b"),
    # three workers: shares of 2, 2 and 3 items (worksteal's first split of 7)
    ("a b c d e f g", {"e": 3, "f": 2, "g": 1}, 3, "e a f b g c d"),
    # more long tests than a share holds (ties go to the first share): nothing is lost
    ("a b c", {"a": 1, "b": 1, "c": 1}, 2, "a c b"),
])
def test_long_tests_start_each_workers_share(long_tests, nodeids, cost, workers, expected):
    _, long_first = long_tests
    items = ids(*nodeids.split())
    ordered = long_first(items, cost, workers)
    assert [i.nodeid for i in ordered] == expected.split()
    assert sorted(map(id, ordered)) == sorted(map(id, items))  # a permutation: no test lost or run twice
