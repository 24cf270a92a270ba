"""Benchmark the warehouse env against rware 2.0.0, in one run (the warehouse rows of issue 7).

For rware-tiny-2ag and rware-small-4ag it measures, with random joint actions:

- rware's steps/s (``rware.warehouse.Warehouse``, the registered task's settings);
- the single warehouse env's steps/s (``make_warehouse_env(spec)``) and the ratio to rware;
- the vector env's agent-steps/s at B = 256 and 1024 and the ratio to rware's agent-steps/s;

and prints a verdict per target of issue 7: single env at least 5x rware, vector env at least
100x rware in agent-steps/s. Every figure is the best of ``--repeats`` timed runs, rware's and
ours interleaved in the same process, so a loaded machine slows both alike.

``--parity N`` instead runs the parity check of tests/test_rware_parity.py for N joint actions
per spec (the test runs 20,000 in all). ``--forbids`` instead times refined specs beside their
unrefined ones (:data:`FORBID_SPECS`): what the forbid rules cost the env, single and B = 256, in
env-steps per second of CPU time (``time.process_time``: a loaded machine distorts it less).

Usage::

    python benchmarks/env_warehouse.py                 # the table and verdicts
    python benchmarks/env_warehouse.py --quick         # seconds (smoke)
    python benchmarks/env_warehouse.py --parity 100000
    python benchmarks/env_warehouse.py --forbids

``warehouse_rows()`` is the function benchmarks/env.py calls for its warehouse rows.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
SPECS = {"rware-tiny-2ag": (1, 2), "rware-small-4ag": (2, 4)}  # spec -> rware's shelf_rows, agents
TARGET_SINGLE, TARGET_VECTOR = 5.0, 100.0
#: Refined specs (forbid rules) and the specs they were refined from.
FORBID_SPECS = {"examples/refinement/three_robots.refined.scmg": "examples/refinement/three_robots.scmg",
                "examples/refinement/small_warehouse.refined.scmg": "examples/refinement/small_warehouse.scmg"}


def _rware(shelf_rows: int, agents: int):
    import rware.warehouse as rw

    env = rw.Warehouse(3, 8, shelf_rows, agents, 0, 1, agents, None, 500, rw.RewardType.INDIVIDUAL)
    env.reset(seed=0)
    return env


def _rate(step, actions, resets=None) -> float:
    """Steps per second of ``step`` over ``actions`` (episodes restarted by ``resets``)."""
    t = time.perf_counter()
    for a in actions:
        if step(a) and resets is not None:
            resets()
    return len(actions) / (time.perf_counter() - t)


def warehouse_rows(steps: int = 3000, vector_steps: int = 100, batch_sizes=(256, 1024), repeats: int = 3) -> list[dict]:
    """One row per spec: rware's steps/s, the single env's and the vector env's agent-steps/s."""
    from scmgc.envs.warehouse import make_warehouse_env

    rows = []
    for name, (shelf_rows, agents) in SPECS.items():
        spec = REPO / "specs" / f"{name}.scmg"
        rng = np.random.default_rng(0)
        actions = rng.integers(0, 5, (steps, agents)).tolist()
        rw = _rware(shelf_rows, agents)
        ours = make_warehouse_env(spec)
        ours.reset(seed=0)
        vectors = {B: make_warehouse_env(spec, num_envs=B) for B in batch_sizes}
        batches = {B: rng.integers(0, 5, (vector_steps, B, agents)) for B in batch_sizes}
        best = {"rware": 0.0, "single": 0.0, **{B: 0.0 for B in batch_sizes}}
        for _ in range(repeats):  # interleaved, best of each
            best["rware"] = max(best["rware"], _rate(lambda a: rw.step(a)[2], actions, lambda: rw.reset()))
            best["single"] = max(best["single"], _rate(lambda a: ours.step(a)[3], actions, lambda: ours.reset()))
            for B, vec in vectors.items():
                vec.reset(seed=0)
                best[B] = max(best[B], _rate(vec.step, batches[B]) * B * agents)  # agent-steps/s
        row = {"spec": name, "agents": agents, "rware_steps_s": best["rware"], "single_steps_s": best["single"],
               "single_x": best["single"] / best["rware"]}
        for B in batch_sizes:
            row[f"vector{B}_agent_steps_s"] = best[B]
            row[f"vector{B}_x"] = best[B] / (best["rware"] * agents)
        rows.append(row)
    return rows


