"""Start-up stays light: what ``scmgc check`` (and deriving a model type) imports before it answers (issue 20 item 5).

Each case runs in a fresh interpreter and lists which of the heavy packages ended up in
``sys.modules``. Training (torch), the envs (gymnasium, pettingzoo), sweeps (ray), the emitters
(jinja2) and Storm must not be paid for by a ``check``; ``--help`` must not even load numpy.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
COINS = REPO.parent / "shared" / "reference" / "prism-games-tests" / "smgs" / "coins.prism"
HEAVY = ("torch", "gymnasium", "pettingzoo", "ray", "jinja2", "stormpy", "numpy", "scipy", "scipy.linalg", "lark")

#: (what runs, the heavy packages it may import; a check needs numpy, scipy and the PRISM parser)
CASES = {
    "import scmgc.cli": ("import scmgc.cli", ()),
    "scmgc check --help": ("from scmgc.cli import main\nmain(['check', '--help'], standalone_mode=False)", ()),
    "scmgc check a PRISM-games model": (
        f"from scmgc.cli import main\nmain(['check', {str(COINS)!r}, '-q'], standalone_mode=False)",
        ("numpy", "scipy", "scipy.linalg", "lark"),
    ),
    # get_pass imports the pass it is asked for first: deriving loads no checker (scipy)
    "derive the case study's mdp": (
        "from scmgc.models import load_spec\nload_spec('specs/paper-warehouse.scmg').game('mdp')", ("numpy", "lark"),
    ),
}


def imported(code: str) -> set[str]:
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))"
    run = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    return set(json.loads(run.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize("case", CASES)
def test_imports_only_what_the_command_needs(case: str) -> None:
    code, allowed = CASES[case]
    assert imported(code) <= set(allowed)
