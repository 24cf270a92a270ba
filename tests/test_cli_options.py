"""The command line a user expects: PRISM's -prop/-pf as --property/--pf, --timeout, -q/-v,
clear write errors, safety queries judged as refine judges them, python -m scmgc, and the
bundled specs found outside the checkout."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from scmgc.bundled import bundled_spec
from scmgc.cli import main

ADJACENT = "robot r1 at (0, 0)\nrobot r2 at (1, 0)\n"
SAFETY = ("safety s1: <<r1, r2>> Pmax=? [F collision]\n"
          "safety s2: <<r1, r2>> Pmin=? [G !collision]\n"
          "property p: <<r1, r2>> Pmax=? [F r1.x = 4]\n")


def run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, list(args))
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture
def spec(tmp_path: Path, grid_spec) -> Path:
    path = tmp_path / "s.scmg"
    path.write_text(grid_spec(ADJACENT + SAFETY), encoding="utf-8")
    return path


def _rows(stdout: str) -> list[list[str]]:
    """The table's rows (name, value, expected?, met?, time) below its header."""
    lines = stdout.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("property")) + 1
    return [ln.split() for ln in lines[start:] if ln and not ln.startswith((" ", "\n")) and "|" not in ln
            and not ln.startswith("witness")]


def test_safety_queries_without_expect_are_judged_as_refine_judges_them(spec: Path) -> None:
    code, out, _ = run("check", str(spec))
    assert code == 1  # s1 = 1 must be 0, s2 = 0 must be 1: both fail, as `refine` says
    rows = _rows(out)
    assert [r[:4] for r in rows[:2]] == [["s1", "1", "0", "NO"], ["s2", "0", "1", "NO"]]
    assert rows[2][:2] == ["p", "1"] and len(rows[2]) == 3  # not a safety property: no expectation


@pytest.mark.parametrize("selectors, names", [
    (("p",), ["p"]),
    (("3", "s1"), ["p", "s1"]),
    (("2", "2"), ["s2"]),
])
def test_property_selects_by_name_or_index(spec: Path, selectors: tuple[str, ...], names: list[str]) -> None:
    args = [a for sel in selectors for a in ("--property", sel)]
    code, out, _ = run("check", str(spec), *args)
    assert [r[0] for r in _rows(out)] == names
    assert code == (0 if names == ["p"] else 1)


@pytest.mark.parametrize("selector, message, hint", [
    ("s11", "no property `s11` (--property)", "did you mean `s1`?"),
    ("4", "no property 4 (--property): the model has 3", "indices count from 1 to 3"),
])
def test_an_unknown_property_is_bad_input(spec: Path, selector: str, message: str, hint: str) -> None:
    code, _, err = run("check", str(spec), "--property", selector)
    assert code == 2 and message in err and hint in err


def test_pf_checks_the_given_properties_in_the_spec_language(spec: Path) -> None:
    code, out, _ = run("check", str(spec), "--pf", "<<r1, r2>> Pmax=? [F<=1 r1.x = 1]",
                       "--pf", "<<r1>> Pmax=? [F<=3 at(r1, goal)]")
    assert code == 0
    assert [r[-2] for r in _rows(out)] == ["1", "0"]  # r1 reaches x = 1 in one step, the goal (2, 2) in four


def test_pf_errors_point_at_the_property(spec: Path) -> None:
    code, _, err = run("check", str(spec), "--pf", "<<r1>> Pmax=? [F r1.z = 4]")
    assert code == 2 and "robots have no attribute `z`" in err


def test_pf_on_a_prism_model_uses_prism_syntax() -> None:
    model = Path(__file__).resolve().parent / "fixtures" / "prism_models" / "loop.prism"
    code, out, _ = run("check", str(model), "-D", "k=2", "--pf", 'Pmax=? [ X s=1 ]', "--pf", 'Pmin=? [ X s=2 ]')
    assert code == 0
    assert [r[-2] for r in _rows(out)] == ["0.5", "0.5"]


