"""Refinement that can be watched and resumed: each finished iteration's rules are written to a
checkpoint, and refining the checkpoint finishes what the first run started."""

from __future__ import annotations

from pathlib import Path

import pytest

from scmgc.commands.refine import partial_output, run_refine
from scmgc.refine.loop import refine

pytestmark = pytest.mark.slow  # two refinements, two seconds each (docs/testing.md)

ADJACENT = ("robot r1 at (0, 0)\nrobot r2 at (1, 0)\n"
            "safety s1: <<r1, r2>> Pmax=? [F collision]\n"
            "property p: <<r1, r2>> Pmax=? [F r1.x = 4]\n")


def _rules(text: str) -> list[str]:
    return [ln.split("  //")[0] for ln in text.splitlines() if ln.startswith("forbid ")]


def test_a_stopped_refinement_resumes_from_its_checkpoint(tmp_path: Path, grid_spec) -> None:
    spec = tmp_path / "s.scmg"
    spec.write_text(grid_spec(ADJACENT), encoding="utf-8")
    full = refine(spec)
    assert full.ok and len(full.iterations) == 3  # two refinements, then a check that all holds

    checkpoint = tmp_path / "ckpt" / "s.partial.scmg"
    stopped = refine(spec, max_iters=1, checkpoint=checkpoint)
    assert not stopped.ok and "still violated after 1 iteration" in stopped.message
    first = _rules(checkpoint.read_text(encoding="utf-8"))
    assert first == _rules(full.refined_text)[:len(first)] and 0 < len(first) < len(_rules(full.refined_text))

    resumed = refine(checkpoint)
    assert resumed.ok
    assert _rules(resumed.refined_text) == _rules(full.refined_text)


def test_a_successful_run_removes_its_checkpoint_a_failed_one_keeps_it(tmp_path: Path, grid_spec) -> None:
    spec = tmp_path / "s.scmg"
    spec.write_text(grid_spec(ADJACENT), encoding="utf-8")
    out = tmp_path / "s.refined.scmg"
    assert run_refine(spec, out).exit_code == 0
    assert out.exists() and not partial_output(out).exists()
    assert partial_output(out).name == "s.refined.partial.scmg"
    failed = run_refine(spec, tmp_path / "f.refined.scmg", max_iters=1)
    assert failed.exit_code == 1 and failed.written == (tmp_path / "f.refined.partial.scmg",)
    assert f"wrote {tmp_path / 'f.refined.partial.scmg'}" in failed.output
