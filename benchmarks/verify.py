"""Benchmark the embedded verification engine against PRISM-games and Storm.

For each model it prints, side by side: states, transitions, and the wall time of

- ``embedded``: :func:`scmgc.verify.check` (what ``scmgc check`` runs: explore + every property),
  and :func:`scmgc.verify.explore` alone;
- ``PRISM-games``: ``check_with_prism_games`` on the emitted csg (only if ``find_prism_games()``
  finds it; otherwise the column says ``not found``, and ``skipped`` with ``--no-prism-games``);
- ``Storm``: ``check_with_storm`` (stormpy: parse + build + check) on the emitted ``mdp`` file,
  against the embedded engine on the same ``mdp`` game: the like-for-like pair;

and the ratios, then one verdict line per target of issue 3: at least 20x faster than
PRISM-games on the paper's CSG model, within 3x of Storm on the MDP target.

Models: the paper's two specs (``specs/paper-listing.scmg``, ``specs/paper-warehouse.scmg``) as
``csg`` and ``mdp``, then scaled families — the paper listing's grid game with 2, 3, 4 robots on
growing grids, and warehouses on rware's parametric layouts — grown in order of size until the
time budget (``--budget-s``) or memory (``--max-rss-mb``) runs out. Each measurement runs in its
own subprocess (this script with ``--worker``), killed past its timeout or memory limit, so one
slow model cannot hang the run. Times are the best of ``--repeats`` runs; a run longer than
``LARGE_RUN_S`` is not repeated (large models get one run).

Usage::

    python benchmarks/verify.py                 # full run, 600 s budget
    python benchmarks/verify.py --quick         # a seconds-long subset (the smoke test's)
    python benchmarks/verify.py --budget-s 1200 --json out.json
    python benchmarks/verify.py --zero-sum      # split-coalition csgs (benchmarks/csg_zero_sum.py)
    python benchmarks/verify.py --memory        # bytes per transition vs Storm (benchmarks/memory.py)
    python benchmarks/verify.py --case-studies  # PRISM-games' case studies, both tools (benchmarks/case_studies.py)
"""

from __future__ import annotations

import argparse
import datetime
import functools
import gc
import json
import math
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Iterator

REPO = Path(__file__).resolve().parent.parent
SPECS = REPO / "specs"

#: The reference figure of issue 3 (quoted from the issue; PRISM-games is not installed here).
QUOTED_PRISM_GAMES_S = 80.0
QUOTED_STATES, QUOTED_TRANSITIONS = 54_450, 1_300_000
TARGET_PRISM_GAMES_SPEEDUP = 20.0
TARGET_STORM_SLOWDOWN = 3.0
#: A measured run longer than this is not repeated.
LARGE_RUN_S = 10.0
#: Relative tolerance when comparing property values across engines.
VALUE_TOLERANCE = 1e-6
#: How often the runner samples a worker's memory.
POLL_S = 0.05


# ---------------------------------------------------------------------------------------------
# Models


@dataclass(frozen=True)
class BenchModel:
    """One benchmark model: a spec file, or spec text generated here."""

    name: str
    family: str
    model_types: tuple[str, ...]
    path: Path | None = None
    text: str | None = None
    #: A bound on the state count, to order a family by size and predict the next member's cost.
    size_hint: float = 1.0

    def spec_path(self, workdir: Path) -> Path:
        if self.path is not None:
            return self.path
        path = workdir / f"{self.name}.scmg"
        if not path.exists():
            path.write_text(self.text or "", encoding="utf-8")
        return path


def corner_starts(robots: int, width: int, height: int) -> list[tuple[int, int]]:
    """Distinct start cells: the corners first (the paper's robots start at opposite ones), then
    along the top row.

    >>> corner_starts(3, 11, 10)
    [(0, 0), (10, 9), (10, 0)]
    """
    cells = [(0, 0), (width - 1, height - 1), (width - 1, 0), (0, height - 1)]
    cells += [(x, 0) for x in range(1, width - 1)]
    unique = list(dict.fromkeys(cells))
    if robots > len(unique):
        raise ValueError(f"{robots} robots do not fit a {width}x{height} grid's border starts")
    return unique[:robots]


