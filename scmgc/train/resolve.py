"""What a run trains with: its env kind and its config, resolved from the spec's ``train`` blocks, a
config file and the command line (``scmgc train``, ``sweep``, the main job, the config target)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from scmgc.train.config import CommonConfig, read_yaml, resolve, spec_train_block

if TYPE_CHECKING:
    from scmgc.models import LoadedSpec


def default_env(spec: Path | LoadedSpec) -> str:
    """``warehouse`` for a spec with a warehouse layer, else ``model``."""
    from scmgc.models import loaded

    return "model" if loaded(spec).warehouse is None else "warehouse"


def resolve_config(spec: Path | LoadedSpec, algo: str, config_file: Path | None, overrides: dict[str, Any],
                   env_kind: str | None = None) -> CommonConfig:
    """Defaults < the spec's ``train`` block < its ``train ALGO`` block < ``--config FILE`` < the
    command line; then checked against the spec's costs and the machine's memory (``env_kind``:
    default the spec's)."""
    from scmgc.models import loaded
    from scmgc.train.config_check import check_against_spec

    spec = loaded(spec)
    block, spans = spec_train_block(spec, algo)
    layers, layer_spans = [block], [spans]
    if config_file is not None:
        data, file_spans = read_yaml(config_file)
        layers.append(data)
        layer_spans.append(file_spans)
    layers.append({k: v for k, v in overrides.items() if v is not None})
    layer_spans.append({})  # the command line has no position
    cfg = resolve(algo, *layers, layer_spans=layer_spans)
    # each setting's position is that of the layer whose value won
    effective = {k: where.get(k) for layer, where in zip(layers, layer_spans) for k in layer}
    check_against_spec(spec, algo, cfg, env_kind or default_env(spec),
                       {k: span for k, span in effective.items() if span is not None})
    return cfg
