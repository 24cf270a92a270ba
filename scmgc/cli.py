"""The `scmgc` command line.

Every command renders bad input as diagnostics (``file:line:col: error: ...`` with a source
excerpt) and exits with status 2; it never shows a Python traceback for a spec error.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Callable

import click

from scmgc import __version__
from scmgc.diagnostics import SOURCES, SpecError

EXIT_SPEC_ERROR = 2
TARGETS = ("prism", "gym", "config", "all")
#: Targets that later milestones implement; until then `compile` says so instead of guessing.
PENDING_TARGETS = {
    "gym": "the Gymnasium/PettingZoo environment target is not implemented yet",
}


def parse_defines(values: tuple[str, ...]) -> dict[str, str]:
    """``-D a=1 -D b=2,c=3`` → ``{"a": "1", "b": "2", "c": "3"}`` (PRISM's ``-const`` style too).

    >>> parse_defines(("max_load=2", "a=1,b=0.5"))
    {'max_load': '2', 'a': '1', 'b': '0.5'}
    """
    out: dict[str, str] = {}
    for value in values:
        for part in value.split(","):
            name, sep, rhs = part.partition("=")
            if not sep or not name.strip() or not rhs.strip():
                raise SpecError(f"bad -D value `{part}`: expected NAME=VALUE, e.g. -D max_load=2")
            out[name.strip()] = rhs.strip()
    return out


def reports_spec_errors(fn: Callable) -> Callable:
    """Turn a :class:`SpecError` into rendered diagnostics on stderr and exit status 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except SpecError as err:
            click.echo(err.render(SOURCES), err=True)
            n = sum(1 for d in err.diagnostics if d.severity.value == "error")
            if n > 1:
                click.echo(f"{n} errors", err=True)
            sys.exit(EXIT_SPEC_ERROR)
        except KeyboardInterrupt:
            click.echo("interrupted", err=True)
            sys.exit(130)

    return wrapper


define_option = click.option(
    "-D", "--define", "defines", multiple=True, metavar="NAME=VALUE",
    help="Override or define a constant (repeatable; NAME=VALUE[,NAME=VALUE...]).",
)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="scmgc")
def main() -> None:
    """scmgc: compile, verify and refine safety-constrained Markov games of multi-robot warehouses."""


@main.command("compile")
@click.argument("spec", type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", "outdir", type=click.Path(file_okay=False, path_type=Path), default=Path("out"),
              show_default=True, help="Directory for the emitted files.")
@click.option("--target", type=click.Choice(TARGETS), default="prism", show_default=True)
@click.option("--model-type", type=click.Choice(("csg", "mdp", "smg")), default=None,
              help="PRISM-games model type (default: csg, the faithful simultaneous-move game).")
@click.option("--emit", type=click.Choice(("ast", "ir")), default=None,
              help="Print the AST or the game IR to stdout instead of writing files.")
@define_option
@reports_spec_errors
def compile_cmd(spec: Path, outdir: Path, target: str, model_type: str | None, emit: str | None,
                defines: tuple[str, ...]) -> None:
    """Compile SPEC (.scmg or .yaml) to a PRISM-games model and properties."""
    from scmgc import pipeline

    if not spec.exists():
        raise SpecError(f"spec file `{spec}` does not exist")
    consts = parse_defines(defines)
    if emit == "ast":
        click.echo(pipeline.dump_ast(spec))
        return
    game = pipeline.compile_game(spec, consts, model_type)
    if emit == "ir":
        from scmgc.ir.dump import dump_game

        click.echo(dump_game(game), nl=False)
        return
    targets = ("prism", "gym", "config") if target == "all" else (target,)
    for t in targets:
        if t in PENDING_TARGETS:
            if target == "all":
                click.echo(f"note: skipping target `{t}`: {PENDING_TARGETS[t]}", err=True)
                continue
            raise SpecError(f"target `{t}`: {PENDING_TARGETS[t]}; use --target prism")
        for path in pipeline.write_target(game, t, outdir, spec):
            click.echo(f"wrote {path}")


