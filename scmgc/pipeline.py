"""The stages behind the CLI, as plain functions: spec → game IR → derived model type → files.

The CLI only parses options and prints; everything it does is callable (and tested) from here.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from scmgc.diagnostics import SpecError
from scmgc.ir.game import Game

#: The pass that derives each model type from the concurrent game the front end produces.
MODEL_TYPE_PASSES: dict[str, tuple[str, ...]] = {"csg": (), "mdp": ("to-mdp",), "smg": ("to-smg",)}


def is_prism_model(path: Path) -> bool:
    return path.suffix in (".prism", ".nm", ".smg", ".csg")


def dump_ast(spec: Path) -> str:
    from scmgc.frontend import parse_spec
    from scmgc.syntax.ast import dump

    return dump(parse_spec(spec))


def load(spec: Path, defines: dict[str, str] | None = None) -> Game:
    """The game IR of a spec (``.scmg``/``.yaml``) or of a PRISM-games model file."""
    if is_prism_model(spec):
        from scmgc.prism_import import load_model

        return load_model(spec, defines)
    from scmgc.frontend import load_game

    return load_game(spec, defines)


def derive(game: Game, model_type: str | None) -> Game:
    """``game`` (a csg from the front end) turned into ``model_type`` by that type's passes."""
    from scmgc.passes import run_passes

    target = model_type or game.model_type
    if target == game.model_type:
        return game
    if game.model_type != "csg":
        raise SpecError(f"cannot derive a {target} from a {game.model_type} model; only from a csg")
    return run_passes(game, MODEL_TYPE_PASSES[target])


def compile_game(spec: Path, defines: dict[str, str] | None, model_type: str | None) -> Game:
    return derive(load(spec, defines), model_type)


def write_target(game: Game, target: str, outdir: Path, spec: Path | None = None) -> list[Path]:
    """Write the files of one target (``config`` reads ``spec``'s train blocks); returns their paths."""
    if target == "config" and spec is not None:
        from scmgc.train.config_target import write_config

        return write_config(spec, game, outdir)
    if target == "prism":
        from scmgc.backends.prism import write_prism

        outdir.mkdir(parents=True, exist_ok=True)
        return list(write_prism(game, outdir))
    raise SpecError(f"unknown target `{target}`")


def run_main_job(spec: Path, defines: dict[str, str], outdir: Path, echo) -> int:
    """The main job, as far as the pipeline exists: compile (every declared model type) → check →
    refine → check the refined spec → shield. ``echo`` prints a line; returns the exit status
    (0 when the refined spec meets every property, 1 when refinement cannot)."""
    from scmgc.frontend import declared_model_types
    from scmgc.refine.command import run_refine
    from scmgc.shield import write_shield

    base = load(spec, defines)
    for model_type in declared_model_types(spec):
        for path in write_target(derive(base, model_type), "prism", outdir / model_type):
            echo(f"compile [{model_type}]: wrote {path}")
    echo(f"\ncheck {spec}:")
    echo(check_model(spec, defines=defines).table())
    refined = outdir / "refine" / f"{spec.stem}.refined.scmg"
    echo(f"\nrefine {spec}:")
    run = run_refine(spec, refined, report=outdir / "refine" / "report.md", defines=defines)
    echo(run.output)
    if run.exit_code != 0:
        return run.exit_code
    echo(f"\ncheck {refined}:")
    report = check_model(refined, defines=defines)
    echo(report.table())
    shield = write_shield(refined, outdir / "shield.npz", defines=defines)
    echo(f"\nshield: {shield.summary()}\n  wrote {outdir / 'shield.npz'}")
    return 1 if report.failed else 0


def load_for_check(model: Path, props: Path | None, defines: dict[str, str]) -> tuple[Game, tuple, Path | None]:
    """The game to check, the properties the importer had to skip (with reasons), and the
    properties file read.

    A PRISM model takes its properties from ``props`` or, when omitted, ``MODEL.props`` beside it."""
    if not is_prism_model(model):
        if props is not None:
            raise SpecError("a spec carries its own properties; give a PROPS file only with a PRISM model")
        return load(model, defines), (), None
    from scmgc.diagnostics import DiagnosticBag
    from scmgc.prism_import import define_constants, load_model, read_properties

    # -D names constants of the model or of the properties file, as PRISM's -const does: the
    # model's own are defined on the model read once, the rest go to the properties file.
    game = load_model(model)
    bag = DiagnosticBag()
    game = define_constants(game, {k: v for k, v in defines.items() if game.constant(k) is not None}, str(model), bag)
    bag.raise_if_errors()
    props = props or next((p for p in (model.with_suffix(".props"), Path(f"{model}.props")) if p.exists()), None)
    if props is None:
        return game, (), None
    try:
        text = props.read_text(encoding="utf-8")
    except OSError as err:
        raise SpecError(f"cannot read properties file `{props}`: {err.strerror}") from None
    prop_defines = {k: v for k, v in defines.items() if game.constant(k) is None}
    read = read_properties(text, game, str(props), prop_defines, on_unsupported="collect")
    game = replace(game, constants=game.constants + read.constants, labels=game.labels + read.labels,
                   properties=game.properties + read.properties)
    return game, read.skipped, props


