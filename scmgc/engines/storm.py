"""Storm (through stormpy) as an external engine for scmgc's PRISM models.

What Storm decides, and what this adapter does with the rest:

- ``mdp`` (and ``dtmc``/``ctmc``): checked as they are. A coalition ``<<...>>`` in a property is
  dropped: an MDP has no players, all of its choices belong to one coalition (the reading of
  scmgc's ``mdp`` target, where the robots act as one). A bound under a coalition asks for
  *some* joint strategy, so ``<<C>> P>=b`` is checked as ``Pmax>=b`` (see
  ``prism_text.drop_coalitions``). An empty coalition ``<<>>`` would make every choice
  adversarial and is reported unsupported.
- ``smg``: Storm builds it, but stormpy 2.0 returns no value for properties of games. A property
  whose coalition holds every player, or a property without coalition on a one-player game (the
  PRISM-games reading, see its ``mdp_rewards.nm`` test), is a property of the same model seen as
  an MDP, and is checked on that MDP. Any other property is reported unsupported.
- ``csg`` (and ``tptg``): Storm cannot read them; every property is reported unsupported.

Storm is an optional dependency, imported only when this engine runs.
"""

from __future__ import annotations

import re
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from time import perf_counter
from typing import Any, Iterator

from scmgc.diagnostics import Diagnostic, DiagnosticBag, SpecError, did_you_mean
from scmgc.engines.prism_text import (
    coalitions,
    drop_coalitions,
    is_constant_declaration,
    model_type,
    player_names,
    split_name,
)
from scmgc.engines.result import EngineModelStats, EnginePropertyResult, EngineResult

ENGINE = "storm"
STORM_MISSING = "Storm engine needs stormpy: pip install scmgc[storm]"
#: Model types stormpy's PRISM parser rejects.
UNREADABLE_TYPES = ("csg", "tptg")
USE_OTHER_ENGINE = "use the embedded engine or PRISM-games"
#: ``R{"cost"}``: a quoted reward-structure name, not a label.
_REWARD_NAME = re.compile(r'\{\s*"[^"]*"\s*\}')


@dataclass(frozen=True)
class _Route:
    """How one property goes to Storm: the formula to check and on which view of the model."""

    text: str
    name: str | None
    formula: str | None = None
    #: Check on the model seen as an MDP (an SMG whose coalition is every player).
    as_mdp: bool = False
    unsupported: str | None = None


def check_with_storm(
    model_path: Path, properties: list[str], constants: dict[str, str] | None = None
) -> EngineResult:
    """Build ``model_path`` with Storm and check each property in its initial state.

    ``properties`` are items of a properties file (see ``prism_text.split_properties``):
    properties, possibly named (``"P1": ...``), and ``const`` declarations for property
    constants. ``constants`` gives values to undefined model and property constants.
    Raises SpecError for an unreadable model, unknown or missing constants and unknown labels.
    """
    model_path = Path(model_path)
    try:
        text = model_path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise SpecError(f"cannot read model file {model_path}: {error}") from None
    kind = model_type(text)
    declarations = [p for p in properties if is_constant_declaration(p)]
    items = [p for p in properties if not is_constant_declaration(p)]

    if kind in UNREADABLE_TYPES:
        reason = f"Storm cannot read {kind} models (concurrent games); {USE_OTHER_ENGINE}"
        return EngineResult(ENGINE, None, tuple(_unsupported(p, reason) for p in items), 0.0)

    stormpy = _import_stormpy()
    bag = DiagnosticBag()
    routes = [_route(p, kind, player_names(text), bag) for p in items]
    bag.raise_if_errors()
    with _quiet(stormpy):
        start = perf_counter()
        try:
            program = stormpy.parse_prism_program(model_path, prism_compatibility=True)
        except RuntimeError as error:
            if kind != "smg":
                raise SpecError(f"Storm cannot parse {model_path}: {_storm_message(error)}") from None
            # Storm's smg grammar is narrower than PRISM-games' (e.g. a player owning nothing).
            reason = f"Storm cannot parse this smg: {_storm_message(error)}; {USE_OTHER_ENGINE}"
            return EngineResult(ENGINE, None, tuple(_unsupported(p, reason) for p in items), 0.0)
        if declarations:
            _storm_call(lambda: stormpy.parse_properties("".join(d + ";" for d in declarations), program),
                        f"invalid constant declaration in properties: {'; '.join(declarations)}")
        parsed, routes = _parse_formulas(stormpy, program, routes)
        program, parsed = _instantiate(stormpy, program, parsed, constants or {}, declarations)
        model, parsed, routes = _storm_call(lambda: _build_checkable(stormpy, program, parsed, routes),
                                            f"Storm could not build {model_path}")
        build_time = perf_counter() - start
        mdp_view = _as_mdp(stormpy, model) if any(r.as_mdp for r in routes if r.unsupported is None) else model
        results = tuple(
            _check(stormpy, mdp_view if route.as_mdp else model, parsed.get(i), route)
            for i, route in enumerate(routes)
        )
    return EngineResult(ENGINE, _stats(model), results, build_time)


