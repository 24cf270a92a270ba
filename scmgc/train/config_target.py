"""``scmgc compile SPEC --target config``: ``<name>.train.yaml``, the spec's ``train`` block with
every setting resolved (defaults filled in, each with its documentation), the env settings and
the cost limits; ``scmgc train SPEC --config FILE`` reads it back.

A spec with no ``train`` block gets SCPO's config; one with several gets one file per block,
``<name>.<algo>.train.yaml`` beside the first block's ``<name>.train.yaml``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from scmgc.ir.game import Game
from scmgc.train.costs import cost_info
from scmgc.train.config import render_yaml, resolve, spec_train_block
from scmgc.train.config_check import check_cost_names


def spec_algorithms(spec) -> list[str]:
    """The algorithms with a ``train ALGO`` block of their own, in order (``mappo_lag`` read as ``mappo-lag``)."""
    from scmgc.models import loaded

    return list(loaded(spec).train.algorithms)


def write_config(spec, game: Game, outdir: Path) -> list[Path]:
    """``spec``: a path or a :class:`scmgc.models.LoadedSpec`."""
    from scmgc.models import loaded
    from scmgc.train.resolve import default_env

    spec = loaded(spec)
    outdir.mkdir(parents=True, exist_ok=True)
    algos = spec_algorithms(spec) or ["scpo"]
    env = default_env(spec)
    paths = []
    for n, algo in enumerate(algos):
        block, spans = spec_train_block(spec, algo)
        cfg = resolve(algo, block, spans=spans)
        check_cost_names(algo, cfg.cost_limit, cost_info(game).names, spans)
        limits = dict(zip(*(lambda c: (c.names, c.limits))(cost_info(game, dict(cfg.cost_limit)))))
        cfg = replace(cfg, cost_limit=limits)
        header = (f"scmgc train {spec.path} --algo {algo} --env {env} --config THIS_FILE\n"
                  f"Resolved from {spec.path}'s `train` and `train {algo}` blocks and the defaults (docs/training.md).\n"
                  f"env: {env} (the default env kind of this spec; --env picks another)")
        path = outdir / (f"{game.name}.train.yaml" if n == 0 else f"{game.name}.{algo}.train.yaml")
        path.write_text(render_yaml(algo, cfg, header), encoding="utf-8")
        paths.append(path)
    return paths
