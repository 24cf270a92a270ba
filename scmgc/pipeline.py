"""The stages behind the CLI, as plain functions: spec → game IR → derived model type → files.

The CLI only parses options and prints; everything it does is callable (and tested) from here.
Each stage takes the command's :class:`scmgc.models.LoadedSpec` (or a path, loaded then), so a
command that runs several stages reads and parses its spec once.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

from scmgc.diagnostics import SpecError
from scmgc.ir.game import Game
from scmgc.models import LoadedSpec, is_prism_model, load_for_check, loaded
from scmgc.passes import derive

log = logging.getLogger(__name__)


def dump_ast(spec: Path | LoadedSpec) -> str:
    from scmgc.syntax.ast import dump

    spec = loaded(spec)
    if spec.ast is None:
        raise SpecError(f"`{spec.path}` is a PRISM-games model; --emit ast prints the AST of a spec",
                        hint="--emit ir prints the game IR of either")
    return dump(spec.ast)


def compile_targets(spec: Path | LoadedSpec, defines: dict[str, str] | None, model_type: str | None, target: str,
                    outdir: Path) -> list[Path]:
    """``scmgc compile``: the first model type into ``outdir``, each further declared one into
    ``outdir/<model type>/`` (as ``pipeline`` lays them out); returns the paths written. The gym
    target is one env module, built from the first model type."""
    spec = loaded(spec, defines)
    written: list[Path] = []
    types = (model_type,) if model_type is not None else spec.model_types
    if target == "drn":  # Storm's explicit format holds no games: the declared mdp, else the first type (an error)
        types = (model_type,) if model_type is not None else ("mdp",) if "mdp" in types else types[:1]
    for i, mt in enumerate(types[:1] if target in ("gym", "config") else types):
        written += write_target(spec.game(mt), target, outdir if i == 0 else outdir / mt, spec)
    return written


def write_target(game: Game, target: str, outdir: Path, spec: Path | LoadedSpec | None = None) -> list[Path]:
    """Write the files of one target; returns their paths. ``spec`` (the source of ``game``) gives
    the gym target the warehouse layer and the episode length (its default ``train`` block's
    ``max_steps``, as the warehouse env reads it) to emit as constants, and the config target its
    train blocks."""
    spec = None if spec is None else loaded(spec)
    if target == "config" and spec is not None:
        from scmgc.train.config_target import write_config

        return write_config(spec, game, outdir)
    if target == "prism":
        from scmgc.backends.prism import write_prism

        outdir.mkdir(parents=True, exist_ok=True)
        return list(write_prism(game, outdir))
    if target == "drn":
        from scmgc.engines.drn import write_drn_file

        return [write_drn_file(game, outdir)]
    if target == "gym":
        from scmgc.backends.gym import write_gym

        warehouse, max_steps = None, None
        if spec is not None:
            warehouse = spec.warehouse
            value = spec.train.settings()[0].get("max_steps")
            max_steps = int(value) if isinstance(value, (int, float)) else None
        return write_gym(game, outdir, warehouse, None if spec is None else str(spec.path), max_steps)
    raise SpecError(f"unknown target `{target}`")


def write_shield(spec: str | Path | LoadedSpec, output: str | Path, horizon: int | None = None, init: str | Path | None = None,
                 defines: dict[str, str] | None = None, kind: str = "full", explored=None):
    """``scmgc shield SPEC -o shield.npz [--horizon k --init snapshot.json] [--shield-kind K]``: the
    shield of the spec's (or PRISM model's) safety properties, written to ``output`` (a full-model
    shield; an online one is checked and returned, with nothing to write); returns the shield.
    ``explored``: the spec's game as written, explored by the caller, for a whole-model shield
    (the main job explores it once for its check and its shield)."""
    from scmgc.passes.runtime_snapshot import at_runtime
    from scmgc.shield import shield_for_game, shield_of_explored, shield_of_kind
    from scmgc.shield.provenance import provenance_of, sources_sha256
    from scmgc.train.run_spec import spec_sources

    if kind != "full" and (horizon is not None or init is not None):
        raise SpecError(f"--shield-kind {kind} is a shield for every state; --horizon and --init build a runtime "
                        f"shield of the full model", hint="drop --horizon/--init, or use --shield-kind full")
    spec = loaded(spec, defines)
    game = spec.base_game
    if init is not None:  # checked as `check --init` checks it: the spec's robots, walls and shelves too
        game = at_runtime(game, Path(init), None, spec.warehouse)
    if kind != "full":
        shield = shield_of_kind(game, kind)
    elif horizon is None and init is None:
        shield = shield_for_game(game) if explored is None else shield_of_explored(explored)
    else:
        shield = shield_for_game(game, horizon)
    if getattr(shield, "kind", "full") != "online":
        made = "full" if horizon is None and init is None else "runtime"
        digest = sources_sha256(spec_sources(spec))
        shield.save(output, provenance_of(digest, defines, game, made, horizon))
    return shield


def check_model(model: Path | LoadedSpec, props: Path | None = None, defines: dict[str, str] | None = None, *,
                engine: str = "embedded", model_type: str | None = None, snapshot: Path | None = None,
                horizon: int | None = None, strategy: Path | None = None, strategy_property: str | None = None,
                epsilon: float | None = None, max_iters: int | None = None,
                select: tuple[str, ...] = (), texts: tuple[str, ...] = (), sound: bool = False,
                precision: float | None = None, relative: bool = False, explored=None):
    """`scmgc check`: verify a spec's (or a PRISM model's) properties; returns a CheckReport.

    ``strategy``: also write a memoryless strategy for ``strategy_property`` (default: the first
    P or R property) there (.json or .csv, see docs/strategies.md). ``epsilon``, ``max_iters``:
    the embedded engine's convergence criterion (default: :data:`scmgc.verify.solve_mdp.DEFAULT`).
    ``texts`` (``--pf``) replace the model's properties; ``select`` (``--property``) names or
    1-based indices pick some. ``sound`` (``--sound``): lower and upper bounds within
    ``precision`` (absolute, or ``relative``) instead of plain value iteration (embedded engine).
    ``explored``: the spec's game as written, explored by the caller (the main job explores it once
    for its check and its shield): checked where the game checked has its commands (no snapshot,
    horizon, ``texts`` or other model type), else the game is explored here.
    """
    import tempfile

    from scmgc import check_report
    from scmgc.passes.runtime_snapshot import at_runtime
    from scmgc.property_selection import properties_from_text, select_properties

    defines = defines or {}
    source = model if isinstance(model, LoadedSpec) else None if is_prism_model(model) else loaded(model, defines)
    model = Path(model.path if isinstance(model, LoadedSpec) else model)
    if strategy is not None and engine != "embedded":
        raise SpecError(f"--export-strategy needs the embedded engine, not `{engine}`")
    convergence = _convergence(engine, epsilon, max_iters)
    bounds = _precision(engine, sound, precision, relative)
    if engine == "storm" and model_type is None and not is_prism_model(model):
        model_type = "mdp"  # Storm reads no csg; the mdp target is the one it checks
    game, skipped, props = load_for_check(model if source is None or source.is_prism else source, props, defines)
    if texts:
        game, skipped = properties_from_text(model, game, texts, defines), ()
    if select:
        game, skipped = replace(game, properties=select_properties(game.properties, select)), ()
    warehouse = None if snapshot is None or source is None else source.warehouse
    game = at_runtime(derive(_safety_expectations(game), model_type), snapshot, horizon, warehouse)
    skipped_rows = tuple(
        check_report.PropertyRow(None, s.text, None, None, None, s.reason, 0.0) for s in skipped
    ) + _dropped_rows(game)
    if engine == "embedded" and (snapshot is not None or horizon is not None):
        report = _check_runtime(game, strategy, strategy_property, horizon, convergence, bounds)
    elif engine == "embedded":
        # the spec's own commands (only properties changed): the caller's exploration is the game's
        same = explored is not None and source is not None and not source.is_prism and not texts and \
            game.model_type == source.base_game.model_type
        report = _check_embedded(game, strategy, strategy_property, _exploration_depth(game, horizon), convergence,
                                 bounds, replace(explored, game=game) if same else None)
    else:
        from scmgc.engines import check_with_engine, read_properties_file
        from scmgc.ir.printer import print_property

        if is_prism_model(model) and snapshot is None and horizon is None and model_type is None and not (
                select or texts):
            # The user's own files, as the external tool would read them.
            properties = read_properties_file(props) if props is not None else []
            result = check_with_engine(engine, model, properties, defines)
            skipped_rows = ()  # the external engine reports on every item itself
        else:
            properties = [print_property(p) for p in game.properties]
            from scmgc.backends.prism import write_prism

            with tempfile.TemporaryDirectory(prefix="scmgc-") as tmp:
                model_path, _ = write_prism(_k_step_model(game, horizon), Path(tmp))
                result = check_with_engine(engine, model_path, properties, defines)
        report = check_report.from_engine(result, game.properties)
    return replace(report, rows=report.rows + skipped_rows)


def _k_step_model(game: Game, horizon: int | None) -> Game:
    """What an external engine is given for ``--horizon k``: a csg stopped after as many steps as
    its properties look (scmgc/passes/step_counter.py), since it builds every reachable state;
    the game itself when a property is unbounded, without a horizon, or for an mdp/smg (whose
    unlabelled commands interleave, so no counter can count their steps)."""
    from scmgc.passes.step_counter import with_step_counter

    depth = _exploration_depth(game, horizon)
    return game if depth is None or game.model_type != "csg" else with_step_counter(game, depth)


def _convergence(engine: str, epsilon: float | None, max_iters: int | None):
    """The embedded engine's convergence criterion from ``--epsilon`` / ``--max-iters``."""
    from scmgc.verify.solve_mdp import DEFAULT, Convergence

    if epsilon is None and max_iters is None:
        return DEFAULT
    if engine != "embedded":
        raise SpecError(f"--epsilon and --max-iters set the embedded engine's value iteration, not `{engine}`'s")
    try:
        return Convergence(epsilon, DEFAULT.max_iters if max_iters is None else max_iters)
    except ValueError as err:
        raise SpecError(str(err), hint="e.g. --epsilon 1e-6 (PRISM-games' default) --max-iters 10000") from None


