"""Smoke test of benchmarks/lsp.py: a small run prints a row for every kind of edit."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.benchmark, pytest.mark.editor]  # benchmarks/lsp.py in a subprocess (docs/testing.md)

REPO = Path(__file__).resolve().parent.parent


def test_prints_a_row_per_edit() -> None:
    run = subprocess.run([sys.executable, str(REPO / "benchmarks/lsp.py"), "--lines", "120", "--repeats", "1"],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0].startswith("spec: 12") and lines[1].split()[:3] == ["edit", "stdio", "median"]
    assert [line[:18].strip() for line in lines[2:]] == [
        "first open", "in-line edit", "new line at top", "semantic error", "syntax error"]
    assert all(len(line.split()) >= 6 for line in lines[2:])  # four numbers after the edit's name
