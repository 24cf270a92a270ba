"""The paper's experiment (Section 5.2) as a resumable, chunked sweep, then its report.

SCPO with the shield, SCPO without, SEAC, SNAC, IAC and MAPPO-Lagrangian, three seeds each, on
specs/paper-warehouse.scmg (the case study) and specs/rware-tiny-2ag.scmg. The budget is reached in
chunks: every run trains to the first chunk, then every run is extended to the next, and so on, so
the tables cover every algorithm at every stage and a stopped benchmark (Ctrl-C, kill, a new
sitting) continues where it was when started again with the same arguments. After each chunk
``scmgc report`` writes Table 2 and Figure 6 for each spec to ``--report/<spec>/``; once every run
has its full budget, each run's final policy is verified (``scmgc verify-policy RUN``, statistical
model checking on its env, ``--verify-episodes`` episodes) and the report written again with it.

    python benchmarks/paper.py                                   # the issue's budget: 5M / 2M steps
    python benchmarks/paper.py --steps 200000 --chunk 100000     # what this machine ran (docs/results.md)
    python benchmarks/paper.py --backend ray --address HOST:6379 # on a Ray cluster
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scmgc.experiments.report import write_report  # noqa: E402
from scmgc.experiments.sweep import plan, sweep  # noqa: E402
from scmgc.train import run_folder  # noqa: E402
from scmgc.commands.train import verify_run  # noqa: E402
from scmgc.train.counts import parse_count  # noqa: E402

ALGOS = "scpo,scpo-noshield,seac,snac,iac,mappo-lag"
SPECS = {"paper-warehouse": ROOT / "specs" / "paper-warehouse.scmg",
         "rware-tiny-2ag": ROOT / "specs" / "rware-tiny-2ag.scmg"}
#: The issue's budget per run: 5M env steps on the case study, 2M on rware-tiny-2ag.
FULL_STEPS = {"paper-warehouse": 5_000_000, "rware-tiny-2ag": 2_000_000}


def count(text: str) -> int:
    """A count as scmgc's commands take one (``5e6``, ``1_000_000``; whole values only)."""
    try:
        return parse_count(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def chunks(total: int, chunk: int) -> list[int]:
    """Budgets of the successive chunks, the last one ``total``.

    >>> chunks(250, 100)
    [100, 200, 250]
    """
    return sorted({min(total, k) for k in range(chunk, total + chunk, chunk)})


def verify_final_policies(folders: list[Path], episodes: int) -> None:
    """``verify-policy`` on each run's latest checkpoint that has no report yet (a rerun skips them)."""
    for folder in folders:
        latest = run_folder.latest(folder)
        if not (folder / "verify" / f"update_{latest}.json").exists():
            updates, checks, path = verify_run(folder, latest, episodes)
            print(f"verified {folder} (update {updates}): wrote {path}", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=count, default=None,
                    help="Env steps per run on every spec (default: 5M on paper-warehouse, 2M on rware-tiny-2ag).")
    ap.add_argument("--chunk", type=count, default=1_000_000, help="Env steps added to every run per chunk.")
    ap.add_argument("--specs", default=",".join(SPECS), help="Which specs (names above).")
    ap.add_argument("--algos", default=ALGOS)
    ap.add_argument("--seeds", default="0..2")
    ap.add_argument("--jobs", type=int, default=None, help="Runs at once (default: the cores).")
    ap.add_argument("--backend", choices=("local", "ray"), default="local")
    ap.add_argument("--address", default=None)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "paper")
    ap.add_argument("--report", type=Path, default=ROOT / "docs" / "results")
    ap.add_argument("--verify-episodes", type=count, default=200,
                    help="Episodes of statistical model checking per final policy (0: no verification).")
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.specs.split(",")]
    budgets = {n: args.steps or FULL_STEPS[n] for n in names}
    status = 0
    for k in range(max(len(chunks(b, args.chunk)) for b in budgets.values())):
        for name in names:
            stages = chunks(budgets[name], args.chunk)
            steps = stages[min(k, len(stages) - 1)]
            print(f"== {name}: every run to {steps} env steps", flush=True)
            runs = plan(SPECS[name], args.algos, args.seeds, args.out / name, {"steps": steps})
            results = sweep(runs, args.backend, args.jobs, args.address, lambda s: print(s, flush=True), every=60)
            for path in write_report([args.out / name], args.report / name):
                print(f"wrote {path}", flush=True)
            if any(r["interrupted"] for r in results):
                return 130
    for name in names if args.verify_episodes else ():
        runs = plan(SPECS[name], args.algos, args.seeds, args.out / name, {"steps": budgets[name]})
        verify_final_policies([r.folder for r in runs], args.verify_episodes)
        for path in write_report([args.out / name], args.report / name):
            print(f"wrote {path}", flush=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