def grid_spec(robots: int, width: int, height: int, max_shelf: int) -> str:
    """The paper listing's grid game (specs/paper-listing.scmg) for any number of robots.

    Each robot moves up/down/left/right (never into a cell another robot stands on) or picks up /
    puts down a shelf; ``(2, 11, 10, 2)`` is the paper's model. Targets are the cells
    ``(0, height//2 - 1)`` and ``(0, height//2)``, as the paper's (0, 4), (0, 5)."""
    ids = range(1, robots + 1)
    starts = corner_starts(robots, width, height)
    targets = [(0, height // 2 - 1), (0, height // 2)]
    out = [f"scmg grid_{robots}r_{width}x{height}", "targets csg, mdp", "",
           f"const int max_shelf = {max_shelf};", ""]
    actions = ("up", "down", "left", "right", "pickup", "putdown")
    for i in ids:
        out += [f"player player{i}", f"  robot{i}, " + ", ".join(f"[{a}{i}]" for a in actions), "endplayer"]
    for i, (x0, y0) in zip(ids, starts):
        others = [j for j in ids if j != i]

        def free(dx: int, dy: int) -> str:
            return "".join(f" & !(r{i}_x{_offset(dx)} = r{j}_x & r{i}_y{_offset(dy)} = r{j}_y)" for j in others)

        out += [
            f"module robot{i}",
            f"  r{i}_x : [0..{width - 1}] init {x0};",
            f"  r{i}_y : [0..{height - 1}] init {y0};",
            f"  r{i}_shelf : [0..max_shelf] init 0;",
            f"  [up{i}] r{i}_y < {height - 1}{free(0, 1)} -> (r{i}_y' = r{i}_y + 1);",
            f"  [down{i}] r{i}_y > 0{free(0, -1)} -> (r{i}_y' = r{i}_y - 1);",
            f"  [left{i}] r{i}_x > 0{free(-1, 0)} -> (r{i}_x' = r{i}_x - 1);",
            f"  [right{i}] r{i}_x < {width - 1}{free(1, 0)} -> (r{i}_x' = r{i}_x + 1);",
            f"  [pickup{i}] r{i}_shelf < max_shelf -> (r{i}_shelf' = r{i}_shelf + 1);",
            f"  [putdown{i}] r{i}_shelf > 0 -> (r{i}_shelf' = r{i}_shelf - 1);",
            "endmodule",
        ]
    pairs = [(i, j) for i in ids for j in ids if i < j]
    out.append("formula collision = " + " | ".join(f"(r{i}_x = r{j}_x & r{i}_y = r{j}_y)" for i, j in pairs) + ";")
    reach = " | ".join(f"(r{i}_x = {x} & r{i}_y = {y} & r{i}_shelf = max_shelf)" for i in ids for x, y in targets)
    coalition = ", ".join(f"player{i}" for i in ids)
    out += [
        f'label "reach_target" = {reach};',
        'label "safe" = !collision;',
        'rewards "safety_violations"', "  collision : 1;", "endrewards",
        f'functional P1: <<{coalition}>> Pmax=? [F "reach_target"]',
        f'functional P2: <<{coalition}>> R{{"safety_violations"}}min=? [C]',
        f'functional P3: <<{coalition}>> Pmin=? [F "safe"]',
        f"safety S1: <<{coalition}>> Pmax=? [F collision]",
    ]
    return "\n".join(out) + "\n"


def _offset(d: int) -> str:
    return "" if d == 0 else f" + {d}" if d > 0 else f" - {-d}"


def warehouse_spec(robots: int, shelf_columns: int, column_height: int) -> str:
    """A paper-style warehouse (specs/paper-warehouse.scmg) on rware's parametric layout, with
    ``robots`` robots spread along the top corridor."""
    width = 3 * shelf_columns + 1
    xs = [round(k * (width - 1) / max(1, robots - 1)) for k in range(robots)]
    coalition = ", ".join(f"player{i}" for i in range(1, robots + 1))
    out = [f"scmg warehouse_{robots}r_c{shelf_columns}h{column_height}", "targets csg, mdp", "",
           f"layout wh = parametric(shelf_columns = {shelf_columns}, column_height = {column_height}, shelf_rows = 1)",
           "kinematics absolute"]
    out += [f"robot r{i} at ({x}, 0)" for i, x in enumerate(xs, 1)]
    out += [f"player player{i} = r{i}" for i in range(1, robots + 1)]
    out += [
        "shelves 2", "requests 2 uniform", "cost collision limit 0",
        "reward delivery(r) = delivered(r) : 1 individual", "discount 0.99",
        "label reach_target = any r: at(r, goal) and carrying(r)", "label safe = !collision",
        f"functional P1: <<{coalition}>> Pmax=? [F reach_target]",
        f'functional P2: <<{coalition}>> R{{"collision"}}min=? [C]',
        f"functional P3: <<{coalition}>> Pmin=? [F safe]",
        f"safety S1: <<{coalition}>> Pmax=? [F collision]",
        "model { keep position, load; drop requests }",
    ]
    return "\n".join(out) + "\n"


def paper_models() -> list[BenchModel]:
    return [
        BenchModel("paper-listing", "paper", ("csg", "mdp"), path=SPECS / "paper-listing.scmg"),
        BenchModel("paper-warehouse", "paper", ("csg", "mdp"), path=SPECS / "paper-warehouse.scmg"),
    ]


def grid_model(robots: int, width: int, height: int, max_shelf: int,
               model_types: tuple[str, ...] = ("csg", "mdp")) -> BenchModel:
    cells = width * height * (max_shelf + 1)
    return BenchModel(f"grid-{robots}r-{width}x{height}-s{max_shelf}", f"grid-{robots}r", model_types,
                      text=grid_spec(robots, width, height, max_shelf), size_hint=float(cells) ** robots)


def warehouse_model(robots: int, shelf_columns: int, column_height: int) -> BenchModel:
    free = (3 * shelf_columns + 1) * (column_height + 3)
    return BenchModel(f"warehouse-{robots}r-c{shelf_columns}h{column_height}", f"warehouse-{robots}r", ("csg", "mdp"),
                      text=warehouse_spec(robots, shelf_columns, column_height), size_hint=float(free * 3) ** robots)


def scaled_models() -> list[BenchModel]:
    """The scaled families, each in increasing size; the runner interleaves them by size."""
    grids = [grid_model(2, w, h, 2) for w, h in ((8, 7), (14, 13), (18, 17), (23, 22), (28, 27), (34, 33))]
    grids += [grid_model(3, w, h, 1) for w, h in ((3, 3), (4, 4), (5, 5), (6, 6), (7, 7), (8, 8))]
    grids += [grid_model(4, w, h, 1) for w, h in ((3, 2), (3, 3), (4, 3), (4, 4))]
    # shelf_columns 3, column_height 8 is rware's "tiny", the paper's layout (specs/paper-warehouse.scmg).
    warehouses = [warehouse_model(2, c, h) for c, h in ((5, 4), (5, 8), (7, 8), (9, 8), (11, 8), (13, 8))]
    warehouses += [warehouse_model(3, c, h) for c, h in ((3, 2), (3, 4), (3, 8), (5, 8))]
    return sorted(grids + warehouses, key=lambda m: m.size_hint)


def quick_models() -> list[BenchModel]:
    """Small enough for a smoke test: a few seconds of measurement, the rest is start-up."""
    return [grid_model(2, 5, 4, 2), grid_model(3, 3, 2, 1, ("mdp",))]


# ---------------------------------------------------------------------------------------------
# Worker: one measurement in its own process


@dataclass
class Measurement:
    """What one worker reports: model size, best wall times, property values, peak memory."""

    engine: str
    model_type: str
    states: int | None = None
    transitions: int | None = None
    choices: int | None = None
    #: Best wall time of the measured call (embedded: explore + all properties).
    time_s: float | None = None
    #: Embedded only: best wall time of explore alone.
    explore_s: float | None = None
    #: Front end (spec -> derived game IR), measured once, not part of ``time_s``.
    frontend_s: float | None = None
    repeats: int = 0
    values: dict[str, float | bool | None] = field(default_factory=dict)
    unsupported: dict[str, str] = field(default_factory=dict)
    rss_mb: float | None = None
    #: ``error: ...``, ``timeout after N s``, ``memory: ...``, ``not found`` or None.
    problem: str | None = None


def measure(spec: Path, engine: str, model_type: str, repeats: int, timeout_s: float, out: Measurement) -> None:
    """Run one engine on one model type of a spec, best of ``repeats`` (see ``LARGE_RUN_S``);
    fills ``out`` as it goes, so a failure shows how far it got (``frontend_s`` set or not)."""
    from scmgc.models import load
    from scmgc.passes import derive

    start = time.perf_counter()
    game = derive(load(spec, {}), model_type)
    out.frontend_s = time.perf_counter() - start
    if engine == "embedded":
        _measure_embedded(game, repeats, out)
    else:
        _measure_external(game, engine, repeats, timeout_s, out)


def _best_of(repeats: int, run) -> Iterator[float]:
    """Wall times of up to ``repeats`` calls of ``run``, stopping after one longer than LARGE_RUN_S."""
    for _ in range(max(1, repeats)):
        gc.collect()
        start = time.perf_counter()
        run()
        elapsed = time.perf_counter() - start
        yield elapsed
        if elapsed > LARGE_RUN_S:
            return


def _measure_embedded(game, repeats: int, out: Measurement) -> None:
    from scmgc.verify import check, explore

    results = []

    def run_check() -> None:
        results[:] = [check(game)]

    out.explore_s = min(_best_of(repeats, lambda: explore(game)))
    times = list(_best_of(repeats, run_check))
    out.time_s, out.repeats = min(times), len(times)
    result = results[0]
    out.states, out.transitions, out.choices = result.stats.states, result.stats.transitions, result.stats.choices
    for r in result.results:
        key = r.property.name or r.text
        out.values[key] = _plain(r.value)
        if r.unsupported is not None:
            out.unsupported[key] = r.unsupported


def _measure_external(game, engine: str, repeats: int, timeout_s: float, out: Measurement) -> None:
    from scmgc.backends.prism import write_prism
    from scmgc.engines import check_with_prism_games, check_with_storm, find_prism_games
    from scmgc.ir.printer import print_property

    if engine == "prism-games" and find_prism_games() is None:
        out.problem = "not found"
        return
    if engine == "storm":
        check_one = check_with_storm
    else:  # its JVM runs in a session of its own: let the adapter stop it in time
        check_one = functools.partial(check_with_prism_games, timeout_s=timeout_s)
    properties = [print_property(p) for p in game.properties]
    names = [p.name or print_property(p) for p in game.properties]
    results = []
    with tempfile.TemporaryDirectory(prefix="scmgc-bench-") as tmp:
        model_path, _ = write_prism(game, Path(tmp))

        def run() -> None:
            results[:] = [check_one(model_path, properties)]

        times = list(_best_of(repeats, run))
    out.time_s, out.repeats = min(times), len(times)
    result = results[0]
    if result.model is not None:
        out.states, out.transitions, out.choices = result.model.states, result.model.transitions, result.model.choices
    for name, p in zip(names, result.properties):
        out.values[name] = _plain(p.value)
        if p.unsupported is not None:
            out.unsupported[name] = p.unsupported


def worker_main(job: str) -> None:
    """``--worker JOB``: measure, then print the measurement as one JSON line."""
    import resource

    args = json.loads(job)
    out = Measurement(args["engine"], args["model_type"])
    try:
        measure(Path(args["spec"]), args["engine"], args["model_type"], args["repeats"], args["timeout_s"], out)
    except Exception as err:  # noqa: BLE001 - a failed model is a result of the benchmark, not a crash
        stage = "front end" if out.frontend_s is None else out.engine
        out.problem = f"error ({stage}): {_one_line(err)}"
    out.rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(asdict(out)))


def _plain(value) -> float | bool | None:
    """A property value as JSON can carry it (numpy scalars included)."""
    if value is None or isinstance(value, bool):
        return value
    return bool(value) if type(value).__name__ == "bool_" else float(value)


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) < 200 else text[:197] + "..."


