"""Where each robot loads, and what its loads deliver, at every checkpoint of warehouse runs.

    python benchmarks/load_trace.py --out docs/results/diagnosis/loads.csv RUN [RUN ...]
    python benchmarks/load_trace.py --out random.csv --random SPEC [SPEC ...]

Under absolute kinematics every shelf cell is a rack holding a shelf, and ``shelves N`` lets only
the first N of them (row-major) be requested: a robot may lift any of them, but one that is never
requested delivers nothing at a goal. Each checkpoint's policy acts, sampled as in training, for
one episode (``max_steps``) on each of ``--copies`` shielded copies of its run's warehouse env
(one shield built per spec); per robot and episode this counts loads of a requestable shelf, loads
of one never requested, deliveries (the robot's reward) and unloads on a goal that delivered
nothing (:func:`step_counts`), and names the cells it loads at most. ``--random``: the same for
a uniformly random policy over each robot's allowed actions (env and shield masks) on each SPEC.
Written: one CSV row per (run, checkpoint, robot), and a markdown table on stdout. Used by
docs/learning-diagnosis.md ("SCPO: why the seeds split").
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from scmgc.experiments.simulate import RandomActors
from scmgc.models import loaded
from scmgc.train import run_folder
from scmgc.train.collector import Collector, build_env, training_game
from scmgc.train.costs import cost_info
from scmgc.train.run_shield import build
from scmgc.train.saved_policy import load_policy

COLUMNS = ("run", "updates", "env_steps", "robot", "episodes", "requestable_loads", "unrequestable_loads",
           "deliveries", "empty_goal_unloads", "top_load_cells")


def base_env(env):
    while hasattr(env, "env"):
        env = env.env
    return env


def step_counts(tables, requestable: int, pos, load_before, load_after, delivered) -> dict[str, np.ndarray]:
    """What one absolute-kinematics step of B copies did, per robot ((n,) counts): ``pos`` (B, n)
    the cells where the step started (a load or an unload leaves the robot there), the loads
    before and after it, ``delivered`` (B, n) each robot's reward of the step (its deliveries)."""
    lifted, dropped, paid = load_after > load_before, load_after < load_before, delivered > 0
    wanted = tables.rack_of[pos] < requestable  # racks 0 .. requestable-1 hold the shelves requests draw from
    return {"requestable_loads": (lifted & wanted).sum(0), "unrequestable_loads": (lifted & ~wanted).sum(0),
            "deliveries": paid.sum(0), "empty_goal_unloads": (dropped & tables.goal_cell[pos] & ~paid).sum(0)}


def count(actors, spec, game, max_steps: int, guard, copies: int, seed: int) -> list[dict]:
    """One episode per copy under ``actors``, shielded by ``guard``; per robot, the means per
    episode of :func:`step_counts` and its three most frequent load cells."""
    env = build_env(spec, "warehouse", copies, True, max_steps, game=game, guard=guard)
    sim = base_env(env).sim
    costs = cost_info(game).names
    collector = Collector(env, len(costs), seed)
    robots = sim.robots
    totals = {k: np.zeros(len(robots), np.int64) for k in COLUMNS[5:9]}
    cells = [Counter() for _ in robots]
    with torch.no_grad():
        for _ in range(max_steps):
            pos, load = sim.state.pos.copy(), sim.state.load.copy()
            r = collector.rollout(actors, 1, costs)
            step = step_counts(sim.tables, sim.dynamics.requestable, pos, load, sim.state.load, r.rewards[0].numpy())
            for k, v in step.items():
                totals[k] += v
            for b, i in zip(*np.nonzero(sim.state.load > load)):
                c = int(pos[b, i])
                cells[i][(c % sim.tables.width, c // sim.tables.width)] += 1
    env.close()
    return [{"robot": robots[i], "episodes": copies,
             **{k: round(float(totals[k][i]) / copies, 2) for k in totals},
             "top_load_cells": " ".join(f"({x},{y}):{c / copies:.1f}" for (x, y), c in cells[i].most_common(3))}
            for i in range(len(robots))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--copies", type=int, default=64)
    parser.add_argument("--seed", type=int, default=12345, help="the sampling and env seed of every rollout")
    parser.add_argument("--updates", type=lambda v: [int(u) for u in v.split(",")],
                        help="these checkpoints (comma-separated update counts) of each run; default: all")
    parser.add_argument("--random", action="store_true", help="the arguments are specs, acted on by a random policy")
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN")
    args = parser.parse_args()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w", newline="") as f:  # a row at a time: a long trace keeps what it has counted
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        print("| " + " | ".join(COLUMNS) + " |\n|" + "---|" * len(COLUMNS))
        for row in rows_of(args):
            writer.writerow(row)
            f.flush()
            print("| " + " | ".join(str(row[c]) for c in COLUMNS) + " |", flush=True)


def rows_of(args):
    """The table's rows: per random-policy SPEC, or per run and checkpoint, one per robot."""
    if args.random:
        for path in args.runs:
            spec = loaded(path)
            game = training_game(spec)
            for row in count(RandomActors(), spec, game, 500, build(spec.path, game, "auto"), args.copies, args.seed):
                yield {"run": f"random/{path.stem}", "updates": 0, "env_steps": 0, **row}
        return
    guards: dict[str, object] = {}
    for run in args.runs:
        for updates in args.updates or run_folder.checkpoints(run):
            policy = load_policy(run, updates)
            key = str(policy.spec.path)
            if key not in guards:
                guards[key] = build(policy.spec.path, policy.game, policy.config.shield_kind)
            steps = updates * policy.config.rollout_length * policy.config.num_envs
            for row in count(policy.actors, policy.spec, policy.game, policy.config.max_steps, guards[key],
                             args.copies, args.seed):
                yield {"run": f"{run.parent.parent.name}/{run.name}", "updates": updates, "env_steps": steps, **row}


if __name__ == "__main__":
    main()
