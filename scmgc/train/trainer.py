"""The training loop: builds the env, collector and algorithm, logs, checkpoints, resumes.

A run is a folder: ``run.json`` (spec, algorithm, env, seed, the resolved config), ``config.yaml``
(the same, documented), ``progress.csv`` (one row per log interval), ``checkpoints/``,
``summary.json`` at the end, and TensorBoard scalars in ``tb/`` when tensorboard is installed.
Ctrl-C or SIGTERM finishes the current update, writes a checkpoint and stops; ``resume`` continues
from the latest checkpoint exactly as if the run had not stopped.
"""

from __future__ import annotations

import csv
import json
import math
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from scmgc.diagnostics import SpecError
from scmgc.train import checkpoint
from scmgc.train.collector import Collector, CostInfo, build_env, cost_info
from scmgc.train.config import CommonConfig, render_yaml, resolve, to_plain

#: Rows of progress.csv come every this many env steps (at least one update apart).
LOG_EVERY_STEPS = 4096


def algorithm_class(algo: str):
    """The class implementing ``algo`` (imported on demand: each lives in its own module)."""
    if algo == "scpo":
        from scmgc.train.scpo import SCPO
        return SCPO
    if algo == "mappo-lag":
        from scmgc.train.mappo_lag import MAPPOLag
        return MAPPOLag
    if algo in ("iac", "snac", "seac"):
        from scmgc.train import iac, seac, snac
        return {"iac": iac.IAC, "snac": snac.SNAC, "seac": seac.SEAC}[algo]
    raise SpecError(f"unknown algorithm `{algo}`", hint="one of: scpo, mappo-lag, seac, snac, iac")


def set_threads(threads: int | None = None) -> int:
    """Torch's intra-op threads: ``threads``, else 1. The nets are small (64 wide): a second
    thread gains little and, on a loaded machine, its spin-waits make every op 20-50x slower."""
    n = threads or 1
    torch.set_num_threads(n)
    return n


@dataclass(frozen=True)
class RunResult:
    """What a finished (or interrupted) run reports."""

    run: Path
    updates: int
    env_steps: int
    mean_return: float
    mean_costs: dict[str, float]
    steps_per_second: float
    interrupted: bool


class _StopFlag:
    """Ctrl-C / SIGTERM set the flag; the loop checkpoints and stops after the current update."""

    def __init__(self):
        self.raised = False
        self._old: dict[int, Any] = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[sig] = signal.signal(sig, self._set)
            except ValueError:  # not the main thread: no handlers, the run just goes on
                pass
        return self

    def _set(self, signum, frame) -> None:
        self.raised = True

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


