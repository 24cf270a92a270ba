"""The online shield against the full-model shield on models too big for the test suite.

tests/test_shield_online.py checks, on a two-robot 3x3 map, that the online shield allows exactly
the full-model shield's joint actions in every reachable state. This runs the same comparison
(the same function) on a three-robot map (118,992 states) and on rware-tiny-2ag, where building
the full shield takes minutes and gigabytes, and prints the states, the allowed joint actions of
each shield and whether they are equal:

    python benchmarks/shield_exactness.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

CASES = [  # (label, spec or None, grid, robots)
    ("three robots on x../.g.", None, "x../.g.", 3),
    ("rware-tiny-2ag", "specs/rware-tiny-2ag.scmg", None, 2),
]


def main() -> int:
    from test_shield_online import full_and_online, heading_spec

    from scmgc.frontend import load_game

    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for label, spec, grid, n in CASES:
            start = time.perf_counter()
            game = load_game(REPO / spec if spec else heading_spec(Path(tmp), n, grid))
            want, got, states = full_and_online(game)
            same = bool(np.array_equal(got, want))
            ok &= same
            print(f"{label}: {states:,} states, full shield {int(want.sum()):,} allowed joint actions, "
                  f"online {int(got.sum()):,}: {'equal' if same else 'DIFFERENT'} "
                  f"({time.perf_counter() - start:.0f} s)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
