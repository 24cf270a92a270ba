"""Kill-and-resume: ``scmgc train`` killed with SIGKILL at random moments, resumed each time
(docs/benchmarks.md, "Kill and resume"; issue 16).

    python benchmarks/kill_resume.py [--kills 50] [--seed 0] [--every 2] [--json out.json] [--keep DIR]

One run (IAC on examples/corridor-2ag.scmg, 8 copies, 40 env steps an update, a checkpoint every
``--every`` updates, a progress row every update) is started, then killed and resumed ``--kills``
times in a row. A kill comes at a random moment: in a third of the cycles anywhere from the
process's start (so in imports, in reading the checkpoint, in dropping the rows after it), else
up to 1.5 s after the process has logged a new row (so in updates, row appends and checkpoint
writes). The last resume is stopped with SIGTERM, which checkpoints and exits 130.

Per cycle it checks: the process did not fail on its own (a resume that cannot read its run exits
2 before the kill); a checkpoint is there after the kill, every checkpoint reads as data, and the
one a resume starts from is at most one checkpoint interval behind the last row logged before the
kill. At the end: progress.csv holds every update exactly once, in order (1, 2, ..., N with 40 env
steps each), and summary.json says the run was interrupted at N. Prints one line per cycle and a
verdict; exit status 1 when any check failed.
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scmgc.train import run_folder  # noqa: E402

SPEC = ROOT / "examples" / "corridor-2ag.scmg"
STEPS_PER_UPDATE = 40  # 8 copies x IAC's n_steps 5
BUDGET = 10 ** 8  # never reached: the last resume is stopped with SIGTERM
#: `scmgc train` with a progress row per update (the CLI's rows are 4096 env steps apart).
TRAIN = ("import sys; from scmgc.train import trainer; trainer.LOG_EVERY_STEPS = 0; "
         "from scmgc.cli import main; sys.argv[0] = 'scmgc'; main()")


def rows_done(run: Path) -> int:
    """The last update with a complete progress row (0 before the first)."""
    try:
        rows = run_folder.read_progress(run)
    except Exception:  # noqa: BLE001 (a row torn mid-append is read again next poll)
        return 0
    return int(rows[-1]["updates"]) if rows else 0


def start(args: list[str], log) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", TRAIN, *args], cwd=ROOT, stdout=log, stderr=log,
                            start_new_session=True)


def wait_for(proc: subprocess.Popen, ready, limit: float = 120.0) -> bool:
    """Poll until ``ready()`` or the process ends; False when it ended (or timed out) first."""
    deadline = time.monotonic() + limit
    while not ready():
        if proc.poll() is not None or time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def kill_and_resume(kills: int, seed: int, every: int, work: Path) -> dict:
    """The experiment in folder ``work``; returns per-cycle records and the verdict."""
    rnd = random.Random(seed)
    (work / "cfg.yaml").write_text(f"max_steps: 10\ncheckpoint_every: {every}\n")
    run = work / "runs" / f"{SPEC.stem}-iac-s0"
    log = (work / "train.log").open("ab")
    cycles, failures = [], []

    def fail(text: str) -> None:
        failures.append(text)
        print("FAIL", text, flush=True)

    first = start(["train", str(SPEC), "--algo", "iac", "--steps", str(BUDGET), "--envs", "8",
                   "--config", str(work / "cfg.yaml"), "--out", str(work / "runs")], log)
    proc, rows_at_start = first, 0
    for cycle in range(kills + 1):
        last = cycle == kills
        resumed_from = run_folder.latest(run) if cycle else 0
        began = time.monotonic()
        anytime = cycle > 0 and not last and rnd.random() < 1 / 3
        if anytime:
            time.sleep(rnd.uniform(0.0, 4.0))
        else:
            # training on: the first process past its first checkpoint (a run killed before it has
            # none to resume), a resume past the rows its predecessor left (it writes them again)
            ok = wait_for(proc, (lambda: run_folder.latest(run) is not None) if cycle == 0
                          else (lambda: rows_done(run) > rows_at_start))
            if not ok:
                fail(f"cycle {cycle}: the process ended (status {proc.poll()}) before training on")
            time.sleep(0.0 if last else rnd.uniform(0.0, 1.5))
        done_before = rows_done(run)
        if proc.poll() is not None:
            fail(f"cycle {cycle}: the process ended by itself with status {proc.returncode}")
        sig = signal.SIGTERM if last else signal.SIGKILL
        proc.send_signal(sig)
        status = proc.wait(timeout=120)
        after = run_folder.latest(run)
        record = {"cycle": cycle, "resumed_from": resumed_from, "kill_after_s": round(time.monotonic() - began, 2),
                  "while": "anytime" if anytime else "training", "rows_before_kill": done_before,
                  "latest_after_kill": after, "status": status}
        cycles.append(record)
        if after is None:
            fail(f"cycle {cycle}: no checkpoint after the kill")
        elif done_before - after > every:
            fail(f"cycle {cycle}: {done_before - after} updates lost (more than one interval, {every})")
        if last and status != 130:
            fail(f"cycle {cycle}: SIGTERM gave status {status}, not 130")
        if not last:
            rows_at_start = rows_done(run)
            proc = start(["train", "--resume", str(run)], log)
        print(f"cycle {cycle:>3}: kill {'TERM' if last else 'KILL'} {record['while']:<8} after "
              f"{record['kill_after_s']:>5.2f} s  rows {done_before:>4}  latest checkpoint {after}", flush=True)
    log.close()
    failures += final_checks(run, every)
    return {"kills": kills, "seed": seed, "every": every, "cycles": cycles, "failures": failures,
            "updates": run_folder.latest(run), "ok": not failures}


def final_checks(run: Path, every: int) -> list[str]:
    problems = []
    for k in run_folder.checkpoints(run):
        try:
            run_folder.read_checkpoint(run, k)
        except Exception as err:  # noqa: BLE001 (reported, not raised: the verdict lists it)
            problems.append(f"checkpoint {k} does not read: {err}")
    rows = run_folder.read_progress(run)
    updates = [int(r["updates"]) for r in rows]
    if updates != list(range(1, len(updates) + 1)):
        problems.append(f"progress.csv's updates are not 1..N once each: {updates[:5]}...{updates[-5:]}")
    if any(r["env_steps"] != r["updates"] * STEPS_PER_UPDATE for r in rows):
        problems.append("progress.csv has a row whose env steps are not 40 per update")
    summary = run_folder.read_summary(run)
    if summary is None or not summary["interrupted"] or summary["updates"] != run_folder.latest(run) \
            or (updates and updates[-1] != summary["updates"]):
        problems.append(f"summary.json {summary} does not match the last checkpoint and row")
    for p in problems:
        print("FAIL", p, flush=True)
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kills", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0, help="Seed of the kill moments.")
    ap.add_argument("--every", type=int, default=2, help="checkpoint_every: updates between checkpoints.")
    ap.add_argument("--json", type=Path, default=None, help="Also write the records as JSON.")
    ap.add_argument("--keep", type=Path, default=None, help="Work in this folder (kept) instead of a temporary one.")
    a = ap.parse_args(argv)
    work = a.keep or Path(tempfile.mkdtemp(prefix="kill-resume-"))
    work.mkdir(parents=True, exist_ok=True)
    began = time.monotonic()
    try:
        result = kill_and_resume(a.kills, a.seed, a.every, work)
    finally:
        if a.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    result["wall_s"] = round(time.monotonic() - began, 1)
    lost = [c["rows_before_kill"] - c["latest_after_kill"] for c in result["cycles"]
            if c["latest_after_kill"] is not None]
    verdict = "every resume worked" if result["ok"] else f"{len(result['failures'])} failure(s)"
    print(f"{a.kills} kills (seed {a.seed}, a checkpoint every {a.every} updates): {verdict}; "
          f"{result['updates']} updates in all; updates lost per kill: max {max(lost, default=0)}, "
          f"mean {sum(lost) / max(1, len(lost)):.2f}; {result['wall_s']} s")
    if a.json:
        a.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