def _json_value(value):
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    return value


# ---------------------------------------------------------------------------------------------
# Runner: a worker subprocess under a timeout and a memory limit


def process_tree(pid: int) -> list[int]:
    """A process and its descendants, from /proc (PRISM-games' JVM runs in a session of its own,
    out of reach of the worker's process group)."""
    tree, stack = [], [pid]
    while stack:
        p = stack.pop()
        tree.append(p)
        try:
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children") as children:
                    stack += [int(c) for c in children.read().split()]
        except (OSError, ValueError):
            continue
    return tree


def rss_mb(pids: list[int]) -> float:
    total = 0.0
    for p in pids:
        try:
            with open(f"/proc/{p}/status") as status:
                total += next((int(line.split()[1]) / 1024 for line in status if line.startswith("VmRSS:")), 0.0)
        except (OSError, ValueError):
            continue
    return total


def kill_tree(proc: subprocess.Popen) -> None:
    for p in reversed(process_tree(proc.pid)[1:]):
        try:
            os.kill(p, signal.SIGKILL)
        except ProcessLookupError:
            pass
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def run_worker(spec: Path, engine: str, model_type: str, repeats: int, timeout_s: float, timeout_reason: str,
               max_rss_mb: float, tree: Path = REPO) -> Measurement:
    """One measurement in a subprocess importing scmgc from ``tree``; killed (with its children)
    past ``timeout_s`` (set by ``timeout_reason``) or ``max_rss_mb``."""
    from baseline import tree_env

    job = json.dumps({"spec": str(spec), "engine": engine, "model_type": model_type, "repeats": repeats,
                      "timeout_s": timeout_s})
    # Files, not pipes: a chatty worker must not block on a full pipe while we only poll it.
    with tempfile.TemporaryFile("w+") as stdout, tempfile.TemporaryFile("w+") as stderr:
        proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--worker", job], cwd=tree,
                                env=tree_env(tree), stdout=stdout, stderr=stderr, text=True, start_new_session=True)
        start, peak, problem = time.monotonic(), 0.0, None
        try:
            while proc.poll() is None:
                peak = max(peak, rss_mb(process_tree(proc.pid)))
                if peak > max_rss_mb:
                    problem = f"memory: over {max_rss_mb:.0f} MB RSS, stopped"
                elif time.monotonic() - start > timeout_s:
                    problem = f"timeout after {timeout_s:.0f} s ({timeout_reason})"
                if problem:
                    break
                time.sleep(POLL_S)
        finally:  # also on Ctrl-C: never leave a worker (or its JVM) behind
            if proc.poll() is None:
                kill_tree(proc)
        if problem:
            return Measurement(engine, model_type, problem=problem, rss_mb=peak)
        stdout.seek(0)
        stderr.seek(0)
        out, err = stdout.read(), stderr.read().strip()
    lines = [line for line in out.splitlines() if line.startswith("{")]
    if proc.returncode != 0 or not lines:
        last = err.splitlines()[-1] if err else f"exit status {proc.returncode}"
        return Measurement(engine, model_type, problem=f"error: {_one_line(RuntimeError(last))}", rss_mb=peak)
    data = json.loads(lines[-1])
    data["rss_mb"] = max(data.get("rss_mb") or 0.0, peak)
    return Measurement(**data)


