"""Runtime verification at scale (issue 17, item 4): `scmgc check SPEC --init SNAPSHOT --horizon k`
on the rware specs with 4, 6 and 8 robots, against PRISM-games on the same k-step model.

For every snapshot under benchmarks/rv_snapshots/<spec>/ and k in 1, 2, 3, 5, 10 it checks the
spec's two properties with their bounds set by the horizon — the safety property S1 as `<<*>>
Pmax=? [F collision]` and the functional F1 as `<<*>> Pmax=? [F loaded_at_goal]`, under
`--horizon k` both `F<=k` (the spec's own S1 is `F<=5`: the k = 5 rows) — once with the embedded
engine as `scmgc check` runs it (the reduction it picked and the states it explored for each, the
wall time of the whole call in a warm process, spec loading included, best of 3, and its CPU
time), and once with
PRISM-games on the k-step model of the same snapshot (scmgc/passes/step_counter.py: the runtime
model with a step counter that stops it after k steps), under a time limit, at nice 10. A
snapshot whose PRISM-games run timed out at some k is not run again at a larger k (its k-step
model only grows). Prints a markdown table (docs/benchmarks.md records it):

    .venv/bin/python benchmarks/runtime_verification.py --prism-timeout 60   # about 15 minutes
    .venv/bin/python benchmarks/runtime_verification.py --prism-timeout 30 --horizons 3 5 10
    .venv/bin/python benchmarks/runtime_verification.py --no-prism           # seconds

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
#: S1 (`<<*>> Pmax=? [F<=5 collision]`) and F1 with the bound --horizon gives them.
PROPERTIES = ("<<*>> Pmax=? [F collision]", "<<*>> Pmax=? [F loaded_at_goal]")
#: What issue 17 asks of every answer.
TIME_LIMIT_S = 5.0


def ours(spec: Path, snapshot: Path, k: int, repeats: int) -> tuple[list, float, float]:
    """(the report's rows, wall and CPU seconds: the best of ``repeats``) of `scmgc check` as the
    CLI runs it (spec loading included)."""
    from scmgc.pipeline import check_model

    wall = cpu = float("inf")
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        rows = check_model(spec, snapshot=snapshot, horizon=k, texts=PROPERTIES).rows
        wall, cpu = min(wall, time.perf_counter() - start), min(cpu, time.process_time() - start_cpu)
    return list(rows), wall, cpu


def k_step_model(spec: Path, snapshot: Path, k: int):
    """The runtime model `check` reads (snapshot, property bounded by k), stopped after k steps."""
    from scmgc.frontend import check
    from scmgc.passes import derive
    from scmgc.passes.runtime_snapshot import at_runtime
    from scmgc.passes.step_counter import with_step_counter
    from scmgc.pipeline import load_for_check
    from scmgc.property_selection import properties_from_text

    game, _, _ = load_for_check(spec, None, {})
    game = properties_from_text(spec, game, PROPERTIES, {})
    game = at_runtime(derive(game, None), snapshot, k, check(spec, {}).warehouse)
    return with_step_counter(game, k)


def prism(spec: Path, snapshot: Path, k: int, timeout_s: float) -> tuple[list | None, int | None, float, str]:
    """(values, states, seconds, status) of PRISM-games on the k-step model; status "ok",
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
            message = err.diagnostics[0].message
            return None, None, time.perf_counter() - start, "timeout" if "ran past" in message else message
    seconds = time.perf_counter() - start
    states = result.model.states if result.model else None
    problems = [p.unsupported for p in result.properties if p.unsupported]
    if problems:
        return None, states, seconds, problems[0]
    return [float(p.value) for p in result.properties], states, seconds, "ok"


def _answer(row) -> str:
    return f"{row.value:g} ({row.reduction}, {row.reduction_states:,})" if row.reduction_states is not None \
        else f"{row.value:g} ({row.reduction})"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--prism-timeout", type=float, default=120.0, help="PRISM-games' limit per model (s)")
    parser.add_argument("--no-prism", action="store_true", help="only the embedded engine")
    parser.add_argument("--horizons", type=int, nargs="+", default=list(HORIZONS))
    parser.add_argument("--repeats", type=int, default=3, help="our time: the best of N runs")
    parser.add_argument("--specs", nargs="+", default=list(SPECS))
    parser.add_argument("--snapshots", nargs="+", default=None, metavar="NAME", help="only these snapshots (file stems)")
    args = parser.parse_args()
    from scmgc.engines.prism_games import find_prism_games

    use_prism = not args.no_prism and find_prism_games() is not None
    # Our times are a warm process's: a fresh `scmgc check` also pays its imports once (about 1 s CPU).
    ours(REPO / "specs" / f"{SPECS[0]}.scmg", next((SNAPSHOTS / SPECS[0]).glob("*.json")), 1, 1)
    print("| spec | snapshot | robots | k | S1@k (reduction, states explored) | F1@k (reduction, states explored) | "
          "our time (CPU) | PRISM-games states | PRISM-games time | PRISM-games S1@k, F1@k | equal |")
    print("|---|---|---|---|---|---|---:|---:|---:|---|---|")
    ok = True
    for name in args.specs:
        spec = REPO / "specs" / f"{name}.scmg"
        robots = int(name.rsplit("-", 1)[1].removesuffix("ag"))
        for snapshot in sorted((SNAPSHOTS / name).glob("*.json")):
            if args.snapshots and snapshot.stem not in args.snapshots:
                continue
            prism_gave_up = None
            for k in args.horizons:
                rows, seconds, cpu = ours(spec, snapshot, k, args.repeats)
                ok &= seconds <= TIME_LIMIT_S
                theirs, their_states, their_seconds, status = None, None, None, "not run"
                if use_prism and prism_gave_up is None:
                    theirs, their_states, their_seconds, status = prism(spec, snapshot, k, args.prism_timeout)
                    if status == "timeout":
                        prism_gave_up = k
                elif prism_gave_up is not None:
                    status = f"not run (timed out at k={prism_gave_up})"
                equal = "" if theirs is None else ("yes" if theirs == [float(r.value) for r in rows] else "NO")
                ok &= equal != "NO"
                their_time = "" if their_seconds is None else (
                    f">{args.prism_timeout:.0f} s (timeout)" if status == "timeout" else f"{their_seconds:.1f} s")
                if status not in ("ok", "timeout") and their_seconds is not None:
                    their_time += f" ({status})"
                print(f"| {name} | {snapshot.stem} | {robots} | {k} | {_answer(rows[0])} | {_answer(rows[1])} | "
                      f"{seconds:.2f} s ({cpu:.2f} s) | {'' if their_states is None else f'{their_states:,}'} | "
                      f"{their_time or status} | {'' if theirs is None else ', '.join(f'{v:g}' for v in theirs)} | "
                      f"{equal} |", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
