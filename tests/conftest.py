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


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory):
    """A real run of `scmgc train` (IAC on examples/corridor-2ag.scmg, 120 env steps of 8 copies):
    checkpoints after updates 1, 2 and 3, one progress row, summary.json. Copy it before changing it."""
    from pathlib import Path

    from click.testing import CliRunner

    from scmgc.cli import main

    out = tmp_path_factory.mktemp("trained")
    (out / "cfg.yaml").write_text("max_steps: 10\ncheckpoint_every: 1\n")
    corridor = Path(__file__).resolve().parents[1] / "examples" / "corridor-2ag.scmg"
    res = CliRunner().invoke(main, ["train", str(corridor), "--algo", "iac", "--steps", "120", "--envs", "8",
                                    "--config", str(out / "cfg.yaml"), "--out", str(out / "runs")])
    assert res.exit_code == 0, res.output
    return out / "runs" / "corridor-2ag-iac-s0"
