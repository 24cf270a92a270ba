"""Training configs: one kw-only dataclass per algorithm, a docstring per field (docs/training.md).

A config is resolved from three layers, later ones winning: the dataclass defaults, the spec's
``train ALGO { ... }`` block, a YAML file (``--config``), then the command line. A key no
config has, or a value of the wrong type, is a :class:`SpecError` at the spec's or the YAML's
position.

>>> cfg = resolve("seac", {"lr": 0.001})
>>> cfg.lr, cfg.n_steps, cfg.seac_lambda
(0.001, 5, 1.0)
>>> resolve("scpo", {"kl_bound": "big"})
Traceback (most recent call last):
...
scmgc.diagnostics.SpecError: error: `kl_bound` of `train scpo` is a float, not 'big'
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

from scmgc.diagnostics import Diagnostic, DiagnosticBag, SpecError, Span, did_you_mean

ALGORITHMS = ("scpo", "mappo-lag", "seac", "snac", "iac")


@dataclass(frozen=True, kw_only=True)
class CommonConfig:
    """What every algorithm shares: the budget, the envs, the networks, logging."""

    steps: int = 200_000
    """Env steps to train for (all copies together)."""
    seeds: tuple[int, ...] = (0,)
    """One run per seed; the seed fixes the networks' initialisation, sampling and the envs."""
    num_envs: int = 64
    """Copies of the env stepped together (B of the vector env)."""
    gamma: float = 0.99
    """Discount of returns and advantages."""
    hidden: int = 64
    """Width of the two hidden layers of every actor and critic."""
    shield: bool = False
    """Mask unsafe joint actions with the verified shield during rollouts and evaluation."""
    shield_kind: str = "auto"
    """Which shield (docs/shields.md): online (one-step check; refused where its lemma fails), full
    (the whole model's winning region), auto (online where the lemma holds, else full)."""
    max_steps: int = 500
    """Episode length of the env (truncation)."""
    checkpoint_every: int = 50
    """Write a checkpoint every this many updates (and on Ctrl-C / SIGTERM)."""
    verify_every: int = 0
    """Verify the policy (docs/training.md, "Policy verification") every this many updates; 0: never."""
    verify_episodes: int = 1000
    """Episodes of statistical model checking in each verification during training."""
    cost_limit: Mapping[str, float] = field(default_factory=dict)
    """Per cost name, its limit c_j (per agent, per episode); defaults to the spec's ``limit``."""


@dataclass(frozen=True, kw_only=True)
class ConstrainedConfig(CommonConfig):
    """What SCPO and MAPPO-Lagrangian share: rollouts, GAE, critics with replay, multipliers."""

    rollout_length: int = 64
    """Steps per env copy per iteration (a batch is rollout_length x num_envs transitions)."""
    gae_lambda: float = 0.95
    """GAE's lambda for the reward and cost advantages."""
    critic_lr: float = 5e-4
    """Adam step size of the reward and cost critics."""
    critic_epochs: int = 5
    """Passes over the critics' replay sample per iteration."""
    critic_minibatches: int = 4
    """Minibatches per critic pass."""
    replay_rollouts: int = 1
    """The critics' replay buffer: the last this many rollouts (1: on-policy)."""
    lagrange_lr: float = 0.05
    """Step size of each Lagrange multiplier's ascent on (episode cost - limit)."""
    lagrange_init: float = 0.0
    """Initial value of every Lagrange multiplier."""


@dataclass(frozen=True, kw_only=True)
class SCPOConfig(ConstrainedConfig):
    """SCPO, the paper's Algorithm 1 (docs/training.md); defaults after MACPO (Gu et al.)."""

    shield: bool = True
    """On by default for SCPO: the verified model guides training, hard costs are 0 throughout."""
    replay_rollouts: int = 4
    """The critics' replay buffer: the last this many rollouts (Algorithm 1, lines 6-7)."""
    kl_bound: float = 0.01
    """delta: the expected-KL trust region of each agent's step (MACPO's target_kl)."""
    cg_iters: int = 10
    """Conjugate-gradient iterations solving H x = g."""
    cg_damping: float = 0.1
    """Added to the Fisher-vector product (H + damping I) for a stable solve."""
    fvp_subsample: int = 5
    """Fisher-vector products on every this-many-th sample (OpenAI Baselines' TRPO: 5); 1: all."""
    line_search_steps: int = 10
    """Backtracking line search: the most step shrinkings (by ``line_search_coef``)."""
    line_search_coef: float = 0.8
    """Backtracking factor alpha^j = coef^j."""


@dataclass(frozen=True, kw_only=True)
class MAPPOLagConfig(ConstrainedConfig):
    """MAPPO-Lagrangian (Gu et al.): clipped PPO on A_r - lambda A_c, sequential agent updates."""

    clip: float = 0.2
    """PPO's ratio clip epsilon."""
    ppo_epochs: int = 5
    """Passes over the batch per agent per iteration."""
    minibatches: int = 1
    """Minibatches per pass (MAPPO's num_mini_batch)."""
    lr: float = 5e-4
    """Adam step size of the actors."""
    entropy_coef: float = 0.01
    """Entropy bonus."""
    max_grad_norm: float = 10.0
    """Gradient clipping of the actors."""