def _precision(engine: str, sound: bool, precision: float | None, relative: bool):
    """``--sound [--precision P] [--relative]`` as a :class:`scmgc.verify.sound.Precision`, or None."""
    from scmgc.verify.sound import DEFAULT_PRECISION, Precision

    if not sound:
        if precision is not None or relative:
            raise SpecError("--precision and --relative set the bounds of --sound", hint="add --sound")
        return None
    if engine != "embedded":
        raise SpecError(f"--sound is the embedded engine's, not `{engine}`'s", hint="drop --engine")
    try:
        return Precision(DEFAULT_PRECISION if precision is None else precision, relative)
    except ValueError as err:
        raise SpecError(str(err), hint="e.g. --sound --precision 1e-8") from None


def _safety_expectations(game: Game) -> Game:
    """``game`` with each ``safety`` query that has no ``expect`` expecting what refinement
    requires of it (``P..[F bad]`` 0, ``P..[G good]`` 1, a cost 0), so that check and refine
    judge it alike; one refinement cannot read keeps no expectation (its value is only shown)."""
    from scmgc.analysis.goals import SafetyGoal

    def judged(p):
        if p.tag != "safety" or p.expect is not None:
            return p
        try:
            required = SafetyGoal.of(p, game).required
        except SpecError:
            return p
        return p if required is None else replace(p, expect=required)

    return replace(game, properties=tuple(judged(p) for p in game.properties))