# ---------------------------------------------------------------------------------------------
# Plan: which measurements, in which order, within the budget


@dataclass
class Row:
    """One model at one model type, with each engine's measurement."""

    model: str
    family: str
    model_type: str
    embedded: Measurement
    external: Measurement | None  # PRISM-games for a csg, Storm for an mdp

    def wall_s(self) -> float:
        """Measured cost of the row (to predict the next family member's)."""
        return sum(m.time_s * max(1, m.repeats) + (m.explore_s or 0) * max(1, m.repeats)
                   for m in (self.embedded, self.external) if m is not None and m.time_s is not None)

    def failed(self) -> bool:
        return any(m is not None and is_failure(m.problem) for m in (self.embedded, self.external))


def is_failure(problem: str | None) -> bool:
    """A problem that stops a family growing (not an absent engine or a skipped measurement)."""
    return problem is not None and problem != "not found" and not problem.startswith("skipped")


EXTERNAL_FOR = {"csg": "prism-games", "mdp": "storm"}
#: The option that leaves PRISM-games out (its JVM takes seconds of CPU even on the quick models).
NO_PRISM_GAMES = "--no-prism-games"
#: Why a measurement's limit was what was left of the whole run's budget.
BUDGET_REST = "the budget's rest"


@dataclass
class Budget:
    total_s: float
    model_timeout_s: float
    started: float = field(default_factory=time.monotonic)

    def left(self) -> float:
        return self.total_s - (time.monotonic() - self.started)

    def timeout(self) -> tuple[float, str]:
        """The limit of the next measurement, and what sets it."""
        if self.left() < self.model_timeout_s:
            return max(1.0, self.left()), BUDGET_REST
        return self.model_timeout_s, "per-measurement limit"


def measure_model(model: BenchModel, workdir: Path, args: argparse.Namespace, budget: Budget,
                  prism_games_problem: str | None) -> Iterator[Row]:
    """``prism_games_problem``: why PRISM-games does not run (``not found``, ``skipped: ...``), or None."""
    spec = model.spec_path(workdir)
    for model_type in model.model_types:
        run = lambda engine: run_worker(spec, engine, model_type, args.repeats, *budget.timeout(), args.max_rss_mb)  # noqa: E731
        embedded = run("embedded")
        external_engine = EXTERNAL_FOR.get(model_type)
        if external_engine == "prism-games" and prism_games_problem is not None:
            external = Measurement(external_engine, model_type, problem=prism_games_problem)
        elif external_engine is None:
            external = None
        elif (embedded.problem or "").startswith("error (front end)"):
            external = Measurement(external_engine, model_type, problem="skipped: the front end failed")
        else:
            external = run(external_engine)
        yield Row(model.name, model.family, model_type, embedded, external)


