"""`scmgc convert`: every bundled spec, written in the other form (and back), compiles to the same
PRISM model and properties; the YAML form reaches refinement through it."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.backends.prism import emit_prism
from scmgc.cli import main
from scmgc.frontend import load_game
from scmgc.commands.convert import convert_spec

ROOT = Path(__file__).resolve().parent.parent
BUNDLED = sorted((ROOT / "specs").glob("*.scmg")) + sorted((ROOT / "examples").glob("*.scmg")) \
    + sorted((ROOT / "examples").glob("*.yaml")) + sorted((ROOT / "examples" / "refinement").glob("*.scmg"))


def _compiled(path: Path) -> list[str]:
    """The PRISM model and properties without comments (they name the spec's file and lines)."""
    model, props = emit_prism(load_game(path))
    return [ln for ln in (model + props).splitlines() if not ln.strip().startswith("//")]


@pytest.mark.parametrize("spec", BUNDLED, ids=lambda p: str(p.relative_to(ROOT)))
def test_a_converted_spec_compiles_to_the_same_model(spec: Path, tmp_path: Path) -> None:
    other = ".scmg" if spec.suffix == ".yaml" else ".yaml"
    there = convert_spec(spec, tmp_path / "converted" / f"{spec.stem}{other}")
    back = convert_spec(there, tmp_path / "back" / f"{spec.stem}{spec.suffix}")
    original = _compiled(spec)
    assert len(original) > 10
    assert _compiled(there) == original
    assert _compiled(back) == original


def test_a_yaml_spec_is_refined_after_conversion(tmp_path: Path) -> None:
    yaml_spec = tmp_path / "small.yaml"
    convert_spec(ROOT / "examples" / "refinement" / "small_listing.scmg", yaml_spec)
    runner = CliRunner()
    refused = runner.invoke(main, ["refine", str(yaml_spec)])
    assert refused.exit_code == 2 and f"scmgc convert {yaml_spec} -o {tmp_path / 'small.scmg'}" in refused.stderr
    converted = runner.invoke(main, ["convert", str(yaml_spec)])
    assert converted.exit_code == 0 and converted.stdout == f"wrote {tmp_path / 'small.scmg'}\n"
    refined = runner.invoke(main, ["refine", str(tmp_path / "small.scmg"), "-o", str(tmp_path / "r.scmg")])
    assert refined.exit_code == 0, refined.output
    assert "forbid " in (tmp_path / "r.scmg").read_text(encoding="utf-8")


def test_convert_refuses_what_is_not_a_spec(tmp_path: Path) -> None:
    model = tmp_path / "m.prism"
    model.write_text("mdp\n", encoding="utf-8")
    result = CliRunner().invoke(main, ["convert", str(model)])
    assert result.exit_code == 2 and "is neither a .scmg nor a .yaml spec" in result.stderr