def forbid_rows(steps: int = 3000, vector_steps: int = 200, B: int = 256, repeats: int = 3) -> list[dict]:
    """Per spec of :data:`FORBID_SPECS` and its unrefined one: single and vector env-steps per CPU
    second under uniformly random actions (forbidden ones cancelled), best of ``repeats``: a fresh
    env's first pass over the actions (its first visits to states included), then a second pass
    of the same env (reset to the same seed; what a long training run sees)."""
    from scmgc.envs.warehouse import make_warehouse_env

    def cpu_rate(env, actions) -> float:
        env.reset(seed=0)
        t = time.process_time()
        for a in actions:
            env.step(a)
        return actions.shape[0] * (actions.shape[1] if actions.ndim == 3 else 1) / (time.process_time() - t)

    rows = []
    for refined, plain in FORBID_SPECS.items():
        for spec in (plain, refined):
            single = make_warehouse_env(REPO / spec)
            n, k = len(single.robots), len(single.sim.actions)
            rng = np.random.default_rng(0)
            runs = {"single": rng.integers(0, k, (steps, n)), f"vector{B}": rng.integers(0, k, (vector_steps, B, n))}
            row = {"spec": spec, "forbid_rules": len(single.sim.wh.forbids)}
            for name, actions in runs.items():
                best = [0.0, 0.0]
                for _ in range(repeats):
                    env = make_warehouse_env(REPO / spec, **({} if name == "single" else {"num_envs": B}))
                    first = cpu_rate(env, actions)
                    best = [max(best[0], first), max(best[1], cpu_rate(env, actions))]
                row[f"{name}_first_steps_s"], row[f"{name}_steps_s"] = best
            rows.append(row)
    return rows


def print_rows(rows: list[dict], batch_sizes=(256, 1024)) -> bool:
    """The table and one verdict line per target; True when every target is met."""
    header = ["spec", "rware steps/s", "single steps/s", "x rware"]
    for B in batch_sizes:
        header += [f"B={B} agent-steps/s", "x rware"]
    print("  ".join(f"{h:>18}" for h in header))
    ok = True
    for r in rows:
        cells = [r["spec"], f"{r['rware_steps_s']:,.0f}", f"{r['single_steps_s']:,.0f}", f"{r['single_x']:.1f}"]
        for B in batch_sizes:
            cells += [f"{r[f'vector{B}_agent_steps_s']:,.0f}", f"{r[f'vector{B}_x']:.0f}"]
        print("  ".join(f"{c:>18}" for c in cells))
    for r in rows:
        single = r["single_x"] >= TARGET_SINGLE
        vector = all(r[f"vector{B}_x"] >= TARGET_VECTOR for B in batch_sizes)
        ok &= single and vector
        ratios = ", ".join(f"B={B}: {r['vector%d_x' % B]:.0f}x" for B in batch_sizes)
        print(f"{r['spec']}: single env {r['single_x']:.1f}x rware (target {TARGET_SINGLE:g}x) "
              f"{'met' if single else 'NOT met'}; vector env {ratios} (target {TARGET_VECTOR:g}x) "
              f"{'met' if vector else 'NOT met'}")
    return ok


def parity(joint_actions: int) -> None:
    """tests/test_rware_parity.py's lockstep check, longer."""
    sys.path.insert(0, str(REPO / "tests"))
    from test_rware_parity import PARITY_SPECS, test_random_joint_actions_match_rware

    for name, (shelf_rows, shelf_columns, agents) in PARITY_SPECS.items():
        t = time.perf_counter()
        test_random_joint_actions_match_rware(name, shelf_rows, shelf_columns, agents, max(1, joint_actions // 20))
        print(f"{name}: {joint_actions:,} random joint actions equal rware's ({time.perf_counter() - t:.0f} s)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a seconds-long run (smoke)")
    ap.add_argument("--steps", type=int, default=3000, help="single-env steps per timed run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--parity", type=int, metavar="N", help="run the rware parity check for N joint actions per spec")
    ap.add_argument("--forbids", action="store_true", help="time refined specs beside their unrefined ones")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    if args.parity:
        parity(args.parity)
        return 0
    if args.forbids:
        rows = forbid_rows(200 if args.quick else args.steps, 10 if args.quick else 200, repeats=1 if args.quick else args.repeats)
        for r in rows:
            print(f"{r['spec']:<50} {r['forbid_rules']:>3} forbid rules; env-steps per CPU second, first pass / "
                  f"second: single {r['single_first_steps_s']:>6,.0f} / {r['single_steps_s']:>6,.0f}, "
                  f"B=256 {r['vector256_first_steps_s']:>7,.0f} / {r['vector256_steps_s']:>7,.0f}")
        if args.json:
            args.json.write_text(json.dumps(rows, indent=2))
        return 0
    batch_sizes = (16, 64) if args.quick else (256, 1024)
    rows = warehouse_rows(200 if args.quick else args.steps, 10 if args.quick else 100, batch_sizes,
                          1 if args.quick else args.repeats)
    ok = print_rows(rows, batch_sizes)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0 if ok or args.quick else 1


if __name__ == "__main__":
    sys.exit(main())