def run_plan(models: list[BenchModel], scaled: list[BenchModel], args: argparse.Namespace,
             workdir: Path) -> tuple[list[Row], list[str]]:
    """Measure ``models`` (always), then grow the ``scaled`` families while budget and memory last.

    Returns the rows and one line per family saying why it stopped growing."""
    from scmgc.engines import find_prism_games

    budget = Budget(args.budget_s, args.model_timeout_s)
    prism_games = None if find_prism_games() is not None else "not found"
    if prism_games is None and args.no_prism_games:
        prism_games = f"skipped: {NO_PRISM_GAMES}"
    rows: list[Row] = []
    for model in models:
        for row in measure_model(model, workdir, args, budget, prism_games):
            rows.append(row)
            print_row(row, flush=True)
    last: dict[str, tuple[BenchModel, list[Row]]] = {}
    stopped: dict[str, str] = {}
    for model in scaled:
        if model.family in stopped:
            continue
        if budget.left() <= 5:
            stopped[model.family] = f"time budget ({args.budget_s:.0f} s) spent before {model.name}"
            continue
        if model.family in last:
            prev, prev_rows = last[model.family]
            growth = model.size_hint / prev.size_hint
            predicted_s = growth * sum(r.wall_s() for r in prev_rows)
            predicted_mb = growth * max(m.rss_mb or 0 for r in prev_rows for m in (r.embedded, r.external) if m)
            if predicted_s > budget.left():
                stopped[model.family] = (f"{model.name} would take ~{predicted_s:.0f} s, "
                                         f"{budget.left():.0f} s of the budget left")
                continue
            if predicted_mb > args.max_rss_mb:
                stopped[model.family] = f"{model.name} would need ~{predicted_mb / 1024:.1f} GB RSS " \
                                        f"(limit {args.max_rss_mb / 1024:.1f} GB)"
                continue
        model_rows = list(measure_model(model, workdir, args, budget, prism_games))
        for row in model_rows:
            rows.append(row)
            print_row(row, flush=True)
        last[model.family] = (model, model_rows)
        failed = [r for r in model_rows if r.failed()]
        if failed:
            problems = {m.problem for r in failed for m in (r.embedded, r.external) if m and is_failure(m.problem)}
            if all(p.endswith(f"({BUDGET_REST})") for p in problems):
                stopped[model.family] = f"time budget ({args.budget_s:.0f} s) ran out during {model.name}"
            else:
                stopped[model.family] = f"stopped at {model.name}: {'; '.join(sorted(problems))}"
    families = dict.fromkeys(m.family for m in scaled)
    notes = [f"{family}: {stopped.get(family, 'every size measured')}" for family in families]
    return rows, notes


# ---------------------------------------------------------------------------------------------
# Before/after: the same models measured with another checkout's scmgc (--baseline)


def baseline_models(quick: bool) -> list[BenchModel]:
    """The paper's two specs and a member of every scaled family that checks in seconds (the
    4-robot grid's mdp takes 30 s a run: its csg only); ``quick``: the smoke subset."""
    if quick:
        return quick_models()
    return paper_models() + [grid_model(2, 8, 7, 2), grid_model(3, 4, 4, 1), grid_model(4, 3, 2, 1, ("csg",)),
                             warehouse_model(2, 5, 4)]


def _differences(old: Measurement, new: Measurement) -> list[str]:
    """What differs between two measurements' models and values (empty: the same)."""
    out = [f"{key} {getattr(old, key)} -> {getattr(new, key)}" for key in ("states", "transitions", "choices")
           if getattr(old, key) != getattr(new, key)]
    keys = sorted(set(old.values) | set(new.values))
    out += [f"{k} {old.values.get(k)} -> {new.values.get(k)}" for k in keys
            if k not in old.values or k not in new.values or old.values[k] is None or new.values[k] is None
            or not _close(old.values[k], new.values[k])]
    return out + [f"{m.engine} {m.problem}" for m in (old, new) if m.problem]


def compare_trees(args: argparse.Namespace, workdir: Path) -> list[dict]:
    """Every baseline model and type, the embedded engine measured in the old and the new tree
    alternately ``args.repeats`` times (one run each, so the pairs are side by side), and Storm
    once per tree on the mdp rows (the emitted PRISM file: same model, same values)."""
    from baseline import speed_ratio

    rows = []
    for model in baseline_models(args.quick):
        spec = model.spec_path(workdir)
        for model_type in model.model_types:
            def run(engine: str, tree: Path) -> Measurement:
                return run_worker(spec, engine, model_type, 1, args.model_timeout_s, "per-measurement limit",
                                  args.max_rss_mb, tree)

            runs: dict[str, list[Measurement]] = {"old": [], "new": []}
            for _ in range(args.repeats):
                runs["old"].append(run("embedded", args.baseline))
                runs["new"].append(run("embedded", REPO))
            row = {"model": model.name, "model_type": model_type, "states": runs["new"][0].states,
                   "transitions": runs["new"][0].transitions,
                   "differences": sorted({d for o, n in zip(runs["old"], runs["new"]) for d in _differences(o, n)})}
            for key in ("time_s", "explore_s"):
                old, new = [m.__dict__[key] for m in runs["old"]], [m.__dict__[key] for m in runs["new"]]
                if None not in old + new:
                    row.update({f"old_{key}": min(old), f"new_{key}": min(new)})
                    row[f"{key}_ratio"] = speed_ratio(old, new, times=True)
            if model_type == "mdp":
                storm = {k: run("storm", tree) for k, tree in (("old", args.baseline), ("new", REPO))}
                row["storm_differences"] = _differences(storm["old"], storm["new"])
                row["storm_states"] = storm["new"].states
            row["runs"] = {k: [asdict(m) for m in v] for k, v in runs.items()}
            rows.append(row)
            print_tree_row(row)
    return rows


def print_tree_header(args: argparse.Namespace) -> None:
    print(f"# old = {args.baseline}, new = {REPO}; {args.repeats} alternating runs per tree and row; times are "
          "the best run; ratio = old time / new time, new speed / old speed (range over the side-by-side pairs)")
    print(f"{'model':28}  {'type':4}  {'states':>8}  {'transitions':>11}  {'old_s':>6}  {'new_s':>6}  "
          f"{'ratio':17}  {'old_explore':>11}  {'new_explore':>11}  {'ratio':17}  same", flush=True)


