"""Benchmark the online shield on rware's tasks (issue 17): set-up, throughput, safety.

Per spec (rware-tiny-2ag ... rware-large-19ag):

- ``setup_s`` / ``setup_mb``: building the online shield from the spec (load + lemma check +
  per-robot tables), in a fresh Python process: its wall time after imports and its peak RSS;
- ``plain/s``: the unshielded vector env's env steps/s (B copies, uniform random joint actions);
- ``shielded/s``: the shielded vector env's env steps/s as training drives it: agents choose in
  turn from their conditional masks (uniformly here), then the wrapper steps and computes the
  next masks; ``ratio`` = shielded / plain (issue 17: at least 0.5);
- ``cost``: the collision cost summed over the shielded steps timed and ``--safety-steps`` more
  (issue 17: 0), and ``steps`` how many shielded env steps that was.

Each rate is the best of ``--repeats`` runs, plain and shielded interleaved in one process, over
the process's CPU time (``time.process_time``): on a machine shared with other work, wall time
measures the neighbours as much as the code (``--wall`` uses it anyway).

Usage::

    python benchmarks/shield.py                          # the table, B = 256
    python benchmarks/shield.py --quick                  # seconds (smoke)
    python benchmarks/shield.py --safety-steps 1000000   # and a million shielded steps per spec
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
SPECS = ("rware-tiny-2ag", "rware-tiny-4ag", "rware-small-4ag", "rware-medium-6ag", "rware-large-8ag",
         "rware-large-19ag")
SETUP = """
import resource, sys, time
from pathlib import Path
from scmgc.frontend import load_game
from scmgc.shield.online import OnlineShield
t = time.perf_counter()
OnlineShield.of(load_game(Path(sys.argv[1])))
print(time.perf_counter() - t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def setup_cost(spec: Path) -> tuple[float, float]:
    """(seconds, peak MB) of building the online shield in a fresh process."""
    out = subprocess.run([sys.executable, "-c", SETUP, str(spec)], capture_output=True, text=True, check=True, cwd=REPO)
    seconds, mb = out.stdout.split()
    return float(seconds), float(mb)


def _in_turn(env, rng: np.random.Generator) -> np.ndarray:
    """Uniform random joint actions, agents choosing in turn under the online shield."""
    B, n = env.num_envs, len(env.unwrapped.robots)
    joint = np.zeros((B, n), np.int64)
    for k in range(n):
        mask = env.conditional_mask(k, joint)
        joint[:, k] = np.where(mask, rng.random(mask.shape), -1.0).argmax(axis=1)
    return joint


def measure(name: str, B: int, steps: int, repeats: int, safety_steps: int, clock=time.process_time) -> dict:
    from scmgc.envs import ShieldedVector, make_env
    from scmgc.frontend import load_game
    from scmgc.shield.online import OnlineShield

    path = REPO / "specs" / f"{name}.scmg"
    setup_s, setup_mb = setup_cost(path)
    plain = make_env(path, "warehouse", B)
    shielded = ShieldedVector(make_env(path, "warehouse", B), OnlineShield.of(load_game(path)))
    n = len(plain.unwrapped.robots)
    rng = np.random.default_rng(0)
    plain.reset(seed=0)
    shielded.reset(seed=0)
    best_plain = best_shielded = 0.0
    cost, done = 0.0, 0
    for _ in range(repeats):
        actions = rng.integers(0, 5, (steps, B, n))
        t = clock()
        for a in actions:
            plain.step(a)
        best_plain = max(best_plain, steps * B / (clock() - t))
        t = clock()
        for _ in range(steps):
            _, _, _, _, info = shielded.step(_in_turn(shielded, rng))
            cost += float(np.sum(info["cost"]["collision"]))
        best_shielded = max(best_shielded, steps * B / (clock() - t))
        done += steps * B
    while done < safety_steps:
        _, _, _, _, info = shielded.step(_in_turn(shielded, rng))
        cost += float(np.sum(info["cost"]["collision"]))
        done += B
    return {"spec": name, "robots": n, "setup_s": round(setup_s, 2), "setup_mb": round(setup_mb),
            "plain/s": round(best_plain), "shielded/s": round(best_shielded),
            "ratio": round(best_shielded / best_plain, 2), "steps": done, "cost": cost}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--steps", type=int, default=50, help="vector steps per timed run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--safety-steps", type=int, default=0, help="shielded env steps per spec in all (at least)")
    ap.add_argument("--specs", default=",".join(SPECS))
    ap.add_argument("--quick", action="store_true", help="two specs, few steps")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--wall", action="store_true", help="rates over wall-clock time, not CPU time")
    args = ap.parse_args(argv)
    specs = ["rware-tiny-2ag", "rware-large-19ag"] if args.quick else args.specs.split(",")
    steps, repeats = (5, 1) if args.quick else (args.steps, args.repeats)
    columns = ("spec", "robots", "setup_s", "setup_mb", "plain/s", "shielded/s", "ratio", "steps", "cost")
    clock = "wall-clock" if args.wall else "CPU"
    print(f"B = {args.batch}; env steps per {clock} second (copies x vector steps), best of {repeats}")
    print("  ".join(f"{c:>16}" if i == 0 else f"{c:>10}" for i, c in enumerate(columns)))
    rows = []
    for name in specs:
        row = measure(name, args.batch, steps, repeats, args.safety_steps,
                      time.perf_counter if args.wall else time.process_time)
        rows.append(row)
        print("  ".join(f"{row[c]:>16}" if i == 0 else f"{row[c]:>10}" for i, c in enumerate(columns)), flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    ok = all(r["ratio"] >= 0.5 and r["cost"] == 0 and r["setup_s"] <= 10 for r in rows)
    print("targets (set-up <= 10 s, shielded >= 0.5 x plain, cost 0):", "met" if ok else "NOT met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