def _dropped_rows(game: Game) -> tuple:
    """Properties the derived model type cannot express (e.g. a split coalition in the mdp that
    Storm checks): listed as unsupported with the reason, never silently dropped."""
    from scmgc import check_report
    from scmgc.passes.to_mdp import dropped_properties

    return tuple(check_report.PropertyRow(None, text, None, None, None, why, 0.0)
                 for text, why in dropped_properties(game))


def _exploration_depth(game: Game, horizon: int | None) -> int | None:
    """How deep to explore for ``--horizon k``: as deep as the properties look (after their
    unbounded F/G/U/C were bounded to k), so that every value equals the full model's; None
    (the whole model) when one of them is unbounded, e.g. ``R [F phi]``."""
    from scmgc.verify.compile import ExprCompiler, constant_values
    from scmgc.verify.depth import exploration_depth

    if horizon is None:
        return None
    try:
        compiler = ExprCompiler({}, constant_values(game))
        return exploration_depth((p.formula for p in game.properties), lambda e: int(compiler.evaluate(e)),
                                 {label.name: label.expr for label in game.labels})
    except (SpecError, TypeError, ValueError):
        return None  # a bound that does not evaluate: the full exploration reports it


def _check_embedded(game: Game, strategy: Path | None = None, strategy_property: str | None = None,
                    depth: int | None = None, convergence=None, sound=None, explored=None):
    """Explore once (``depth`` steps deep, or all), check every property (``convergence``: value
    iteration's criterion, None for the engine's default), attach a witness to each failed
    safety-shaped one, and write the strategy asked for; ``explored``: ``game`` already explored."""
    import time

    from scmgc import check_report
    from scmgc.verify import CheckResult, check_explored, explore
    from scmgc.verify.check import initial_states, model_stats

    start = time.perf_counter()
    if explored is None:
        log.info("exploring %s (%s)%s ...", game.name, game.model_type,
                 "" if depth is None else f", {depth} steps deep")
        explored = explore(game, depth=depth)
    log.info("explored %d states, %d transitions in %.2f s; checking %d properties ...", explored.n_states,
             explored.n_transitions, time.perf_counter() - start, len(game.properties))
    if strategy is not None:
        from scmgc.verify.strategy import select_property, synthesize, write_strategy

        write_strategy(synthesize(explored, select_property(game.properties, strategy_property)), strategy)
    from scmgc.verify.solve_mdp import DEFAULT

    if sound is not None:
        results = tuple(check_explored(explored, convergence=convergence or DEFAULT, sound=sound))
    else:
        results = tuple(check_explored(explored, convergence=convergence or DEFAULT, warn_imprecise=True))
    report = check_report.from_embedded(CheckResult(model_stats(explored, time.perf_counter() - start), results,
                                                    initial_states(explored)))
    rows = tuple(
        replace(row, witness=_witness(explored, r)) if r.satisfied is False else row
        for row, r in zip(report.rows, results)
    )
    return replace(report, rows=rows)