def sound_environment(precision: float = 1e-6, relative: bool = False) -> Any:
    """Storm's solver settings for a sound answer, as ``scmgc check --sound`` asks for one:
    soundness forced (Storm picks its sound min-max method), ``precision`` absolute unless
    ``relative`` (Storm's default criterion is relative)."""
    stormpy = _import_stormpy()
    env = stormpy.Environment()
    solver = env.solver()
    solver.force_soundness = True
    minmax = solver.min_max()
    minmax.precision = stormpy.Rational(precision)
    minmax.relative_termination_criterion = relative
    return env


def _import_stormpy() -> Any:
    try:
        import stormpy
    except ImportError:
        raise SpecError(STORM_MISSING) from None
    return stormpy


@contextmanager
def _quiet(stormpy: Any) -> Iterator[None]:
    """Silence Storm's logger (it prints to stdout); its errors reach us as exceptions anyway."""
    developer = stormpy.developer
    previous = developer.get_log_level()
    developer.set_log_level(developer.LogLevel.OFF)
    try:
        yield
    finally:
        developer.set_log_level(previous)


def _storm_call(call: Any, context: str) -> Any:
    try:
        return call()
    except RuntimeError as error:
        raise SpecError(f"{context}: {_storm_message(error)}") from None


def _storm_message(error: Exception) -> str:
    """Storm's message without its exception class prefix, on one line."""
    message = re.sub(r"^\w+Exception:\s*", "", str(error).strip())
    return " ".join(message.split())


def _route(prop: str, kind: str | None, players: tuple[str, ...], bag: DiagnosticBag) -> _Route:
    name, body = split_name(prop)
    groups = coalitions(body)
    if "filter(" in body:
        return _Route(prop, name, unsupported=f"the Storm adapter does not apply filter(...); {USE_OTHER_ENGINE}")
    if kind != "smg":
        if any(not group for group in groups):
            return _Route(prop, name, unsupported="an empty coalition <<>> on a model without players "
                          "makes every choice adversarial; write Pmin/Rmin instead")
        return _Route(prop, name, formula=drop_coalitions(body))
    members = [_resolve_players(group, players, prop, bag) for group in groups]
    if not groups and len(players) == 1:
        return _Route(prop, name, formula=body, as_mdp=True)
    if groups and all(group == set(players) for group in members):
        return _Route(prop, name, formula=drop_coalitions(body), as_mdp=True)
    if not players:
        reason = "the smg declares no players (player ... endplayer)"
    elif not groups:
        reason = f"no coalition on a game of {len(players)} players; name the coalition, e.g. <<{players[0]}>>"
    else:
        outside = sorted(set(players) - set().union(*members))
        opponents = f"player {outside[0]} plays" if len(outside) == 1 else f"players {', '.join(outside)} play"
        reason = (f"Storm does not solve games (stormpy returns no value for smg properties), and "
                  f"{opponents} against the coalition; {USE_OTHER_ENGINE}")
    return _Route(prop, name, unsupported=reason)


def _resolve_players(group: tuple[str, ...], players: tuple[str, ...], prop: str, bag: DiagnosticBag) -> set[str]:
    """Coalition members as player names; rPATL also allows 1-based indices and ``*`` (all)."""
    resolved = set()
    for member in group:
        if member == "*":  # PRISM-games' coalition of all players
            resolved.update(players)
        elif member.isdigit() and 1 <= int(member) <= len(players):
            resolved.add(players[int(member) - 1])
        elif member in players:
            resolved.add(member)
        else:
            bag.error(f"unknown player `{member}` in coalition of property `{prop}`",
                      hint=did_you_mean(member, players) or f"players: {', '.join(players) or 'none'}")
    return resolved


def _parse_formulas(stormpy: Any, program: Any, routes: list[_Route]) -> tuple[dict[int, Any], list[_Route]]:
    """Storm's parse of each routed formula; one it cannot parse becomes unsupported, not fatal."""
    labels = {label.name for label in program.labels} | {"init", "deadlock"}
    bag = DiagnosticBag()
    parsed: dict[int, Any] = {}
    checked: list[_Route] = []
    for index, route in enumerate(routes):
        if route.formula is not None:
            for label in re.findall(r'"([^"]+)"', _REWARD_NAME.sub("", route.formula)):
                if label not in labels:
                    bag.error(f"unknown label \"{label}\" in property `{route.text}`",
                              hint=did_you_mean(label, labels) or f"labels: {', '.join(sorted(labels))}")
            try:
                parsed[index] = stormpy.parse_properties(route.formula, program)[0]
            except RuntimeError as error:
                route = _Route(route.text, route.name,
                               unsupported=f"Storm cannot parse this property: {_storm_message(error)}")
        checked.append(route)
    bag.raise_if_errors()
    return parsed, checked


