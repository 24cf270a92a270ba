"""``scmgc simulate SPEC [--policy RUN]``: the robots' states per step under a learned or a random
policy, as a table, a CSV and a GIF (:mod:`scmgc.experiments.simulate` steps and draws them)."""

from __future__ import annotations

from pathlib import Path

from scmgc.diagnostics import SpecError
from scmgc.experiments.simulate import (
    COLLISION, RandomActors, load_actors, simulate, table_text, write_csv, write_gif,
)


def run_simulate(spec: Path, policy_run: Path | None, steps: int, seed: int, shield: bool | None,
                 table: Path | None, gif: Path | None, env_kind: str | None = None,
                 shield_file: Path | None = None) -> str:
    """The command: simulate, write the CSV/GIF asked for, return the table (and what was written).
    ``shield_file`` (a file ``scmgc shield`` wrote) shields the actions instead of a shield built
    here; a policy's run otherwise reuses the shield file it recorded (scmgc/train/run_shield.py)."""
    from scmgc.models import load_spec
    from scmgc.train import run_shield
    from scmgc.train.collector import training_game
    from scmgc.train.trainer import set_threads

    if steps < 1:
        raise SpecError(f"--steps must be at least 1, not {steps}")
    if shield_file is not None and shield is False:
        raise SpecError(f"--shield-file `{shield_file}` shields the actions; it cannot be given with --shield off",
                        hint="leave out one of --shield off and --shield-file")
    source = load_spec(spec)
    notes: list[str] = []
    guard = None
    set_threads()  # one torch thread, as training: the nets are small
    if policy_run is not None:
        from scmgc.train.run_folder import read_run
        from scmgc.train.run_spec import same_spec

        meta = read_run(policy_run)  # checked against SPEC before any checkpoint is read
        if not same_spec(meta, source):
            raise SpecError(f"run `{policy_run}` was trained on `{meta.spec}`, not `{spec}`",
                            hint="simulate the spec the run was trained on (or its copy in the run's spec/ folder)")
        if env_kind is not None and env_kind != meta.env:
            raise SpecError(f"run `{policy_run}` was trained on the {meta.env} env, not the {env_kind} env",
                            hint=f"leave --env out, or pass --env {meta.env}: a policy reads its own env's observations")
        env_kind = meta.env
        shield = (meta.shield or shield_file is not None) if shield is None else shield
        actors = load_actors(policy_run, meta)
        who = f"policy of {policy_run} ({meta.algo})"
        if shield:
            guard = run_shield.for_run(meta, source.path, training_game(source), shield_file, notes.append)
    else:
        from scmgc.train.resolve import default_env

        env_kind = env_kind or default_env(source)
        actors, shield, who = RandomActors(), bool(shield) or shield_file is not None, "random policy"
        if shield_file is not None:
            guard = run_shield.load_file(shield_file, source.path, training_game(source))
    trajectory = simulate(source, actors, steps, seed, shield, env_kind, guard)
    rows = trajectory.rows
    n_hits = sum(1 for r in rows if r[COLLISION])
    lines = notes + [f"{spec}: {steps} steps of the {who} on the {env_kind} env, seed {seed}, "
             f"shield {'on' if shield else 'off'}: {n_hits} collision step(s)", table_text(rows)]
    if table is not None:
        write_csv(rows, table)
        lines.append(f"wrote {table}")
    if gif is not None:
        n = write_gif(trajectory, gif)
        lines.append(f"wrote {gif} ({n} frames)")
    return "\n".join(lines)
