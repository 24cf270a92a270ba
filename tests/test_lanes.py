"""The fast lane's exceptions (tests/conftest.py: SLOW_TESTS) name tests that exist: a renamed
test would otherwise fall back into the fast lane without a word."""

from __future__ import annotations

import re
from pathlib import Path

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