@dataclass(frozen=True, kw_only=True)
class A2CConfig(CommonConfig):
    """IAC, SNAC and SEAC: A2C with n-step returns, the SEAC code base's defaults."""

    n_steps: int = 5
    """Steps per env copy per update: n-step returns bootstrapped from the critic."""
    lr: float = 3e-4
    """Adam step size (SEAC: 3e-4)."""
    adam_eps: float = 0.001
    """Adam epsilon (SEAC: 0.001)."""
    entropy_coef: float = 0.01
    """Entropy bonus (SEAC: 0.01)."""
    value_coef: float = 0.5
    """Weight of the critic loss (SEAC: 0.5)."""
    max_grad_norm: float = 0.5
    """Gradient clipping (SEAC: 0.5)."""
    seac_lambda: float = 1.0
    """SEAC's weight of the other agents' experience (lambda = 1); IAC and SNAC use 0."""


CONFIGS: dict[str, type[CommonConfig]] = {
    "scpo": SCPOConfig, "mappo-lag": MAPPOLagConfig, "seac": A2CConfig, "snac": A2CConfig, "iac": A2CConfig,
}


def config_fields(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in fields(cls)}


#: The settings that take one of a few words.
FIELD_CHOICES: dict[str, tuple[str, ...]] = {"shield_kind": ("auto", "online", "full")}


def _coerce(algo: str, name: str, value: Any, default: Any) -> Any:
    """``value`` as the type of the field's default, or a clear error."""
    what = f"`{name}` of `train {algo}`"
    if isinstance(default, bool):
        if isinstance(value, bool):
            return value
        if value in ("on", "off"):
            return value == "on"
        raise SpecError(f"{what} is true or false, not {value!r}")
    if isinstance(default, int):
        if isinstance(value, float) and value.is_integer():  # `steps = 2e6`
            return int(value)
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise SpecError(f"{what} is an integer, not {value!r}")
    if isinstance(default, float):
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise SpecError(f"{what} is a float, not {value!r}")
    if isinstance(default, str):
        choices = FIELD_CHOICES.get(name, ())
        if isinstance(value, str) and (not choices or value in choices):
            return value
        raise SpecError(f"{what} is one of {', '.join(choices)}, not {value!r}")
    if isinstance(default, tuple):
        items = value if isinstance(value, (list, tuple)) else [value]
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in items):
            raise SpecError(f"{what} is a list of integers, not {value!r}")
        return tuple(items)
    if isinstance(value, Mapping) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                          for v in value.values()):
        return {str(k): float(v) for k, v in value.items()}
    raise SpecError(f"{what} maps cost names to limits, e.g. {{ collision = 0 }}, not {value!r}")


def resolve(algo: str, *layers: Mapping[str, Any], spans: Mapping[str, Span] | None = None) -> CommonConfig:
    """The ``algo`` config with ``layers`` of settings applied in order. ``spans`` gives a key's
    position (the spec's or the YAML's) for the error it causes."""
    if algo not in CONFIGS:
        raise SpecError(f"unknown algorithm `{algo}`", hint=f"one of: {', '.join(ALGORITHMS)}")
    cls = CONFIGS[algo]
    known = config_fields(cls)
    defaults = cls()
    values: dict[str, Any] = {}
    bag = DiagnosticBag()
    for layer in layers:
        for key, value in layer.items():
            span = (spans or {}).get(key)
            if key not in known:
                bag.error(f"`train {algo}` has no setting `{key}`", span,
                          hint=did_you_mean(key, list(known)) or f"settings: {', '.join(known)}")
                continue
            try:
                values[key] = _coerce(algo, key, value, getattr(defaults, key))
            except SpecError as err:
                bag.extend([Diagnostic(err.diagnostics[0].message, span, hint=err.diagnostics[0].hint)])
    bag.raise_if_errors()
    return cls(**values)


def spec_train_block(spec: Path, algo: str) -> tuple[dict[str, Any], dict[str, Span]]:
    """The spec's ``train ALGO`` settings (``mappo-lag`` is written ``mappo_lag``) and their spans."""
    if spec.suffix in (".prism", ".nm", ".smg", ".csg"):
        return {}, {}
    from scmgc.frontend import parse_spec
    from scmgc.syntax import ast as A

    wanted = {algo, algo.replace("-", "_")}
    for decl in parse_spec(spec).of_type(A.TrainDecl):
        if decl.algorithm in wanted:
            return decl.body.to_dict(), {e.key: e.span for e in decl.body.entries if e.span is not None}
    return {}, {}


def read_yaml(path: Path) -> tuple[dict[str, Any], dict[str, Span]]:
    """A YAML config file's top-level mapping and each key's position."""
    import yaml

    try:
        text = path.read_text(encoding="utf-8")
        node = yaml.compose(text)
    except OSError as err:
        raise SpecError(f"cannot read config file `{path}`: {err.strerror}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        span = Span(str(path), mark.line + 1, mark.column + 1) if mark else None
        raise SpecError(f"config file `{path}` is not valid YAML: {getattr(err, 'problem', err)}", span) from None
    if node is None:
        return {}, {}
    if not isinstance(node, yaml.MappingNode):
        raise SpecError(f"config file `{path}` must be a mapping of settings",
                        Span(str(path), node.start_mark.line + 1, node.start_mark.column + 1))
    data = yaml.safe_load(text)
    spans = {k.value: Span(str(path), k.start_mark.line + 1, k.start_mark.column + 1) for k, _ in node.value}
    data.pop("algo", None)
    return data, spans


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
