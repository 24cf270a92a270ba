"""A trained shielded SCPO policy under the online shield, per rware spec (issue 17): its safety at scale.

Per spec: ``scmgc train SPEC --algo scpo`` briefly (shield on, ``--shield-kind auto``: the online
shield on rware), then the run's policy (:func:`scmgc.train.saved_policy.load_policy`) drives B
shielded copies for ``--policy-steps`` env steps, sampling as training does (agents in turn from
the shield's conditional masks, :meth:`scmgc.train.collector.Collector.rollout`). Reported:

- ``train_s``: the training command's wall time; ``steps``: shielded env steps of the policy;
- ``collision``: the collision cost summed over all of them (issue 17: 0);
- ``return``: the mean team return of the episodes finished in them (``episodes`` of them);
- ``steps/s``: policy + shield + env steps per CPU second of this process (networks included).

Usage::

    python benchmarks/shield_policy.py                                   # six specs, 1M steps each
    python benchmarks/shield_policy.py --specs rware-tiny-2ag --train-steps 2048 --policy-steps 20000
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parent.parent
SPECS = ("rware-tiny-2ag", "rware-tiny-4ag", "rware-small-4ag", "rware-medium-6ag", "rware-large-8ag",
         "rware-large-19ag")
#: Vector steps per rollout call: the collector keeps a rollout's tensors, so keep them few.
CHUNK = 16


def train(spec: Path, steps: int, envs: int, out: Path) -> tuple[Path, float]:
    """(run folder, wall seconds) of a brief shielded SCPO run of ``spec``."""
    t = time.perf_counter()
    # one torch thread: on a busy 2-core machine torch's thread pool spins against itself (30x slower)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-m", "scmgc", "train", str(spec), "--algo", "scpo", "--shield", "on",
                    "--steps", str(steps), "--envs", str(envs), "--seeds", "0", "--out", str(out), "-q"],
                   check=True, cwd=REPO, env=env)
    runs = [p for p in out.iterdir() if p.is_dir()]
    if len(runs) != 1:
        raise SystemExit(f"expected one run folder in {out}, found {len(runs)}")
    return runs[0], time.perf_counter() - t


def run_policy(run: Path, B: int, steps: int) -> dict:
    """Drive ``run``'s policy under the shield for at least ``steps`` env steps."""
    from scmgc.train.collector import Collector, build_env
    from scmgc.train.costs import cost_info
    from scmgc.train.saved_policy import load_policy

    policy = load_policy(run)
    cfg = policy.config
    costs = cost_info(policy.game, dict(cfg.cost_limit))
    env = build_env(policy.spec, policy.meta.env, B, True, cfg.max_steps, policy.game, cfg.shield_kind)
    if not getattr(env, "in_turn", False):
        raise SystemExit(f"{run}: the shield built is not the online one ({type(env.shield).__name__})")
    collector = Collector(env, len(costs.names), policy.meta.seed)
    collision = costs.names.index("collision")
    total_costs = np.zeros(len(costs.names))
    t = time.process_time()
    while collector.env_steps < steps:
        rollout = collector.rollout(policy.actors, CHUNK, costs.names)
        total_costs += rollout.costs.double().sum(dim=(0, 1, 3)).numpy()
    cpu = time.process_time() - t
    episodes = collector.drain()
    env.close()
    return {"steps": collector.env_steps, "collision": float(total_costs[collision]),
            "other_costs": {n: float(c) for n, c in zip(costs.names, total_costs) if n != "collision"},
            "episodes": len(episodes.returns),
            "return": round(float(np.mean(episodes.returns)), 3) if episodes.returns else None,
            "steps/s": round(collector.env_steps / cpu), "interventions": int(env.interventions)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--specs", default=",".join(SPECS))
    ap.add_argument("--train-steps", type=int, default=4096)
    ap.add_argument("--train-envs", type=int, default=16)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--policy-steps", type=int, default=1_000_000)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)  # as for training (train()): B = 256 is too small a batch to share out
    columns = ("spec", "train_s", "steps", "collision", "episodes", "return", "steps/s", "interventions")
    print(f"trained {args.train_steps} steps (--envs {args.train_envs}); policy under the online shield, "
          f"B = {args.batch}; steps/s per CPU second")
    print("  ".join(f"{c:>16}" if i == 0 else f"{c:>12}" for i, c in enumerate(columns)))
    rows = []
    for name in args.specs.split(","):
        with tempfile.TemporaryDirectory() as out:
            run, train_s = train(REPO / "specs" / f"{name}.scmg", args.train_steps, args.train_envs, Path(out))
            row = {"spec": name, "train_s": round(train_s), **run_policy(run, args.batch, args.policy_steps)}
        rows.append(row)
        print("  ".join(f"{row[c]!s:>16}" if i == 0 else f"{row[c]!s:>12}" for i, c in enumerate(columns)), flush=True)
        if args.json:  # after every spec: a long run stopped early keeps what it measured
            args.json.write_text(json.dumps(rows, indent=2))
    ok = all(r["collision"] == 0 for r in rows)
    print("target (collision cost 0 on every spec):", "met" if ok else "NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
