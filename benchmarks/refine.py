"""How long ``scmgc refine`` takes on small multi-robot warehouses (issue 10: three robots used
to run past ten minutes), and how many rules it writes (issue 17: from three robots on, rules
quantified over robots; ``--per-state`` gives the per-state rules' figures).

Each spec of ``benchmarks/refine_specs/`` is refined in its own subprocess (killed past
``--timeout-s``), which prints per iteration the time since the start, the model's states and
the forbid rules it added, then the total wall and CPU time, the longest rule and the verdict.
After a successful run the refined spec is checked again with the embedded engine: every safety
property must hold and every functional property keep its value (``recheck``).

    .venv/bin/python benchmarks/refine.py                 # every spec (a few minutes)
    .venv/bin/python benchmarks/refine.py --quick         # the two-robot spec only (seconds)
    .venv/bin/python benchmarks/refine.py --per-state     # per-state rules only (minutes; 600 s a spec)
    .venv/bin/python benchmarks/refine.py quantified-4-robots-4x3.scmg   # named specs only
    PYTHONPATH=/path/to/old/checkout .venv/bin/python benchmarks/refine.py   # "before" figures

Figures in docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPECS = Path(__file__).resolve().parent / "refine_specs"
QUICK = ("two-robots-5x3.scmg",)


def worker(spec: Path, per_state: bool = False) -> dict:
    from scmgc.analysis.goals import functional_ok, property_name
    from scmgc.refine.loop import refine
    from scmgc.refine.spec_text import load_spec_text
    from scmgc.verify import check_explored, explore

    wall, cpu = time.perf_counter(), time.process_time()
    result = refine(spec, generalise=False if per_state else None)
    out = {
        "quantified": result.generalised,
        "spec": spec.name, "ok": result.ok, "message": result.message,
        "wall_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu,
        "iterations": [{"index": it.index, "elapsed_s": getattr(it, "elapsed_s", None), "states": it.model.states,
                        "rules": len(it.rules)} for it in result.iterations],
        "rules": len(result.rules),
        "longest_rule": max((len(line) for it in result.iterations for line in it.lines), default=0),
        "joint_actions": result.iterations[-1].model.choices,
    }
    if result.ok:
        with tempfile.TemporaryDirectory() as tmp:
            refined = load_spec_text(Path(tmp) / spec.name, result.refined_text)
        results = check_explored(explore(refined.base_game))
        first = {property_name(r.property, k): r for k, r in enumerate(result.results)}
        before = {property_name(r.property, k): r for k, r in
                  enumerate(check_explored(explore(load_spec_text(spec, spec.read_text()).base_game)))}
        out["recheck"] = {
            property_name(r.property, k): {
                "value": r.value,
                "holds": (r.satisfied is not False) if r.property.tag == "safety" else
                functional_ok(before[property_name(r.property, k)], r) if r.property.tag == "functional" else None,
            } for k, r in enumerate(results)}
        out["recheck_agrees"] = all(first[n].value == v["value"] for n, v in out["recheck"].items() if n in first)
    return out


def run(spec: Path, timeout_s: float, per_state: bool = False) -> dict:
    start = time.perf_counter()
    try:
        done = subprocess.run([sys.executable, __file__, "--worker", str(spec)] + ["--per-state"] * per_state,
                              capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return {"spec": spec.name, "timeout": timeout_s, "wall_s": time.perf_counter() - start}
    if done.returncode != 0:
        return {"spec": spec.name, "error": done.stderr.strip().splitlines()[-1:] or ["failed"]}
    return json.loads(done.stdout)


def report(row: dict) -> str:
    if "timeout" in row:
        return f"{row['spec']}: over {row['timeout']:.0f} s (killed)"
    if "error" in row:
        return f"{row['spec']}: error {row['error']}"
    lines = [f"{row['spec']}: {'ok' if row['ok'] else 'FAILED'} in {row['wall_s']:.1f} s wall, {row['cpu_s']:.1f} s CPU; "
             f"{len(row['iterations'])} model checks, {row['rules']} {'quantified' if row.get('quantified') else 'per-state'} "
             f"rules (longest {row['longest_rule']} chars); the refined model allows {row.get('joint_actions', 0):,} "
             f"joint actions over its reachable states"]
    previous = 0.0
    for it in row["iterations"]:
        at = it["elapsed_s"]
        took = "" if at is None else f"  at {at:6.1f} s (+{at - previous:5.1f})"
        previous = at if at is not None else previous
        lines.append(f"  iteration {it['index']}: {it['states']:>7,} states, +{it['rules']} rules{took}")
    if "recheck" in row:
        checks = ", ".join(f"{n} = {v['value']}" + ("" if v["holds"] in (True, None) else " (BROKEN)")
                           for n, v in row["recheck"].items())
        lines.append(f"  refined spec re-checked: {checks}")
    if not row["ok"]:
        lines.append(f"  {row['message']}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the two-robot spec")
    ap.add_argument("--timeout-s", type=float, default=600.0, help="per spec (default 600)")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    ap.add_argument("--per-state", action="store_true", help="per-state rules only (no quantified rules)")
    ap.add_argument("specs", nargs="*", help="spec files of benchmarks/refine_specs/ to run (default: every one)")
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker is not None:
        print(json.dumps(worker(args.worker, args.per_state)))
        return
    names = QUICK if args.quick else args.specs
    specs = [SPECS / n for n in names] if names else sorted(SPECS.glob("*.scmg"))
    rows = []
    for spec in specs:
        rows.append(run(spec, args.timeout_s, args.per_state))
        print(report(rows[-1]), flush=True)
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1), encoding="utf-8")


if __name__ == "__main__":
    main()
