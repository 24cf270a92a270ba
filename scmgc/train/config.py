"""Training configs resolved: the classes (:mod:`~scmgc.train.config_classes`, one per algorithm as
:mod:`~scmgc.train.registry` pairs them) filled from layers of settings (docs/training.md).

A config is resolved from layers, later ones winning: the dataclass defaults, the spec's
``train { ... }`` block (every algorithm's), its ``train ALGO { ... }`` block, a YAML file
(``--config``), then the command line. A key no
config has, or a value of the wrong type, is a :class:`SpecError` at the spec's or the YAML's
position.

>>> cfg = resolve("seac", {"lr": 0.001})
>>> cfg.lr, cfg.n_steps, cfg.seac_lambda
(0.001, 5, 1.0)
>>> resolve("scpo", {"kl_bound": "big"})
Traceback (most recent call last):
...
scmgc.diagnostics.SpecError: error: `kl_bound` of `train scpo` is a float, not "big"
"""

from __future__ import annotations

import dataclasses
from dataclasses import fields
from pathlib import Path
from typing import Any, Mapping, Sequence

from scmgc.diagnostics import Diagnostic, DiagnosticBag, SpecError, Span, brief, did_you_mean
from scmgc.train import registry
from scmgc.train.config_classes import (  # noqa: F401 (re-exported: their home before the registry)
    A2CConfig, CommonConfig, ConstrainedConfig, MAPPOLagConfig, SCPOConfig,
)
from scmgc.train.config_ranges import MAX_SEEDS, MEMORY_SIZED, RANGES, problem
from scmgc.train.counts import parse_count


def config_fields(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in fields(cls)}


#: The settings that take one of a few words.
FIELD_CHOICES: dict[str, tuple[str, ...]] = {"shield_kind": ("auto", "online", "full")}


def _coerce(algo: str, name: str, value: Any, default: Any) -> Any:
    """``value`` as the type of the field's default, in the field's range, or a clear error."""
    what = f"`{name}` of `train {algo}`"
    if isinstance(default, bool):
        if isinstance(value, bool):
            return value
        if value in ("on", "off"):
            return value == "on"
        raise SpecError(f"{what} is true or false, not {brief(value)}")
    kind = type(default) if isinstance(default, (int, float)) else None
    if isinstance(default, int):
        if isinstance(value, (float, str)) and not isinstance(value, bool):  # `steps = 2e6`; YAML's `5e4` is text
            try:
                value = parse_count(value)
            except ValueError as err:
                raise SpecError(f"{what} is an integer, not {brief(value)}", hint=str(err)) from None
        if not isinstance(value, int) or isinstance(value, bool):
            raise SpecError(f"{what} is an integer, not {brief(value)}")
    elif isinstance(default, float):
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise SpecError(f"{what} is a float, not {brief(value)}")
        value = float(value)
    if kind is not None:
        accepted = problem(kind, RANGES.get(name), value)
        if accepted:
            raise SpecError(f"{what} must be {accepted}, not {brief(value)}")
        return value
    if isinstance(default, str):
        choices = FIELD_CHOICES.get(name, ())
        if isinstance(value, str) and (not choices or value in choices):
            return value
        raise SpecError(f"{what} is one of {', '.join(choices)}, not {brief(value)}")
    if isinstance(default, tuple):
        items = value if isinstance(value, (list, tuple)) else [value]
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in items):
            raise SpecError(f"{what} is a list of integers, not {brief(value)}")
        if not 1 <= len(items) <= MAX_SEEDS:
            raise SpecError(f"{what} lists 1 to {MAX_SEEDS} seeds, not {len(items)}")
        for v in items:
            accepted = problem(int, RANGES.get(name), v)
            if accepted:
                raise SpecError(f"{what}: each seed must be {accepted}, not {brief(v)}")
        return tuple(items)
    if isinstance(value, Mapping) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                          for v in value.values()):
        for key, v in value.items():
            accepted = problem(float, RANGES.get(name), float(v))
            if accepted:
                raise SpecError(f"`{name}.{str(key)[:40]}` of `train {algo}` must be {accepted}, not {brief(v)}")
        return {str(k): float(v) for k, v in value.items()}
    raise SpecError(f"{what} maps cost names to limits, e.g. {{ collision = 0 }}, not {brief(value)}")


