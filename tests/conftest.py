"""Fixtures shared by test modules."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

#: Cases of the fast lane's own modules that cost seconds each (measured with --durations on the
#: fast lane), moved to the slow lane here rather than in each module's parametrisation: every
#: case on the 19-robot spec (its lowering alone takes seconds), and the tests below. The full
#: suite (README's command) still runs them all.
SLOW_CASES = ("rware-large-19ag",)
SLOW_TESTS = frozenset({
    "tests/test_loaded_spec.py::test_a_run_read_back_parses_its_spec_once",
    "tests/test_refine.py::test_refined_prism_file_gives_the_same_values",
    "tests/test_refine.py::test_refinement_table[warehouse-4x3]",
    "tests/test_refine_generalise.py::test_three_robots_get_eight_quantified_rules",
    "tests/test_shield_online.py::test_online_shield_is_the_full_shield_in_every_reachable_state",
    "tests/test_cli_verbosity.py::test_quiet_and_verbose_are_taken_and_quiet_leaves_stderr_empty[report]",
    "tests/test_cli_verbosity.py::test_train_verbose_prints_each_row_and_quiet_nothing",
    "tests/test_env_model.py::test_model_env_passes_the_gymnasium_and_pettingzoo_checkers[rware-large-8ag.scmg]",
    "tests/test_env_model.py::test_rollouts_of_the_model_env_are_transitions_of_the_explored_game",
    "tests/test_report_settings.py::test_report_warns_of_settings_the_runs_differ_in",
    "tests/test_golden.py::test_golden[rware-small-4ag.mdp]",
    "tests/test_golden.py::test_storm_builds_the_derived_model[paper-warehouse.mdp]",
    "tests/test_fmt.py::test_prism_output_is_identical_after_formatting[specs/rware-large-8ag.scmg]",
    "tests/test_runtime_check.py::test_the_step_counter_model_is_the_k_step_model[robots2-2]",
    "tests/test_env_model_kernel.py::test_kernel_agrees_with_the_explorer[aloha_backoff2 (csg, unlabelled commands)]",
})


@pytest.fixture(scope="session")
def fast_lane_exceptions() -> frozenset[str]:
    """SLOW_TESTS, for tests/test_lanes.py (the suite imports test modules by path: no import of conftest)."""
    return SLOW_TESTS


@pytest.hookimpl(tryfirst=True)  # before -m deselects: the marker must be there when it looks
def pytest_collection_modifyitems(items):
    for item in items:
        nodeid = item.nodeid
        if nodeid in SLOW_TESTS or nodeid.split("[")[0] in SLOW_TESTS or any(c in nodeid for c in SLOW_CASES):
            item.add_marker(pytest.mark.slow)

ROOT = Path(__file__).resolve().parents[1]
SMALL_GRID = '''scmg t
layout small = """
  .....
  .x.x.
  ..g..
"""
'''


@pytest.fixture
def grid_spec():
    """``grid_spec(rest)``: a spec on a 5x3 grid (two shelves, one goal) followed by ``rest``;
    ``rest`` defaults to two robots in opposite corners."""
    def make(rest: str = "robot r1 at (0, 0)\nrobot r2 at (4, 2)\n") -> str:
        return SMALL_GRID + rest
    return make


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory):
    """A real run of `scmgc train` (IAC on examples/corridor-2ag.scmg, 120 env steps of 8 copies):
    checkpoints after updates 1, 2 and 3, one progress row, summary.json. Copy it before changing it."""
    from pathlib import Path

    from click.testing import CliRunner

    from scmgc.cli import main

    out = tmp_path_factory.mktemp("trained")
    (out / "cfg.yaml").write_text("max_steps: 10\ncheckpoint_every: 1\n")
    corridor = Path(__file__).resolve().parents[1] / "examples" / "corridor-2ag.scmg"
    res = CliRunner().invoke(main, ["train", str(corridor), "--algo", "iac", "--steps", "120", "--envs", "8",
                                    "--config", str(out / "cfg.yaml"), "--out", str(out / "runs")])
    assert res.exit_code == 0, res.output
    return out / "runs" / "corridor-2ag-iac-s0"


#: PRISM-games' test suite and real logs: GPL data kept outside the repository, beside the clone
#: (../shared/reference/README.md). CI has a copy, so its absence is an error, never a skip.
SHARED_REFERENCE = ROOT.parent / "shared" / "reference"


@pytest.fixture(scope="session")
def shared_reference() -> Path:
    """``../shared/reference``; a test that needs it fails, naming the path, where it is missing."""
    if not SHARED_REFERENCE.is_dir():
        pytest.fail(f"{SHARED_REFERENCE} not found: the PRISM-games reference data must sit beside the "
                    "clone (copy shared/ next to the repository, see docs/testing.md)", pytrace=False)
    return SHARED_REFERENCE


class CaseStudies:
    """The bundled case studies (``specs/<name>.scmg``: paper-listing, paper-warehouse), each
    loaded, derived and checked at most once per session: several modules assert on the same
    54,450- and 24,828-state models, and a check of the listing alone takes seconds. Games are
    frozen IR and results are read only, so sharing them changes no test's inputs."""

    @functools.cache
    def game(self, name: str, model_type: str = "csg"):
        """The spec's game as the front end builds it (``csg``), or the derived ``mdp``."""
        from scmgc.frontend import load_game
        from scmgc.passes import run_passes

        csg = load_game(ROOT / "specs" / f"{name}.scmg")
        return csg if model_type == "csg" else run_passes(csg, [f"to-{model_type}"])

    @functools.cache
    def checked(self, name: str, model_type: str = "csg"):
        """``scmgc.verify.check`` of that game: every property of the spec."""
        from scmgc.verify import check

        return check(self.game(name, model_type))


@pytest.fixture(scope="session")
def case_studies() -> CaseStudies:
    return CaseStudies()