def print_tree_row(row: dict) -> None:
    from baseline import spread

    def cells(key: str) -> list[str]:
        if f"old_{key}" not in row:
            return ["-", "-", "-"]
        return [f"{row[f'old_{key}']:.2f}", f"{row[f'new_{key}']:.2f}", spread(row[f"{key}_ratio"])]

    (old_s, new_s, ratio_s), (old_x, new_x, ratio_x) = cells("time_s"), cells("explore_s")
    problems = row["differences"] + [f"storm: {d}" for d in row.get("storm_differences", [])]
    same = ("yes" + (" (Storm too)" if "storm_differences" in row else "")) if not problems \
        else "NO: " + "; ".join(problems)
    print(f"{row['model']:28}  {row['model_type']:4}  {row['states'] or '-':>8}  {row['transitions'] or '-':>11}  "
          f"{old_s:>6}  {new_s:>6}  {ratio_s:17}  {old_x:>11}  {new_x:>11}  {ratio_x:17}  {same}", flush=True)


# ---------------------------------------------------------------------------------------------
# Report

COLUMNS = ("model", "type", "states", "transitions", "embedded_s", "explore_s", "prism_games_s", "storm_s",
           "pg/emb", "emb/storm", "storm_size", "values", "rss_mb")


def _fmt_s(m: Measurement | None) -> str:
    if m is None:
        return "-"
    if m.problem:
        return m.problem if m.problem == "not found" else m.problem.split()[0].rstrip(":")
    return f"{m.time_s:.2f}"


def ratio(numerator: Measurement | None, denominator: Measurement | None) -> float | None:
    if not numerator or not denominator or numerator.time_s is None or denominator.time_s is None:
        return None
    return numerator.time_s / denominator.time_s if denominator.time_s > 0 else None


def same_size(a: Measurement, b: Measurement | None) -> bool | None:
    if b is None or a.states is None or b.states is None:
        return None
    return (a.states, a.transitions) == (b.states, b.transitions)


def values_agree(a: Measurement, b: Measurement | None) -> bool | None:
    """Whether every property both engines valued has the same value (within VALUE_TOLERANCE)."""
    if b is None or a.problem or b.problem:
        return None
    pairs = [(a.values[k], b.values[k]) for k in a.values
             if k in b.values and a.values[k] is not None and b.values[k] is not None]
    if not pairs:
        return None
    return all(_close(x, y) for x, y in pairs)


def _close(x, y) -> bool:
    if isinstance(x, bool) or isinstance(y, bool):
        return bool(x) == bool(y)
    if math.isinf(x) or math.isinf(y):
        return x == y
    return abs(x - y) <= VALUE_TOLERANCE * max(1.0, abs(x), abs(y))


def row_cells(row: Row) -> tuple[str, ...]:
    e, x = row.embedded, row.external
    pg = x if x is not None and x.engine == "prism-games" else None
    storm = x if x is not None and x.engine == "storm" else None
    size = same_size(e, storm)
    agree = values_agree(e, x)
    pg_ratio, storm_ratio = ratio(pg, e), ratio(e, storm)
    rss = max((m.rss_mb or 0) for m in (e, x) if m)
    return (
        row.model, row.model_type,
        "-" if e.states is None else str(e.states),
        "-" if e.transitions is None else str(e.transitions),
        _fmt_s(e), "-" if e.explore_s is None else f"{e.explore_s:.2f}",
        _fmt_s(pg) if row.model_type == "csg" else "-", _fmt_s(storm),
        "-" if pg_ratio is None else f"{pg_ratio:.1f}x",
        "-" if storm_ratio is None else f"{storm_ratio:.2f}x",
        {None: "-", True: "same", False: f"DIFFERS ({storm.states if storm else '?'}, "
                                          f"{storm.transitions if storm else '?'})"}[size],
        {None: "-", True: "agree", False: "DIFFER"}[agree],
        f"{rss:.0f}",
    )


#: Column widths: a value wider than its column shifts the rest of its line, never truncates.
WIDTHS = tuple(max(len(c), w) for c, w in zip(COLUMNS, (28, 4, 8, 11, 10, 9, 13, 7, 6, 9, 10, 6, 6)))


def print_header() -> None:
    print("  ".join(f"{c:<{w}}" for c, w in zip(COLUMNS, WIDTHS)).rstrip(), flush=True)


def print_row(row: Row, flush: bool = False) -> None:
    print("  ".join(f"{c:<{w}}" for c, w in zip(row_cells(row), WIDTHS)).rstrip(), flush=flush)
    for m in (row.embedded, row.external):
        if m is not None and m.problem and m.problem != "not found":
            print(f"    {m.engine} [{row.model_type}]: {m.problem}", flush=flush)