@main.command("check")
@click.argument("model", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("props", type=click.Path(dir_okay=False, path_type=Path), required=False)
@click.option("--engine", type=click.Choice(("embedded", "storm", "prism-games")), default="embedded", show_default=True,
              help="Model checker: the embedded rPATL engine, Storm (stormpy; mdp target) or PRISM-games.")
@click.option("--model-type", type=click.Choice(("csg", "mdp", "smg")), default=None,
              help="For a spec: check this derived model type (default csg; mdp for --engine storm).")
@click.option("--init", "snapshot", type=click.Path(dir_okay=False, exists=True, path_type=Path), default=None,
              help="Start from a runtime snapshot (JSON: robot positions, headings, loads).")
@click.option("--horizon", type=int, default=None, help="Bound F, G, U and C to the next K steps.")
@click.option("--export-strategy", "strategy", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write a memoryless strategy (randomised for CSGs) to FILE (.json or .csv).")
@click.option("--strategy-property", default=None, metavar="NAME",
              help="The property the strategy is for (default: the first P or R property).")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@define_option
@reports_spec_errors
def check_cmd(model: Path, props: Path | None, engine: str, model_type: str | None, snapshot: Path | None,
              horizon: int | None, strategy: Path | None, strategy_property: str | None, as_json: bool,
              defines: tuple[str, ...]) -> None:
    """Verify the properties of MODEL: a spec, or a PRISM-games model with its PROPS file.

    Exit status: 0 when every expected value and bound holds, 1 when one fails, 2 on bad input."""
    import json

    from scmgc import pipeline

    if not model.exists():
        raise SpecError(f"model file `{model}` does not exist")
    report = pipeline.check_model(model, props, parse_defines(defines), engine=engine, model_type=model_type,
                                  snapshot=snapshot, horizon=horizon, strategy=strategy,
                                  strategy_property=strategy_property)
    click.echo(json.dumps(report.to_json(), indent=2) if as_json else report.table())
    if report.failed:
        sys.exit(1)


@main.command("refine")
@click.argument("spec", type=click.Path(dir_okay=False, exists=True, path_type=Path))
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="The refined spec (default SPEC's stem + .refined.scmg); .prism/.props are written beside it.")
@click.option("--max-iters", type=int, default=10, show_default=True, help="Most refinement iterations.")
@click.option("--report", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the per-iteration report (markdown; JSON when the name ends in .json).")
@click.option("--passes", default=None, metavar="A,B",
              help="Refinement passes to apply, in order (default guard-strengthening,action-elimination).")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@define_option
@reports_spec_errors
def refine_cmd(spec: Path, output: Path | None, max_iters: int, report: Path | None, passes: str | None,
               as_json: bool, defines: tuple[str, ...]) -> None:
    """Refine SPEC from counterexamples until its safety properties hold (the paper's Figure 3 loop).

    Exit status: 0 when every property holds after refinement, 1 when refinement cannot meet them
    together (the report says which requirement conflicts with which), 2 on bad input."""
    from scmgc.refine.command import run_refine

    run = run_refine(spec, output, max_iters, report, as_json, passes, parse_defines(defines))
    click.echo(run.output)
    sys.exit(run.exit_code)


@main.command("shield")
@click.argument("spec", type=click.Path(dir_okay=False, exists=True, path_type=Path))
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=Path("shield.npz"),
              show_default=True)
@click.option("--horizon", type=int, default=None, help="Safe for the next K steps only (runtime shield).")
@click.option("--init", "snapshot", type=click.Path(dir_okay=False, exists=True, path_type=Path), default=None,
              help="Build the shield from a runtime snapshot (JSON) instead of the spec's initial state.")
@define_option
@reports_spec_errors
def shield_cmd(spec: Path, output: Path, horizon: int | None, snapshot: Path | None, defines: tuple[str, ...]) -> None:
    """Export the maximally permissive safe joint-action sets of SPEC's model (docs/refinement.md)."""
    from scmgc.shield import write_shield

    shield = write_shield(spec, output, horizon, snapshot, parse_defines(defines))
    click.echo(shield.summary())
    click.echo(f"wrote {output}")


@main.command("train")
@click.argument("spec", type=click.Path(dir_okay=False, path_type=Path), required=False)
@click.option("--algo", type=click.Choice(("scpo", "mappo-lag", "seac", "snac", "iac")), default="scpo", show_default=True)
@click.option("--env", type=click.Choice(("warehouse", "model")), default=None,
              help="Env kind (default: warehouse for a spec with a warehouse layer, else model).")
@click.option("--shield", type=click.Choice(("on", "off")), default=None, help="Shield rollouts (default: on for scpo).")
@click.option("--steps", type=int, default=None, help="Env steps per run.")
@click.option("--seeds", default=None, metavar="0,1,2", help="Seeds, one run each.")
@click.option("--envs", "num_envs", type=int, default=None, help="Env copies stepped together.")
@click.option("--verify-every", type=int, default=None, help="Verify the policy every N updates.")
@click.option("--config", "config_file", type=click.Path(dir_okay=False, exists=True, path_type=Path), default=None,
              help="A YAML config (e.g. from compile --target config).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("runs"), show_default=True)
@click.option("--resume", type=click.Path(file_okay=False, exists=True, path_type=Path), default=None,
              help="Continue the run in this folder from its latest checkpoint.")
@reports_spec_errors
def train_cmd(spec, algo, env, shield, steps, seeds, num_envs, verify_every, config_file, out, resume) -> None:
    """Train SCPO or a baseline on SPEC's env (docs/training.md)."""
    from scmgc.train.command import run_train

    try:
        seed_list = None if seeds is None else [int(s) for s in seeds.split(",")]
    except ValueError:
        raise SpecError(f"bad --seeds `{seeds}`: expected integers separated by commas, e.g. 0,1,2") from None
    overrides = {"steps": steps, "seeds": seed_list, "num_envs": num_envs, "verify_every": verify_every,
                 "shield": None if shield is None else shield == "on"}
    sys.exit(run_train(spec, algo, env, config_file, out, resume, overrides, click.echo))


DEFAULT_SPEC = Path("specs/paper-warehouse.scmg")


@main.command("pipeline")
@click.argument("spec", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_SPEC)
@click.option("-o", "--output", "outdir", type=click.Path(file_okay=False, path_type=Path), default=Path("out"),
              show_default=True)
@define_option
@reports_spec_errors
def pipeline_cmd(spec: Path, outdir: Path, defines: tuple[str, ...]) -> None:
    """The main job on SPEC (default: the bundled paper case study): compile it for every model
    type it declares (OUTDIR/<model type>/), check its properties, refine it until its safety
    properties hold (OUTDIR/refine/), check the refined spec, and export its shield."""
    from scmgc import pipeline

    if not spec.exists():
        raise SpecError(f"spec file `{spec}` does not exist")
    sys.exit(pipeline.run_main_job(spec, parse_defines(defines), outdir, click.echo))


@main.command("sweep")
@click.argument("spec", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--algos", default="scpo,seac,snac,iac,mappo-lag", show_default=True,
              help="Algorithms, each optionally -shield/-noshield (e.g. scpo-noshield).")
@click.option("--seeds", default="0..2", show_default=True, help="A range 0..4 (inclusive) or 0,1,2.")
@click.option("--steps", type=int, default=None, help="Env steps per run (more than a finished run's extends it).")
@click.option("--envs", "num_envs", type=int, default=None, help="Env copies per run.")
@click.option("--backend", type=click.Choice(("local", "ray")), default="local", show_default=True)
@click.option("--address", default=None, help="An existing Ray cluster (with --backend ray).")
@click.option("--jobs", type=int, default=None, help="Runs at once (default: the cores).")
@click.option("--log-every", type=int, default=None, help="A progress.csv row every N env steps (default 4096).")
@click.option("--config", "config_file", type=click.Path(dir_okay=False, exists=True, path_type=Path), default=None,
              help="A YAML config for every run (as scmgc train --config).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("runs"), show_default=True)
@reports_spec_errors
def sweep_cmd(spec, algos, seeds, steps, num_envs, backend, address, jobs, log_every, config_file, out) -> None:
    """One training run per (algorithm, seed) of SPEC, in parallel; finished runs are skipped and
    interrupted ones resumed when the sweep is started again (docs/experiments.md)."""
    from scmgc.experiments.sweep import plan, sweep

    runs = plan(spec, algos, seeds, out, {"steps": steps, "num_envs": num_envs}, config_file)
    results = sweep(runs, backend, jobs, address, click.echo, log_every)
    sys.exit(130 if any(r["interrupted"] for r in results) else 0)


@main.command("report")
@click.argument("runs", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option("-o", "--output", "outdir", type=click.Path(file_okay=False, path_type=Path), default=Path("report"),
              show_default=True)
@click.option("--checkpoints", default=None, metavar="1e6,2e6",
              help="Env steps of Table 2's columns (default: five evenly spaced up to the shortest run).")
@reports_spec_errors
def report_cmd(runs, outdir, checkpoints) -> None:
    """Table 2 (cost per algorithm at env-step checkpoints) and Figure 6 (return and cost curves)
    of training RUNS (run folders, or folders holding them) in OUTDIR/report.md."""
    from scmgc.experiments.report import parse_checkpoints, write_report

    written = write_report(list(runs), outdir, parse_checkpoints(checkpoints))
    for path in written:
        click.echo(f"wrote {path}")


@main.command("simulate")
@click.argument("spec", type=click.Path(dir_okay=False, exists=True, path_type=Path))
@click.option("--policy", "policy_run", type=click.Path(file_okay=False, exists=True, path_type=Path), default=None,
              help="A training run whose latest checkpoint acts (default: a uniformly random policy).")
@click.option("--steps", type=int, default=100, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--shield", type=click.Choice(("on", "off")), default=None,
              help="Shield the actions (default: as the run was trained; off for the random policy).")
@click.option("--table", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Also write the table as CSV.")
@click.option("--gif", type=click.Path(dir_okay=False, path_type=Path), default=None, help="Write an animation.")
@reports_spec_errors
def simulate_cmd(spec, policy_run, steps, seed, shield, table, gif) -> None:
    """The robots' states per step under a learned or random policy (the paper's Figures 5 and 7)."""
    from scmgc.experiments.simulate import run_simulate

    click.echo(run_simulate(spec, policy_run, steps, seed, None if shield is None else shield == "on", table, gif))


if __name__ == "__main__":  # pragma: no cover
    main()
