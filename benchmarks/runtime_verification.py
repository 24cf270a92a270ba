"""Runtime verification at scale (issue 17, item 4): `scmgc check SPEC --init SNAPSHOT --horizon k`
on the rware specs with 4, 6 and 8 robots, against PRISM-games on the same k-step model.

For every snapshot under benchmarks/rv_snapshots/<spec>/ and k in 1, 2, 3, 5, 10 it checks the spec's
safety property with its bound set by the horizon, `<<*>> Pmax=? [F collision]` under `--horizon
k` (= `F<=k`; the spec's own S1 is the k = 5 row), once with the embedded engine as `scmgc check`
runs it (the reduction it picked, the states it explored, the wall time of the whole call, spec
loading included, best of 3, and its CPU time), and once with PRISM-games on the k-step model of the same snapshot
(scmgc/passes/step_counter.py: the runtime model with a step counter that stops it after k steps),
under a time limit, at nice 10. A snapshot whose PRISM-games run timed out at some k is not run again at a
larger k (its k-step model only grows). Prints a markdown table (docs/benchmarks.md records it):

    .venv/bin/python benchmarks/runtime_verification.py                    # PRISM-games limit 120 s
    .venv/bin/python benchmarks/runtime_verification.py --prism-timeout 30 --horizons 3 5 10
    .venv/bin/python benchmarks/runtime_verification.py --no-prism         # seconds

Exit status 1 when an answer differs from PRISM-games' or takes more than 5 s.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SNAPSHOTS = REPO / "benchmarks" / "rv_snapshots"
SPECS = ("rware-small-4ag", "rware-medium-6ag", "rware-large-8ag")
#: The issue's k = 3, 5, 10, and 1, 2: k-step models small enough for PRISM-games to build.
HORIZONS = (1, 2, 3, 5, 10)
#: S1 (`<<*>> Pmax=? [F<=5 collision]`) with the bound --horizon gives it.
PROPERTY = "<<*>> Pmax=? [F collision]"
#: What issue 17 asks of every answer.
TIME_LIMIT_S = 5.0


def ours(spec: Path, snapshot: Path, k: int, repeats: int) -> tuple[float, str, int | None, float, float]:
    """(value, reduction, states explored, wall and CPU seconds: the best of ``repeats``) of
    `scmgc check` as the CLI runs it (spec loading included)."""
    from scmgc.pipeline import check_model

    wall = cpu = float("inf")
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        row = check_model(spec, snapshot=snapshot, horizon=k, texts=(PROPERTY,)).rows[0]
        wall, cpu = min(wall, time.perf_counter() - start), min(cpu, time.process_time() - start_cpu)
    return float(row.value), row.reduction or "none", row.reduction_states, wall, cpu


def k_step_model(spec: Path, snapshot: Path, k: int):
    """The runtime model `check` reads (snapshot, property bounded by k), stopped after k steps."""
    from scmgc.frontend import check
    from scmgc.passes import derive
    from scmgc.passes.runtime_snapshot import at_runtime
    from scmgc.passes.step_counter import with_step_counter
    from scmgc.pipeline import load_for_check
    from scmgc.property_selection import properties_from_text

    game, _, _ = load_for_check(spec, None, {})
    game = properties_from_text(spec, game, (PROPERTY,), {})
    game = at_runtime(derive(game, None), snapshot, k, check(spec, {}).warehouse)
    return with_step_counter(game, k)


def prism(spec: Path, snapshot: Path, k: int, timeout_s: float) -> tuple[float | None, int | None, float, str]:
    """(value, states, seconds, status) of PRISM-games on the k-step model; status "ok",
    "timeout" or the error."""
    from scmgc.backends.prism import write_prism
    from scmgc.diagnostics import SpecError
    from scmgc.engines.prism_games import check_with_prism_games, find_prism_games
    from scmgc.ir.printer import print_property

    game = k_step_model(spec, snapshot, k)
    with tempfile.TemporaryDirectory(prefix="scmgc-rv-") as tmp:
        model_path, _ = write_prism(game, Path(tmp))
        niced = Path(tmp) / "prism-games"  # the JVM yields to our timings and to the machine's other jobs
        niced.write_text(f'#!/bin/sh\nexec nice -n 10 "{find_prism_games()}" "$@"\n')
        niced.chmod(0o755)
        start = time.perf_counter()
        try:
            result = check_with_prism_games(model_path, [print_property(p) for p in game.properties],
                                            timeout_s=timeout_s, executable=niced)
        except SpecError as err:
            seconds = time.perf_counter() - start
            message = err.diagnostics[0].message
            return None, None, seconds, "timeout" if "ran past" in message else message
    seconds = time.perf_counter() - start
    prop = result.properties[0]
    if prop.unsupported:
        return None, result.model.states if result.model else None, seconds, prop.unsupported
    return float(prop.value), result.model.states if result.model else None, seconds, "ok"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--prism-timeout", type=float, default=120.0, help="PRISM-games' limit per model (s)")
    parser.add_argument("--no-prism", action="store_true", help="only the embedded engine")
    parser.add_argument("--horizons", type=int, nargs="+", default=list(HORIZONS))
    parser.add_argument("--repeats", type=int, default=3, help="our time: the best of N runs")
    parser.add_argument("--specs", nargs="+", default=list(SPECS))
    args = parser.parse_args()
    from scmgc.engines.prism_games import find_prism_games

    use_prism = not args.no_prism and find_prism_games() is not None
    print("| spec | snapshot | robots | k | reduction | states explored | our time (CPU) | PRISM-games states | "
          "PRISM-games time | our value | PRISM-games value | equal |")
    print("|---|---|---|---|---|---:|---:|---:|---:|---|---|---|")
    ok = True
    for name in args.specs:
        spec = REPO / "specs" / f"{name}.scmg"
        robots = int(name.rsplit("-", 1)[1].removesuffix("ag"))
        for snapshot in sorted((SNAPSHOTS / name).glob("*.json")):
            prism_gave_up = None
            for k in args.horizons:
                value, reduction, states, seconds, cpu = ours(spec, snapshot, k, args.repeats)
                ok &= seconds <= TIME_LIMIT_S
                theirs, their_states, their_seconds, status = None, None, None, "not run"
                if use_prism and prism_gave_up is None:
                    theirs, their_states, their_seconds, status = prism(spec, snapshot, k, args.prism_timeout)
                    if status == "timeout":
                        prism_gave_up = k
                elif prism_gave_up is not None:
                    status = f"not run (timed out at k={prism_gave_up})"
                equal = "" if theirs is None else ("yes" if theirs == value else "NO")
                ok &= equal != "NO"
                their_time = "" if their_seconds is None else (
                    f">{args.prism_timeout:.0f} s (timeout)" if status == "timeout" else f"{their_seconds:.1f} s")
                print(f"| {name} | {snapshot.stem} | {robots} | {k} | {reduction} | "
                      f"{'' if states is None else f'{states:,}'} | {seconds:.2f} s ({cpu:.2f} s) | "
                      f"{'' if their_states is None else f'{their_states:,}'} | {their_time or status} | "
                      f"{value:g} | {'' if theirs is None else f'{theirs:g}'} | {equal} |", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