def verdicts(rows: list[Row]) -> list[str]:
    """One line per target of issue 3."""
    lines = []
    paper_csg = next((r for r in rows if r.model == "paper-listing" and r.model_type == "csg"), None)
    if paper_csg is None or paper_csg.embedded.time_s is None:
        why = "not in this run" if paper_csg is None else f"embedded: {paper_csg.embedded.problem}"
        lines.append(f"target 1 (>= 20x faster than PRISM-games, paper CSG): NOT MEASURED ({why})")
    else:
        e = paper_csg.embedded
        pg = paper_csg.external
        if pg is not None and pg.time_s is not None:
            speedup, source = pg.time_s / e.time_s, f"PRISM-games measured {pg.time_s:.1f} s"
        else:
            speedup = QUOTED_PRISM_GAMES_S / e.time_s
            source = (f"PRISM-games {QUOTED_PRISM_GAMES_S:.0f} s QUOTED from issue 3 for its "
                      f"{QUOTED_STATES:,}-state, ~1.3 M-transition model, not measured here")
        same = e.states == QUOTED_STATES and abs((e.transitions or 0) - QUOTED_TRANSITIONS) < 0.05 * QUOTED_TRANSITIONS
        lines.append(
            f"target 1 (>= {TARGET_PRISM_GAMES_SPEEDUP:.0f}x faster than PRISM-games, paper CSG): "
            f"embedded {e.time_s:.2f} s on {e.states:,} states / {e.transitions:,} transitions"
            f"{'' if same else ' (NOT the size of the quoted model)'}; {source}: {speedup:.1f}x -> "
            f"{'MET' if speedup >= TARGET_PRISM_GAMES_SPEEDUP else 'NOT MET'}")
    pairs = [(r, ratio(r.embedded, r.external)) for r in rows if r.model_type == "mdp"]
    pairs = [(r, q) for r, q in pairs if q is not None]
    if not pairs:
        lines.append("target 2 (within 3x of Storm, mdp target): NOT MEASURED")
    else:
        worst_row, worst = max(pairs, key=lambda p: p[1])
        paper = [f"{r.model} {q:.2f}x" for r, q in pairs if r.family == "paper"]
        failing = [r.model for r, q in pairs if q > TARGET_STORM_SLOWDOWN]
        lines.append(
            f"target 2 (embedded within {TARGET_STORM_SLOWDOWN:.0f}x of Storm, mdp target; embedded/Storm wall): "
            f"{', '.join(paper) or 'paper models not measured'}; worst {worst:.2f}x ({worst_row.model}) over "
            f"{len(pairs)} models -> "
            + ("MET on every model" if not failing else f"NOT MET on {len(failing)}: {', '.join(failing)}"))
    mismatched = [r.model for r in rows if r.model_type == "mdp" and same_size(r.embedded, r.external) is False]
    if mismatched:
        lines.append(f"BUG: embedded and Storm build different mdp state spaces for {', '.join(mismatched)}")
    by_type = {(r.model, r.model_type): r.embedded for r in rows if r.embedded.states is not None}
    pairs_csg_mdp = [(model, by_type[model, "csg"], m) for (model, t), m in by_type.items()
                     if t == "mdp" and (model, "csg") in by_type]
    # to-mdp turns each joint move into one transition, and every property's coalition is all players.
    if split := [model for model, csg, mdp in pairs_csg_mdp if not same_size(csg, mdp)]:
        lines.append(f"BUG: the csg and its mdp differ in size for {', '.join(split)}")
    if split := [model for model, csg, mdp in pairs_csg_mdp if values_agree(csg, mdp) is False]:
        lines.append(f"BUG: the embedded engine's csg and mdp values differ for {', '.join(split)}")
    differ = [f"{r.model} [{r.model_type}]" for r in rows if values_agree(r.embedded, r.external) is False]
    if differ:
        lines.append(f"BUG: embedded and external engine values differ for {', '.join(differ)}")
    return lines


def markdown(rows: list[Row], notes: list[str], verdict_lines: list[str]) -> str:
    """The printed report as Markdown: one table row per model and type, then notes and verdicts."""
    out = ["| " + " | ".join(COLUMNS) + " |", "|" + "|".join("---" for _ in COLUMNS) + "|"]
    out += ["| " + " | ".join(cell.replace("|", "/") for cell in row_cells(row)) + " |" for row in rows]
    problems = [f"- {row.model} [{row.model_type}] {m.engine}: {m.problem}" for row in rows
                for m in (row.embedded, row.external) if m is not None and is_failure(m.problem)]
    out += ["", *problems, *(f"- {note}" for note in notes), "", *(f"- {line}" for line in verdict_lines)]
    return "\n".join(out) + "\n"


