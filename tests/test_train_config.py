"""`scmgc compile --target config` and the training configs (scmgc/train/config.py)."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.cli import main
from scmgc.train import registry
from scmgc.train.config import field_docs, read_yaml, resolve

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("algo", registry.names())
def test_every_setting_is_documented(algo):
    docs = field_docs(registry.lookup(algo).config)
    assert [f.name for f in fields(registry.lookup(algo).config) if not docs.get(f.name)] == []


@pytest.mark.parametrize("spec, name, expected", [
    ("specs/paper-warehouse.scmg", "paper_warehouse",
     {"steps": 2_000_000, "seeds": (0, 1, 2), "shield": True, "cost_limit": {"collision": 0.0}, "kl_bound": 0.01}),
    ("examples/corridor-2ag.scmg", "corridor_2ag",
     {"steps": 60000, "max_steps": 50, "seeds": (0,), "cost_limit": {"collision": 0.0}}),
])
def test_config_target_round_trips(tmp_path, spec, name, expected):
    res = CliRunner().invoke(main, ["compile", str(ROOT / spec), "--target", "config", "-o", str(tmp_path)])
    assert res.exit_code == 0, res.output
    path = tmp_path / f"{name}.train.yaml"
    text = path.read_text()
    assert "# delta: the expected-KL trust region" in text and text.count("\n# ") >= 20
    data, spans = read_yaml(path)
    cfg = resolve("scpo", data, spans=spans)
    assert {k: getattr(cfg, k) for k in expected} == expected


def test_bad_train_block_points_into_the_spec(tmp_path):
    spec = tmp_path / "bad.scmg"
    spec.write_text((ROOT / "examples" / "corridor-2ag.scmg").read_text().replace("steps = 60000", "stepz = 60000"))
    res = CliRunner().invoke(main, ["compile", str(spec), "--target", "config", "-o", str(tmp_path)])
    assert res.exit_code == 2
    assert f"{spec}:34:14: error: `train scpo` has no setting `stepz`" in res.output
    assert "did you mean `steps`?" in res.output
