"""The figure, table and trace CSV of docs/learning-diagnosis.md, from traced runs (``diagnostics: true``).

    python benchmarks/diagnosis.py --out docs/results/diagnosis "LABEL=RUNS_DIR" ["LABEL=RUNS_DIR" ...]

Each RUNS_DIR holds run folders ``...-s<seed>`` of the same algorithm and spec (what
``scmgc train --out RUNS_DIR`` writes). Written: ``scpo-entropy.png`` (per variant: each agent's
entropy, the raw team advantage's std, each agent's deliveries per episode), ``scpo-entropy.md``
(the team return, and each agent's, at 100k/200k/300k env steps; each agent's lowest entropy) and
``scpo-traces.csv`` (the traces the figure draws, every update).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

CHECKPOINTS = (100_000, 200_000, 300_000)
AGENTS = ("player1", "player2")
TRACE_COLUMNS = ("entropy/player1", "entropy/player2", "kl/player1", "kl/player2", "reward_per_step", "adv_std",
                 "explained_variance", "accepted_steps", "intervened")


def read(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return list(csv.DictReader(f))


def runs(root: str) -> list[Path]:
    return sorted(Path(root).glob("*-s[0-9]*"))


def finished(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """Progress rows with a finished episode in their window."""
    return [r for r in rows if r["mean_return"] != "nan"]


def table(variants: dict[str, str]) -> str:
    lines = ["| variant | seed | " + " | ".join(f"return @{c // 1000}k (r1 + r2)" for c in CHECKPOINTS)
             + " | lowest entropy r1 / r2 |", "|---|---|" + "---|" * (len(CHECKPOINTS) + 1)]
    for label, root in variants.items():
        for run in runs(root):
            progress, traces = finished(read(run / "progress.csv")), read(run / "diagnostics.csv")
            cells = []
            for c in CHECKPOINTS:  # the last row at or before the checkpoint (one update's slack)
                rows = [r for r in progress if int(r["env_steps"]) <= c + 4096]
                r = rows[-1] if rows else None
                cells.append("–" if r is None else f"{float(r['mean_return']):.2f} ({float(r['mean_return/player1']):.2f}"
                             f" + {float(r['mean_return/player2']):.2f})")
            low = " / ".join(f"{min(float(t[f'entropy/{a}']) for t in traces):.2f}" for a in AGENTS)
            lines.append(f"| {label} | {run.name.rsplit('-s', 1)[1]} | " + " | ".join(cells) + f" | {low} |")
    return "\n".join(lines) + "\n"


def figure(variants: dict[str, str], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(variants), 3, figsize=(13, 3.2 * len(variants)), squeeze=False)
    for row, (label, root) in enumerate(variants.items()):
        for run in runs(root):
            seed = "s" + run.name.rsplit("-s", 1)[1]
            traces, progress = read(run / "diagnostics.csv"), finished(read(run / "progress.csv"))
            x = [int(t["env_steps"]) / 1e3 for t in traces]
            px = [int(r["env_steps"]) / 1e3 for r in progress]
            for a, style in zip(AGENTS, ("-", "--")):
                axes[row][0].plot(x, [float(t[f"entropy/{a}"]) for t in traces], style, lw=1, label=f"{seed} {a}")
                axes[row][2].plot(px, [float(r[f"mean_return/{a}"]) for r in progress], style, lw=1, label=f"{seed} {a}")
            axes[row][1].plot(x, [float(t["adv_std"]) for t in traces], lw=1, label=seed)
        axes[row][0].set_title(f"{label}\npolicy entropy per agent", fontsize=9)
        axes[row][1].set_title(f"{label}\nteam advantage std (raw)", fontsize=9)
        axes[row][1].set_yscale("log")
        axes[row][2].set_title(f"{label}\ndeliveries per episode per agent", fontsize=9)
        for ax in axes[row]:
            ax.set_xlabel("env steps (k)")
            ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out, dpi=64)


def traces_csv(variants: dict[str, str], out: Path) -> None:
    with out.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(("variant", "seed", "updates", "env_steps", *TRACE_COLUMNS))
        for label, root in variants.items():
            for run in runs(root):
                for t in read(run / "diagnostics.csv"):
                    writer.writerow((label, run.name.rsplit("-s", 1)[1], t["updates"], t["env_steps"],
                                     *(f"{float(t[k]):.4g}" for k in TRACE_COLUMNS)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("variants", nargs="+", metavar="LABEL=RUNS_DIR")
    args = parser.parse_args()
    variants = dict(v.split("=", 1) for v in args.variants)
    args.out.mkdir(parents=True, exist_ok=True)
    figure(variants, args.out / "scpo-entropy.png")
    (args.out / "scpo-entropy.md").write_text(table(variants))
    traces_csv(variants, args.out / "scpo-traces.csv")


if __name__ == "__main__":
    main()