def machine() -> dict[str, str | int]:
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as info:
            cpu = next((line.split(":", 1)[1].strip() for line in info if line.startswith("model name")), cpu)
    except OSError:
        pass
    return {"nproc": os.cpu_count() or 0, "cpu": cpu, "python": platform.python_version(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a seconds-long subset (small generated models)")
    parser.add_argument("--budget-s", type=float, default=600.0, help="total time budget (default 600)")
    parser.add_argument("--model-timeout-s", type=float, default=300.0,
                        help="limit for one measurement subprocess (default 300; never past the budget)")
    parser.add_argument("--max-rss-mb", type=float, default=8000.0,
                        help="memory limit of one measurement; a family stops growing past it (default 8000)")
    parser.add_argument("--repeats", type=int, default=None,
                        help=f"best of N runs (default 3, 1 with --quick; runs longer than {LARGE_RUN_S:.0f} s "
                             "are not repeated)")
    parser.add_argument("--json", type=Path, help="write every measurement and the verdicts here")
    parser.add_argument("--markdown", type=Path, help="write the table, family notes and verdicts as Markdown "
                                                      "(for docs/benchmarks.md)")
    parser.add_argument("--zero-sum", action="store_true",
                        help="zero-sum csgs with split coalitions instead (the grid-crossing family, 256 to "
                             "104,976 states; with --quick the smallest only)")
    parser.add_argument("--memory", action="store_true",
                        help="bytes per transition of the built model, embedded vs Storm, on the mdp grid family "
                             "(benchmarks/memory.py; with --quick the smallest only)")
    parser.add_argument("--sound", action="store_true",
                        help="plain vs --sound checking time side by side (benchmarks/sound.py: the grid crossing, "
                             "case studies, the paper's csg, the rware-tiny-2ag mdp with Storm's sound mode; "
                             "with --quick the first three)")
    parser.add_argument("--sound-grid", action="store_true",
                        help="--sound --precision 1e-9 on the grid crossing, 256 to 104,976 states, wall and CPU "
                             "seconds and the interval (benchmarks/sound.py; with --quick up to 4,096 states)")
    parser.add_argument("--case-studies", action="store_true",
                        help="PRISM-games' own smg and csg case studies (prism-examples' auto scripts), PRISM-games "
                             "and `scmgc check` each timed as a user runs it, with the ratio and both values "
                             "(benchmarks/case_studies.py; with --quick two small cases, start-up timed once)")
    parser.add_argument("--examples", type=Path,
                        help="with --case-studies: PRISM-games' prism-examples folder (default: beside prism-games)")
    parser.add_argument("--cases", metavar="NAMES",
                        help="with --case-studies or --sound: only the cases (models) whose name contains one of "
                             "these (comma-separated), e.g. mdsm,aloha or 'rware-tiny-2ag mdp'")
    parser.add_argument("--case-timeout-s", type=float, default=600.0,
                        help="with --case-studies: the most one tool may take on one case (default 600)")
    parser.add_argument("--baseline", type=Path, metavar="DIR",
                        help="before/after: measure the paper's and a few scaled models with this tree's scmgc and "
                             "DIR's, alternately (--repeats runs each, default 3), and compare states, transitions, "
                             "values and times (with --quick the smoke subset)")
    parser.add_argument(NO_PRISM_GAMES, action="store_true",
                        help="leave PRISM-games out where it is installed: its column reads `skipped` (the "
                             "default run and --zero-sum; a smoke run that reads no PRISM-games figure)")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker_main(args.worker)
        return 0
    if args.memory:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import memory

        rows = memory.measure(memory.QUICK_MEMBERS if args.quick else memory.MEMBERS)
        memory.print_rows(rows)
        if args.json:
            args.json.write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
        return 0
    if args.case_studies:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import case_studies

        return case_studies.main(args.quick, args.examples, args.case_timeout_s, args.json, args.markdown, args.cases)
    if args.sound:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import sound

        print(sound.header(), flush=True)
        rows = sound.run(sound.selected(sound.QUICK if args.quick else sound.MODELS, args.cases),
                         lambda line: print(line, flush=True))
        if args.json:
            args.json.write_text(json.dumps(rows, indent=2, default=str) + "\n", encoding="utf-8")
        return 0
    if args.sound_grid:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import sound

        print("  N  states explore_s property                               precision   wall_s    cpu_s  interval",
              flush=True)
        rows = sound.grid_family(sound.GRID_SIZES[:3] if args.quick else sound.GRID_SIZES,
                                 echo=lambda line: print(line, flush=True))
        if args.json:
            args.json.write_text(json.dumps(rows, indent=2, default=str) + "\n", encoding="utf-8")
        return 0
    if args.zero_sum:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import csg_zero_sum

        csg_zero_sum.print_header()
        rows = csg_zero_sum.run(csg_zero_sum.QUICK_SIZES if args.quick else csg_zero_sum.SIZES, csg_zero_sum.print_row,
                                prism_games=not args.no_prism_games)
        if args.json:
            args.json.write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
        return 0
    if args.baseline is not None:
        return baseline_main(args)
    if args.repeats is None:
        args.repeats = 1 if args.quick else 3
    info = machine()
    print(f"# scmgc verification benchmark, {info['date']}, {info['nproc']} CPUs ({info['cpu']}), "
          f"budget {args.budget_s:.0f} s, best of {args.repeats}", flush=True)
    print("# embedded_s: explore + all properties; explore_s: explore alone; storm_s: parse + build + check "
          "of the emitted mdp file; pg/emb = PRISM-games/embedded; emb/storm = embedded/Storm", flush=True)
    print_header()
    models, scaled = (quick_models(), []) if args.quick else (paper_models(), scaled_models())
    with tempfile.TemporaryDirectory(prefix="scmgc-bench-specs-") as tmp:
        rows, notes = run_plan(models, scaled, args, Path(tmp))
    for note in notes:
        print(f"# {note}")
    lines = verdicts(rows)
    for line in lines:
        print(line)
    if args.markdown:
        args.markdown.write_text(markdown(rows, notes, lines), encoding="utf-8")
    if args.json:
        payload = {
            "machine": info, "command": " ".join(["python benchmarks/verify.py", *(sys.argv[1:] if argv is None else argv)]),
            "columns": COLUMNS, "families": notes, "verdicts": lines,
            "rows": [{"model": r.model, "family": r.family, "model_type": r.model_type,
                      "cells": dict(zip(COLUMNS, row_cells(r))),
                      "embedded": _jsonable(r.embedded), "external": _jsonable(r.external)} for r in rows],
        }
        args.json.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
    return 0


def baseline_main(args: argparse.Namespace) -> int:
    """``--baseline DIR``: the before/after table (and ``--json``), exit 2 for a DIR that is no checkout."""
    from baseline import checkout_error, shadowing_error

    for tree, option in ((args.baseline, "--baseline"), (REPO, "this tree")):
        if error := checkout_error(option, tree) or shadowing_error(tree):
            print(error, file=sys.stderr)
            return 2
    args.repeats = args.repeats or 3
    info = machine()
    print(f"# scmgc verification before/after, {info['date']}, {info['nproc']} CPUs ({info['cpu']}), "
          f"load average {os.getloadavg()[0]:.1f}", flush=True)
    print_tree_header(args)
    with tempfile.TemporaryDirectory(prefix="scmgc-bench-specs-") as tmp:
        rows = compare_trees(args, Path(tmp))
    if args.json:
        args.json.write_text(json.dumps({"machine": info, "baseline": str(args.baseline), "rows": rows},
                                        indent=2, default=str) + "\n", encoding="utf-8")
    return 0


def _jsonable(m: Measurement | None) -> dict | None:
    if m is None:
        return None
    data = asdict(m)
    data["values"] = {k: _json_value(v) for k, v in m.values.items()}
    return data


if __name__ == "__main__":
    sys.exit(main())