def test_timeout_gives_up_with_exit_status_3(tmp_path: Path, grid_spec) -> None:
    """A capacity of 2**31 - 1 compiles at once, but its model has billions of states."""
    path = tmp_path / "huge.scmg"
    path.write_text(grid_spec("robot r1 at (0, 0) capacity 2147483647\nrobot r2 at (4, 2)\n"
                              "property p: <<r1, r2>> Pmax=? [F r1.x = 3]\n"), encoding="utf-8")
    code, out, err = run("check", str(path), "--timeout", "1")
    assert code == 3 and "timed out after 1 s (--timeout)" in err and out == ""


def test_verbose_shows_progress_and_quiet_hides_warnings(tmp_path: Path, spec: Path) -> None:
    code, _, err = run("check", str(spec), "-v")
    assert "exploring t (csg) ..." in err and "explored 522 states" in err
    _, _, err = run("check", str(spec))
    assert "exploring" not in err  # stderr is not a terminal here
    noshelf = tmp_path / "noshelf.scmg"
    noshelf.write_text("scmg n\nlayout l = parametric(shelf_columns=1, column_height=2, shelf_rows=1)\n"
                       "robot r1 at (0, 0)\n", encoding="utf-8")
    assert "warning: the layout has no shelf cells" in run("compile", str(noshelf), "-o", str(tmp_path / "o"))[2]
    assert run("compile", str(noshelf), "-o", str(tmp_path / "o"), "-q")[2] == ""


def test_verbose_reports_the_exploration_as_it_goes_and_quiet_does_not(spec: Path) -> None:
    err = run("check", str(spec), "-v")[2]
    # the first BFS round is reported (later ones at most once a second)
    assert "exploring: 7 states, 6 frontier, 1 depth" in err.splitlines()
    assert "exploring:" not in run("check", str(spec), "-q")[2]


@pytest.mark.slow
def test_verbose_reports_value_iteration_with_its_residual() -> None:
    """The paper's case study's reward property runs value iteration: its first iteration is
    shown (later ones at most once a second) with the residual the convergence test reads."""
    err = run("check", str(bundled_spec("paper-warehouse.scmg")), "-v")[2].splitlines()
    assert "solving: 1 iterations, residual 1, property the total reward C" in err
    assert "solving:" not in run("check", str(bundled_spec("paper-warehouse.scmg")), "-q")[2]


@pytest.mark.slow
def test_refine_reports_each_iteration_with_verbose(spec: Path, tmp_path: Path) -> None:
    code, _, err = run("refine", str(spec), "-o", str(tmp_path / "r.scmg"), "-v")
    assert code == 0
    lines = [ln for ln in err.splitlines() if ln.startswith("refine: iteration")]
    assert lines[0].startswith("refine: iteration 1: 522 states, 2 safety properties violated")
    assert lines[-1].split(" (")[0].endswith("every safety property holds")


@pytest.mark.parametrize("command", [
    ("compile", "{spec}", "-o", "{file}/out"),
    ("refine", "{spec}", "-o", "{file}/r.scmg"),
    ("shield", "{spec}", "-o", "{file}/s.npz"),
])
def test_an_unwritable_output_is_a_clear_error(spec: Path, tmp_path: Path, command: tuple[str, ...]) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("", encoding="utf-8")
    args = [a.format(spec=spec, file=blocker) for a in command]
    code, _, err = run(*args)
    assert code == 2
    assert err.startswith("error: cannot write `") and "Traceback" not in err


@pytest.mark.slow
def test_python_m_scmgc_is_the_cli(spec: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "scmgc", "check", str(spec), "--property", "p"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert _rows(done.stdout)[0][:2] == ["p", "1"]


@pytest.mark.slow
def test_the_bundled_specs_are_found_from_any_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    path = bundled_spec()
    assert path.is_absolute() and path.name == "paper-warehouse.scmg" and path.is_file()
    assert path.read_text(encoding="utf-8").startswith("//") and "scmg paper_warehouse" in path.read_text()
    code, out, err = run("check", str(bundled_spec("paper-listing.scmg")), "--property", "P1")
    assert code == 0, err
    assert _rows(out)[0][:4] == ["P1", "1", "1", "yes"]