def _instantiate(stormpy: Any, program: Any, parsed: dict[int, Any], constants: dict[str, str],
                 declarations: list[str]) -> tuple[Any, dict[int, Any]]:
    declared = {c.name for c in program.constants} | {
        m.group(1) for d in declarations if (m := re.search(r"(\w+)\s*(=.*)?$", d.strip()))
    }
    bag = DiagnosticBag()
    for name in constants:
        if name not in declared:
            bag.error(f"unknown constant `{name}`", hint=did_you_mean(name, declared)
                      or f"constants: {', '.join(sorted(declared)) or 'none'}")
    bag.raise_if_errors()
    if constants:
        definitions = ",".join(f"{name}={value}" for name, value in constants.items())
        program, instantiated = _storm_call(
            lambda: stormpy.instantiate_constants(program, definitions, list(parsed.values())),
            f"invalid constant values {definitions}")
        parsed = dict(zip(parsed, instantiated))
    missing = {str(v.name) for v in program.get_undefined_constants()} if program.has_undefined_constants else set()
    for prop in parsed.values():
        missing |= {str(v.name) for v in prop.get_undefined_constants()}
    if missing:
        names = sorted(missing)
        raise SpecError(Diagnostic(f"constants without a value: {', '.join(names)}",
                                   hint=f"give each a value, e.g. -D {names[0]}=1"))
    return program, parsed


def _build(stormpy: Any, program: Any, formulas: list[Any]) -> Any:
    """The whole model, with the labels and reward structures ``formulas`` need. Storm's builder
    makes the targets of a *single* formula absorbing (its successors unexplored: fewer states
    than the model has, e.g. 44 of 46); with two or more it builds every reachable state, so a
    single formula is passed twice."""
    if not formulas:
        return stormpy.build_model(program)
    return stormpy.build_model(program, formulas * 2 if len(formulas) == 1 else formulas)


def _build_checkable(stormpy: Any, program: Any, parsed: dict[int, Any],
                     routes: list[_Route]) -> tuple[Any, dict[int, Any], list[_Route]]:
    """The model, built for the formulas Storm can build it for; each one it cannot (e.g.
    ``Rmin=? [...]`` without a name where the model has several reward structures) becomes
    unsupported with Storm's reason instead of failing the others. Only when the build fails is
    each formula tried on its own."""
    try:
        return _build(stormpy, program, list(parsed.values())), parsed, routes
    except RuntimeError:
        if len(parsed) < 2:
            raise
    kept: dict[int, Any] = {}
    routes = list(routes)
    for index, formula in parsed.items():
        try:
            _build(stormpy, program, [formula])
            kept[index] = formula
        except RuntimeError as error:
            route = routes[index]
            routes[index] = _Route(route.text, route.name, unsupported=f"Storm: {_storm_message(error)}")
    return _build(stormpy, program, list(kept.values())), kept, routes


def _as_mdp(stormpy: Any, model: Any) -> Any:
    """The same states, choices, labels and rewards, with every choice under one controller."""
    models = stormpy.models
    components = models.SparseModelComponents[float](
        transition_matrix=model.transition_matrix,
        state_labeling=model.labeling,
        reward_models=model.reward_models,
    )
    return models.SparseMdp[float](components)


def _check(stormpy: Any, model: Any, prop: Any, route: _Route) -> EnginePropertyResult:
    if route.unsupported is not None:
        return _unsupported(route.text, route.unsupported)
    start = perf_counter()
    try:
        result = stormpy.model_checking(model, prop, only_initial_states=True)
    except RuntimeError as error:
        return EnginePropertyResult(route.text, route.name, None, f"Storm: {_storm_message(error)}",
                                    perf_counter() - start)
    elapsed = perf_counter() - start
    if result is None:
        return EnginePropertyResult(route.text, route.name, None,
                                    f"Storm returned no result for this property; {USE_OTHER_ENGINE}", elapsed)
    if result.is_qualitative():
        values = {bool(result[s]) for s in model.initial_states}
    else:
        values = {float(result.get_value(s)) for s in model.initial_states}
    if len(values) != 1:
        return EnginePropertyResult(route.text, route.name, None,
                                    f"the value differs across the {len(model.initial_states)} initial states "
                                    f"({min(values)} to {max(values)})", elapsed)
    return EnginePropertyResult(route.text, route.name, values.pop(), None, elapsed)


def _unsupported(prop: str, reason: str) -> EnginePropertyResult:
    name, _ = split_name(prop)
    return EnginePropertyResult(prop, name, None, reason, 0.0)


def _stats(model: Any) -> EngineModelStats:
    kind = str(model.model_type).rsplit(".", 1)[-1].lower()
    # stormpy's is_nondeterministic_model is False for an SMG, whose states still have choices.
    choices = None if kind in ("dtmc", "ctmc") else model.nr_choices
    return EngineModelStats(model.nr_states, model.nr_transitions, choices, kind)
