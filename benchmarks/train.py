"""Training throughput: env steps per second of every algorithm (docs/benchmarks.md, "Training").

    python benchmarks/train.py [--spec specs/rware-tiny-2ag.scmg] [--env warehouse|model] [--envs 64]
                               [--quick] [--json out.json]

For each algorithm, a run of a fixed budget of env steps on the spec's env (``--env``, default
the warehouse env, rware's dynamics) with B copies;
the figure is env steps / wall time of the training loop (rollouts, updates, logging; the
env's and shield's construction excluded). The first row is the ceiling: the bare vector env
stepped with uniformly random actions. ``--shield`` adds shielded runs (building the shield of
a large model takes minutes: rware-tiny-2ag's has 767k states).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from scmgc.train import registry  # noqa: E402
from scmgc.train.config import resolve  # noqa: E402
from scmgc.train.trainer import Trainer, set_threads  # noqa: E402

#: Env steps per algorithm (every registered one is measured; the A2C family's updates are cheaper).
BUDGET = {"iac": 40960, "snac": 40960, "seac": 40960, "mappo-lag": 32768, "scpo": 32768}
DEFAULT_BUDGET = 32768


def env_ceiling(spec: Path, kind: str, envs: int, steps: int) -> float:
    from scmgc.envs import make_env

    env = make_env(spec, kind, envs)
    env.reset(seed=0)
    nvec = np.asarray(env.action_space.nvec)
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps // envs):
        env.step(rng.integers(0, nvec))
    return steps / (time.perf_counter() - start)


def measure(spec: Path, kind: str, algo: str, envs: int, steps: int, shield: bool, out: Path) -> dict:
    cfg = resolve(algo, {"steps": steps, "num_envs": envs, "shield": shield, "checkpoint_every": 10_000})
    trainer = Trainer.create(spec, algo, cfg, 0, out, kind)
    start = time.perf_counter()
    result = trainer.train()
    wall = time.perf_counter() - start
    return {"algo": algo, "shield": shield, "envs": envs, "env_steps": result.env_steps, "wall_s": round(wall, 2),
            "steps_per_s": round(result.env_steps / wall), "updates": result.updates}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", type=Path, default=Path("specs/rware-tiny-2ag.scmg"))
    ap.add_argument("--env", choices=("warehouse", "model"), default="warehouse")
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--shield", action="store_true", help="also measure shielded runs")
    ap.add_argument("--quick", action="store_true", help="a tenth of the budget (a smoke run)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    threads = set_threads(1)
    scale = 0.1 if args.quick else 1.0
    out = Path(tempfile.mkdtemp(prefix="scmgc-bench-train-"))
    rows = [{"algo": "env (random actions)", "shield": False, "envs": args.envs,
             "env_steps": int(20480 * scale), "steps_per_s": round(env_ceiling(args.spec, args.env, args.envs, int(20480 * scale)))}]
    try:
        for shield in ([False, True] if args.shield else [False]):
            for algo in registry.names():
                budget = BUDGET.get(algo, DEFAULT_BUDGET)
                rows.append(measure(args.spec, args.env, algo, args.envs, max(args.envs * 64, int(budget * scale)),
                                    shield, out))
    finally:
        shutil.rmtree(out, ignore_errors=True)
    print(f"spec {args.spec}, {args.env} env, B = {args.envs}, torch threads {threads}")
    print(f"{'algo':<22}{'shield':<8}{'env_steps':>10}{'steps/s':>10}")
    for r in rows:
        print(f"{r['algo']:<22}{'on' if r['shield'] else 'off':<8}{r['env_steps']:>10}{r['steps_per_s']:>10}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
