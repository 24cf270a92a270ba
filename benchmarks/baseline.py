"""Before/after runs against another checkout of scmgc: what ``--baseline DIR`` of verify.py,
env.py and train.py share.

A measurement of either tree runs in a subprocess whose ``sys.path`` starts with that tree (the
editable install's finder comes after ``sys.path``, so the tree's own ``scmgc`` wins); the two
trees alternate run by run so that the machine's load hits both alike. The speed ratio is always
new speed / old speed (above 1: the new tree is faster), and its spread is the range of the
ratios of the runs taken side by side (old run i, then new run i).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def checkout_error(option: str, tree: Path) -> str | None:
    """The one-line error for a ``tree`` that is no scmgc checkout, or None."""
    if (tree / "scmgc" / "__init__.py").is_file():
        return None
    return (f"error: {option} {tree}: not a checkout of scmgc (no scmgc/__init__.py); "
            "make one with `git worktree add --detach DIR COMMIT`")


def tree_env(tree: Path) -> dict[str, str]:
    """The environment of a subprocess that imports scmgc from ``tree``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tree.resolve()), *filter(None, [env.get("PYTHONPATH")])])
    return env


def imported_scmgc(tree: Path) -> Path:
    """Where a subprocess with :func:`tree_env` imports scmgc from (to catch an install shadowing the tree)."""
    done = subprocess.run([sys.executable, "-c", "import scmgc; print(scmgc.__file__)"], env=tree_env(tree),
                          capture_output=True, text=True, cwd=tree, check=True)
    return Path(done.stdout.strip()).parent


def shadowing_error(tree: Path) -> str | None:
    """The one-line error when a subprocess meant for ``tree`` imports another scmgc, or None."""
    found = imported_scmgc(tree)
    if found == (tree / "scmgc").resolve():
        return None
    return f"error: a run in {tree} imports scmgc from {found}, not from {tree}"


def speed_ratio(old: list[float], new: list[float], *, times: bool) -> dict[str, float]:
    """New speed / old speed of the best runs, and the range over the side-by-side pairs.

    ``old`` and ``new`` are the runs in order, rates (steps/s) or, with ``times``, seconds."""
    def ratio(o: float, n: float) -> float:
        return o / n if times else n / o

    best_old, best_new = (min(old), min(new)) if times else (max(old), max(new))
    pairs = [ratio(o, n) for o, n in zip(old, new)]
    return {"ratio": round(ratio(best_old, best_new), 2), "ratio_min": round(min(pairs), 2),
            "ratio_max": round(max(pairs), 2)}


def spread(r: dict[str, float]) -> str:
    """``1.02 (0.95-1.10)``: the ratio of the best runs and the range of the paired ones."""
    return f"{r['ratio']:.2f} ({r['ratio_min']:.2f}-{r['ratio_max']:.2f})"