def resolve(algo: str, *layers: Mapping[str, Any], spans: Mapping[str, Span] | None = None,
            layer_spans: Sequence[Mapping[str, Span]] | None = None) -> CommonConfig:
    """The ``algo`` config with ``layers`` of settings applied in order. ``spans`` gives a key's
    position (the spec's or the YAML's) for the error it causes; ``layer_spans``, one mapping per
    layer, gives it per layer (a key set in both the spec and the YAML is then reported where
    the bad value is)."""
    cls = registry.lookup(algo).config
    known = config_fields(cls)
    defaults = cls()
    values: dict[str, Any] = {}
    bag = DiagnosticBag()
    for n, layer in enumerate(layers):
        where = layer_spans[n] if layer_spans is not None else (spans or {})
        for key, value in layer.items():
            span = where.get(key)
            if key not in known:
                name = str(key)[:60]
                bag.error(f"`train {algo}` has no setting `{name}`", span,
                          hint=did_you_mean(name, list(known)) or f"settings: {', '.join(known)}")
                continue
            try:
                values[key] = _coerce(algo, key, value, getattr(defaults, key))
            except SpecError as err:
                bag.extend([Diagnostic(err.diagnostics[0].message, span, hint=err.diagnostics[0].hint)])
    bag.raise_if_errors()
    return cls(**values)


def spec_train_block(spec, algo: str) -> tuple[dict[str, Any], dict[str, Span]]:
    """The spec's settings for ``algo`` and their spans: its ``train { ... }`` block with its
    ``train ALGO { ... }`` block over it (``mappo-lag`` may be written ``mappo_lag``). ``spec``:
    a path or a :class:`scmgc.models.LoadedSpec` (a PRISM model has no blocks). A setting of the
    default block that only other algorithms have is theirs, not an error for ``algo``; one that
    no algorithm has is (:func:`resolve` names it)."""
    from scmgc.models import loaded

    own = set(config_fields(registry.lookup(algo).config))
    others = {name for cls in registry.config_classes() for name in config_fields(cls)} - own
    return loaded(spec).train.settings(algo, frozenset(others))


#: A config file larger than this is refused unread (a resolved config is about 3 KB).
MAX_CONFIG_BYTES = 100_000


