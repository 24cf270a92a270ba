"""Inputs a hostile or careless user writes: each compiles correctly, or is refused with a
position, cheaply. (Refusals with a fixed message and position are rows of
fixtures/diagnostics/expected.yaml; these are the cases that need a generated input or a run.)"""

from __future__ import annotations

from pathlib import Path

import pytest

from scmgc.backends.prism import emit_prism
from scmgc.diagnostics import SpecError
from scmgc.frontend import load_game
from scmgc.ir.expr import depth
from scmgc.verify import explore

ROOT = Path(__file__).resolve().parent.parent


def _write(tmp_path: Path, text: str, name: str = "spec.scmg") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("op, terms, same_as", [
    # r1.x cycles through 0, 1, 2, 4 (never 3): the long chain means `r1.x != 3`.
    ("|", 400, "r1.x != 3"),
    ("|", 2000, "r1.x != 3"),
    # r1.x != k for k = 0, 1, 2, 4: only x = 3 is left.
    ("&", 600, "r1.x = 3"),
])
def test_long_chains_compile_to_the_same_states(tmp_path: Path, grid_spec, op: str, terms: int,
                                                same_as: str) -> None:
    values = [0, 1, 2, 4]
    atom = "r1.x = {}" if op == "|" else "r1.x != {}"
    chain = f" {op} ".join(atom.format(values[i % 4]) for i in range(terms))
    game = load_game(_write(tmp_path, grid_spec() + f"label long = {chain}\nlabel short = {same_as}\n"))
    labels = {lab.name: lab.expr for lab in game.labels}
    assert depth(labels["long"]) < 20  # balanced, so every later stage's recursion is shallow
    explored = explore(game)
    long, short = explored.evaluate(labels["long"]), explored.evaluate(labels["short"])
    assert long.sum() == short.sum() > 0
    assert (long == short).all()
    assert "r1_x = 4" in emit_prism(game)[0]


def test_a_huge_spec_is_refused_before_it_is_read(tmp_path: Path, grid_spec) -> None:
    big = _write(tmp_path, grid_spec() + "".join(f"label l{i} = r1.x = {i % 5}\n" for i in range(60_000)))
    assert big.stat().st_size > 1_000_000
    with pytest.raises(SpecError) as info:
        load_game(big)
    (diag,) = info.value.diagnostics
    assert "MB; scmgc reads specs of at most 1 MB" in diag.message
    assert (diag.span.line, diag.span.column) == (1, 1)


def test_a_huge_capacity_costs_what_a_small_one_does(tmp_path: Path, grid_spec) -> None:
    """The lowering once looped over every load up to the capacity; now the model for capacity
    2**31 - 1 is the model for capacity 7 with the number changed."""
    def prism(capacity: int) -> str:
        spec = grid_spec(f"robot r1 at (0, 0) capacity {capacity}\nrobot r2 at (4, 2)\n")
        return emit_prism(load_game(_write(tmp_path, spec, f"cap{capacity}.scmg")))[0]

    huge, small = prism(2**31 - 1), prism(7)
    assert "r1_load : [0..2147483647]" in huge
    assert huge.replace("2147483647", "7").replace("cap2147483647", "cap7") == small


def test_a_refined_spec_compiles_wherever_it_is_written(tmp_path: Path) -> None:
    """examples/forbid-zones.scmg includes parts/...; refining it into another folder rewrites
    the include so the refined spec loads there, and its game is the refined game."""
    from scmgc.commands.refine import run_refine

    out = tmp_path / "elsewhere" / "deeper" / "refined.scmg"
    run = run_refine(ROOT / "examples" / "forbid-zones.scmg", out)
    assert run.exit_code == 0
    text = out.read_text(encoding="utf-8")
    (include,) = [line for line in text.splitlines() if line.startswith("include ")]
    included = include.split('"')[1]
    assert included != "parts/forbid-zones-common.scmg"
    assert (out.parent / included).resolve() == (ROOT / "examples" / "parts" / "forbid-zones-common.scmg").resolve()
    def model(game) -> list[str]:  # the model without its comments (they name the spec's path)
        return [line for line in emit_prism(game)[0].splitlines() if not line.strip().startswith("//")]

    assert model(load_game(out)) == model(run.result.game)