class Trainer:
    """One run of one algorithm with one seed (see the module docstring for the run folder)."""

    def __init__(self, spec: Path, algo: str, cfg: CommonConfig, seed: int, run: Path, env_kind: str = "model",
                 echo: Callable[[str], None] | None = None, progress_bar: bool = False):
        from scmgc.models import load

        self.spec, self.algo, self.cfg, self.seed, self.run = Path(spec), algo, cfg, int(seed), Path(run)
        self.env_kind, self.echo, self.progress_bar = env_kind, echo or (lambda s: None), progress_bar
        self.game = game = load(self.spec)
        self.costs: CostInfo = cost_info(game, dict(cfg.cost_limit))
        torch.manual_seed(self.seed)
        env = build_env(self.spec, env_kind, cfg.num_envs, cfg.shield, cfg.max_steps, game, cfg.shield_kind)
        self.collector = Collector(env, len(self.costs.names), self.seed)
        self.algorithm = algorithm_class(algo)(cfg, self.collector, self.costs)
        self.updates = 0
        self._rows_since: dict[str, list] = {"returns": [], "costs": []}
        self._episodes = 0
        self._tb = _tensorboard(self.run)

    @classmethod
    def create(cls, spec: Path, algo: str, cfg: CommonConfig, seed: int, out: Path, env_kind: str = "model",
               **kw) -> "Trainer":
        """A new run folder ``out/<spec>-<algo>-s<seed>`` (numbered when it exists)."""
        base = Path(out) / f"{Path(spec).stem}-{algo}-s{seed}"
        run, n = base, 1
        while run.exists():
            run, n = base.with_name(f"{base.name}-{n}"), n + 1
        run.mkdir(parents=True)
        meta = {"spec": str(spec), "algo": algo, "env": env_kind, "seed": seed, "config": to_plain(cfg)}
        (run / "run.json").write_text(json.dumps(meta, indent=2) + "\n")
        (run / "config.yaml").write_text(render_yaml(algo, cfg, f"scmgc train {spec} --algo {algo} (seed {seed})"))
        return cls(spec, algo, cfg, seed, run, env_kind, **kw)

    @classmethod
    def resume(cls, run: Path, **kw) -> "Trainer":
        """The run in folder ``run``, restored from its latest checkpoint."""
        meta = read_run(run)
        cfg = resolve(meta["algo"], meta["config"])
        trainer = cls(Path(meta["spec"]), meta["algo"], cfg, meta["seed"], run, meta["env"], **kw)
        trainer.load(checkpoint.load(run))
        return trainer

    # -- state -------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {"algorithm": self.algorithm.state_dict(), "collector": self.collector.state_dict(),
                "torch_rng": torch.get_rng_state(), "episodes": self._episodes,
                "pending": {k: list(v) for k, v in self._rows_since.items()}}

    def load(self, state: dict[str, Any]) -> None:
        self.algorithm.load_state_dict(state["algorithm"])
        self.collector.load_state_dict(state["collector"])
        torch.set_rng_state(state["torch_rng"])
        self.updates, self._episodes = state["updates"], state["episodes"]
        self._rows_since = {k: list(v) for k, v in state["pending"].items()}
        _truncate_progress(self.run / "progress.csv", self.updates)

    def save(self) -> Path:
        return checkpoint.save(self.run, self.updates, self.state_dict())

    # -- the loop ----------------------------------------------------------------------------
    def train(self) -> RunResult:
        cfg = self.cfg
        bar = _bar(cfg.steps, self.collector.env_steps) if self.progress_bar else None
        start, start_steps = time.perf_counter(), self.collector.env_steps
        last_row = self.collector.env_steps
        interrupted, sps = False, 0.0
        with _StopFlag() as stop:
            while self.collector.env_steps < cfg.steps:
                before = self.collector.env_steps
                stats = self.algorithm.iteration()
                self.updates += 1
                eps = self.collector.drain()
                self._episodes += len(eps.returns)
                self._rows_since["returns"] += eps.returns
                self._rows_since["costs"] += eps.costs
                sps = (self.collector.env_steps - start_steps) / max(1e-9, time.perf_counter() - start)
                done = self.collector.env_steps >= cfg.steps
                if self.collector.env_steps - last_row >= LOG_EVERY_STEPS or done:
                    row = self._row(stats, sps)
                    last_row = self.collector.env_steps
                    if bar is not None and not math.isnan(row["mean_return"]):  # NaN: no episode ended
                        bar.set_postfix_str(f"return {row['mean_return']:.3g} " + " ".join(
                            f"{n} {row[f'cost/{n}']:.3g}" for n in self.costs.names))
                if bar is not None:
                    bar.update(self.collector.env_steps - before)
                if cfg.verify_every and self.updates % cfg.verify_every == 0:
                    self._verify()
                if self.updates % cfg.checkpoint_every == 0 or done or stop.raised:
                    self.save()
                if stop.raised:
                    interrupted = True
                    break
        if bar is not None:
            bar.close()
        result = self._summary(sps, interrupted)
        if self._tb is not None:
            self._tb.close()
        return result

    def _verify(self) -> None:
        """Algorithm 1, line 14: the current policy verified; report in RUN/verify/ and verify.log."""
        from scmgc.train.verify_policy import format_checks, verify_trainer, write_report

        checks = verify_trainer(self, self.cfg.verify_episodes)
        write_report(self.run, self.updates, checks)
        text = format_checks(checks)
        with (self.run / "verify.log").open("a") as log:
            log.write(f"update {self.updates}\n{text}\n")
        self.echo(f"verify (update {self.updates}):\n{text}")

    def _row(self, stats: dict[str, float], sps: float) -> dict[str, Any]:
        returns, costs = self._rows_since["returns"], self._rows_since["costs"]
        row: dict[str, Any] = {"updates": self.updates, "env_steps": self.collector.env_steps,
                               "episodes": self._episodes,
                               "mean_return": float(np.mean(returns)) if returns else math.nan}
        for k, name in enumerate(self.costs.names):
            row[f"cost/{name}"] = float(np.mean([c[k] for c in costs])) if costs else math.nan
        row.update({k: float(v) for k, v in stats.items()})
        row["sps"] = round(sps, 1)
        self._rows_since = {"returns": [], "costs": []}
        _append_row(self.run / "progress.csv", row)
        if self._tb is not None:
            step = self.collector.env_steps
            if returns:
                self._tb.add_scalar("charts/episode_return", row["mean_return"], step)
                for name in self.costs.names:
                    self._tb.add_scalar(f"charts/episode_cost/{name}", row[f"cost/{name}"], step)
            self._tb.add_scalar("charts/SPS", sps, step)
            for k, v in stats.items():
                self._tb.add_scalar(k, v, step)
        self.echo(f"update {self.updates}  steps {self.collector.env_steps}  return {row['mean_return']:.4g}  "
                  + "  ".join(f"{n} {row[f'cost/{n}']:.4g}" for n in self.costs.names) + f"  {sps:.0f} steps/s")
        return row

    def _summary(self, sps: float, interrupted: bool) -> RunResult:
        rows = read_progress(self.run / "progress.csv")
        recent = [r for r in rows if not math.isnan(r["mean_return"])][-3:]
        mean_return = float(np.mean([r["mean_return"] for r in recent])) if recent else math.nan
        costs = {n: float(np.mean([r[f"cost/{n}"] for r in recent])) if recent else math.nan for n in self.costs.names}
        result = RunResult(self.run, self.updates, self.collector.env_steps, mean_return, costs, sps, interrupted)
        (self.run / "summary.json").write_text(json.dumps(
            {"updates": self.updates, "env_steps": self.collector.env_steps, "mean_return": mean_return,
             "mean_costs": costs, "steps_per_second": sps, "interrupted": interrupted}, indent=2) + "\n")
        return result


def read_run(run: Path) -> dict[str, Any]:
    path = Path(run) / "run.json"
    if not path.exists():
        raise SpecError(f"`{run}` is not a training run (it has no run.json)", hint="give a folder scmgc train made")
    return json.loads(path.read_text())


def _append_row(path: Path, row: dict[str, Any]) -> None:
    new = not path.exists()
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(row))
        if new:
            writer.writeheader()
        writer.writerow(row)


def read_progress(path: Path) -> list[dict[str, float]]:
    """progress.csv as rows of floats."""
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _truncate_progress(path: Path, updates: int) -> None:
    """Drop the rows a resumed run will write again (those after its checkpoint)."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    keep = lines[:1] + [ln for ln in lines[1:] if int(ln.split(",", 1)[0]) <= updates]
    path.write_text("".join(keep))


def _tensorboard(run: Path):
    """A TensorBoard writer when the tensorboard package is installed (it is optional), else None."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(str(run / "tb"))


def _bar(total: int, initial: int):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", unit_scale=True, dynamic_ncols=True)