def check_model(model: Path, props: Path | None = None, defines: dict[str, str] | None = None, *,
                engine: str = "embedded", model_type: str | None = None, snapshot: Path | None = None,
                horizon: int | None = None, strategy: Path | None = None, strategy_property: str | None = None):
    """`scmgc check`: verify a spec's (or a PRISM model's) properties; returns a CheckReport.

    ``strategy``: also write a memoryless strategy for ``strategy_property`` (default: the first
    P or R property) there (.json or .csv, see docs/strategies.md)."""
    import tempfile

    from scmgc import check_report
    from scmgc.passes.runtime_snapshot import at_runtime

    defines = defines or {}
    if strategy is not None and engine != "embedded":
        raise SpecError(f"--export-strategy needs the embedded engine, not `{engine}`")
    if engine == "storm" and model_type is None and not is_prism_model(model):
        model_type = "mdp"  # Storm reads no csg; the mdp target is the one it checks
    game, skipped, props = load_for_check(model, props, defines)
    game = at_runtime(derive(game, model_type), snapshot, horizon)
    skipped_rows = tuple(
        check_report.PropertyRow(None, s.text, None, None, None, s.reason, 0.0) for s in skipped
    )
    if engine == "embedded":
        report = _check_embedded(game, strategy, strategy_property, _exploration_depth(game, horizon))
    else:
        from scmgc.engines import check_with_engine, read_properties_file
        from scmgc.ir.printer import print_property

        if is_prism_model(model) and snapshot is None and horizon is None and model_type is None:
            # The user's own files, as the external tool would read them.
            properties = read_properties_file(props) if props is not None else []
            result = check_with_engine(engine, model, properties, defines)
            skipped_rows = ()  # the external engine reports on every item itself
        else:
            properties = [print_property(p) for p in game.properties]
            from scmgc.backends.prism import write_prism

            with tempfile.TemporaryDirectory(prefix="scmgc-") as tmp:
                model_path, _ = write_prism(game, Path(tmp))
                result = check_with_engine(engine, model_path, properties, defines)
        report = check_report.from_engine(result, game.properties)
    return replace(report, rows=report.rows + skipped_rows)


def _exploration_depth(game: Game, horizon: int | None) -> int | None:
    """How deep to explore for ``--horizon k``: k steps suffice when every property is one
    k-bounded operator over state formulas (a nested operator would look past the horizon, and
    the states at the horizon count as deadlocks)."""
    from scmgc.ir.expr import LabelRef
    from scmgc.ir.props import ProbOp, RewardOp

    if horizon is None:
        return None
    for prop in game.properties:
        nodes = list(prop.formula.walk())
        if sum(isinstance(n, (ProbOp, RewardOp)) for n in nodes) > 1 or LabelRef("deadlock") in nodes:
            return None
    return horizon


def _check_embedded(game: Game, strategy: Path | None = None, strategy_property: str | None = None,
                    depth: int | None = None):
    """Explore once (``depth`` steps deep, or all), check every property, attach a witness to each
    failed safety-shaped one, and write the strategy asked for."""
    import time

    from scmgc import check_report
    from scmgc.verify import CheckResult, check_explored, explore
    from scmgc.verify.check import model_stats

    start = time.perf_counter()
    explored = explore(game, depth=depth)
    if strategy is not None:
        from scmgc.verify.strategy import select_property, synthesize, write_strategy

        write_strategy(synthesize(explored, select_property(game.properties, strategy_property)), strategy)
    results = tuple(check_explored(explored))
    report = check_report.from_embedded(CheckResult(model_stats(explored, time.perf_counter() - start), results))
    rows = tuple(
        replace(row, witness=_witness(explored, r)) if r.satisfied is False else row
        for row, r in zip(report.rows, results)
    )
    return replace(report, rows=rows)


def _witness(explored, result):
    """A shortest path into the states that make a failed property fail, where failing means a
    bad state is reachable: ``P..[F bad]`` (or ``U``) above its bound or expected value, ``P..[G
    good]`` below; None for other failures (a goal missed has no finite witness)."""
    from scmgc.ir.props import Eventually, Globally, ProbOp, Until
    from scmgc.refine.counterexample import shortest_witness
    from scmgc.refine.goals import SafetyGoal

    prop, f = result.property, result.property.formula
    if not isinstance(f, ProbOp) or not isinstance(f.path, (Eventually, Globally, Until)):
        return None
    if f.bound is not None:
        too_high = f.bound.op in ("<", "<=")
    elif prop.expect is not None and not isinstance(result.value, bool):
        too_high = result.value > prop.expect
    else:
        return None
    if too_high == isinstance(f.path, Globally):
        return None
    return shortest_witness(explored, explored.evaluate(SafetyGoal.of(prop, explored.game).bad))