def read_yaml(path: Path) -> tuple[dict[str, Any], dict[str, Span]]:
    """A YAML config file's top-level mapping and each key's position. Aliases (``*name``) are
    refused: a config has no use for them, and nested ones expand exponentially (a "billion
    laughs" file of a few hundred bytes)."""
    import yaml

    try:
        size = path.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise SpecError(f"config file `{path}` is {size:,} bytes; scmgc reads configs of at most "
                            f"{MAX_CONFIG_BYTES:,} bytes", Span(str(path), 1, 1))
        text = path.read_text(encoding="utf-8")
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: linear where PyYAML's scanner is not
        _check_events(path, yaml.parse(text, Loader=loader))
        node = yaml.compose(text, Loader=loader)
        data = yaml.load(text, Loader=loader)
    except OSError as err:
        raise SpecError(f"cannot read config file `{path}`: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise SpecError(f"config file `{path}` is not UTF-8 text (byte {err.start})") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        problem_text = str(getattr(err, "problem", None) or err)[:200]
        raise SpecError(f"config file `{path}` is not valid YAML: {problem_text}", _mark_span(path, mark)) from None
    if node is None:
        return {}, {}
    if not isinstance(node, yaml.MappingNode) or not isinstance(data, dict):
        raise SpecError(f"config file `{path}` must be a mapping of settings", _mark_span(path, node.start_mark))
    spans = {}
    for key, _ in node.value:
        if not isinstance(key, yaml.ScalarNode):
            raise SpecError(f"config file `{path}`: a setting's name is a word, not a {key.id}",
                            _mark_span(path, key.start_mark))
        spans[key.value] = _mark_span(path, key.start_mark)
    data.pop("algo", None)
    return {str(k): v for k, v in data.items()}, spans


#: Settings nest at most two deep (``cost_limit: {collision: 0}``); deeper input is refused early.
MAX_CONFIG_DEPTH = 8


def _check_events(path: Path, events) -> None:
    """Refuse an alias or nesting past :data:`MAX_CONFIG_DEPTH` from the event stream, before
    anything is composed (the parser is lazy: a hostile file costs what it takes to reach the problem)."""
    import yaml

    depth = 0
    for event in events:
        if isinstance(event, yaml.AliasEvent):
            raise SpecError(f"config file `{path}` uses the YAML alias `*{str(event.anchor)[:40]}`; configs take "
                            f"no anchors or aliases", _mark_span(path, event.start_mark),
                            hint="write each setting's value out")
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_CONFIG_DEPTH:
                raise SpecError(f"config file `{path}` nests deeper than {MAX_CONFIG_DEPTH} levels; a config's "
                                f"settings nest at most two", _mark_span(path, event.start_mark))
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def _mark_span(path: Path, mark) -> Span | None:
    return Span(str(path), mark.line + 1, mark.column + 1) if mark is not None else None


def to_plain(cfg: CommonConfig) -> dict[str, Any]:
    """The config as YAML-able data (tuples as lists)."""
    out = dataclasses.asdict(cfg)
    return {k: list(v) if isinstance(v, tuple) else (dict(v) if isinstance(v, Mapping) else v) for k, v in out.items()}


def render_yaml(algo: str, cfg: CommonConfig, header: str = "") -> str:
    """The resolved config as YAML, every setting preceded by its documentation."""
    import yaml

    lines = [f"# {line}" if line else "#" for line in header.splitlines()] + [f"algo: {algo}"]
    docs = field_docs(type(cfg))
    for key, value in to_plain(cfg).items():
        lines.append(f"# {docs.get(key, '')}")
        text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip().removesuffix("...").strip()
        lines.append(f"{key}: {text}")
    return "\n".join(lines) + "\n"


def settings_table() -> list[tuple[str, str, str, str]]:
    """Every setting of every algorithm once: (name, type, accepted values, documentation), the
    rows of docs/training.md's table of settings (a test holds the doc to it)."""
    rows: dict[str, tuple[str, str, str, str]] = {}
    for cls in dict.fromkeys((CommonConfig, ConstrainedConfig, *registry.config_classes())):
        docs, defaults = field_docs(cls), cls()
        for f in fields(cls):
            if f.name in rows:
                continue
            default, rng = getattr(defaults, f.name), RANGES.get(f.name)
            if isinstance(default, bool):
                kind, accepted = "boolean", "true, false"
            elif isinstance(default, (int, float)):
                kind, accepted = ("integer" if isinstance(default, int) else "number"), rng.describe(type(default))
                if f.name in MEMORY_SIZED:
                    accepted += " that fits in memory"
            elif isinstance(default, str):
                kind, accepted = "word", ", ".join(FIELD_CHOICES[f.name])
            elif isinstance(default, tuple):
                kind, accepted = "list of integers", f"1 to {MAX_SEEDS} seeds, each {rng.describe(int)}"
            else:
                kind, accepted = "cost name: number", f"each limit {rng.describe(float)}"
            rows[f.name] = (f.name, kind, accepted, docs.get(f.name, ""))
    return list(rows.values())


def field_docs(cls: type) -> dict[str, str]:
    """Each field's docstring (the string literal after it in the class body, base classes too)."""
    import ast
    import inspect
    import textwrap

    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        body = ast.parse(textwrap.dedent(inspect.getsource(klass))).body[0].body
        for stmt, nxt in zip(body, body[1:]):
            if isinstance(stmt, ast.AnnAssign) and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
                out[stmt.target.id] = " ".join(str(nxt.value.value).split())
    return out