def _check_runtime(game: Game, strategy: Path | None, strategy_property: str | None, horizon: int | None,
                   convergence, sound):
    """A runtime check: each property answered by an exact reduction where its conditions hold
    (:mod:`scmgc.runtime_check`), the others by the plain product, explored as deep as they look;
    every row says which answered it."""
    import time

    from scmgc import check_report
    from scmgc.ir.printer import print_expr
    from scmgc.runtime_check import Reduced, Refused, reduce_property
    from scmgc.verify.results import verdict

    start = time.perf_counter()
    if strategy is not None or sound is not None:
        why = Refused("--export-strategy reads the product's strategy" if strategy is not None
                      else "--sound bounds the product's value iteration")
        answers = [why for _ in game.properties]
    else:
        answers = [reduce_property(game, p) for p in game.properties]
    rest = tuple(p for p, a in zip(game.properties, answers) if not isinstance(a, Reduced))
    if rest or not game.properties:  # no property at all: the model's size is the report
        plain_game = replace(game, properties=rest)
        report = _check_embedded(plain_game, strategy, strategy_property, _exploration_depth(plain_game, horizon),
                                 convergence, sound)
    else:
        report = check_report.CheckReport("embedded", game.model_type, None, None, None, 0.0, ())
    plain = iter(report.rows)
    rows = tuple(
        check_report.PropertyRow(p.name, print_expr(p.formula), a.value, verdict(a.value, p.expect), p.expect, None,
                                 a.time_s, reduction=a.reduction, reduction_states=a.states, reduction_note=a.detail)
        if isinstance(a, Reduced)
        else replace(next(plain), reduction="none", reduction_note=f"plain product: {a.reason}")
        for p, a in zip(game.properties, answers)
    )
    return replace(report, rows=rows, time_s=time.perf_counter() - start)


def _witness(explored, result):
    """A shortest path into the states that make a failed property fail, where failing means a
    bad state is reachable: ``P..[F bad]`` (or ``U``) above its bound or expected value, ``P..[G
    good]`` below; None for other failures (a goal missed has no finite witness)."""
    from scmgc.analysis.counterexample import shortest_witness
    from scmgc.analysis.goals import SafetyGoal
    from scmgc.ir.props import Eventually, Globally, ProbOp, Until

    prop, f = result.property, result.property.formula
    if not isinstance(f, ProbOp) or not isinstance(f.path, (Eventually, Globally, Until)):
        return None
    if f.bound is not None:
        if result.value is not False:
            return None  # the bound holds (only `expect false` failed): no path violates it
        too_high = f.bound.op in ("<", "<=")
    elif prop.expect is not None and not isinstance(result.value, bool):
        too_high = result.value > prop.expect
    else:
        return None
    if too_high == isinstance(f.path, Globally):
        return None
    return shortest_witness(explored, explored.evaluate(SafetyGoal.of(prop, explored.game).bad))
