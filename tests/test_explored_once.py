"""A command that checks a spec and builds its shield (the main job, `scmgc pipeline`) explores the
spec's model once (LoadedSpec.explored), and what it reports is what a check and a shield of the
spec file, each exploring it again, report."""

from __future__ import annotations

import numpy as np
import pytest

import scmgc.shield as shield_module
import scmgc.verify as verify
from scmgc.frontend import load_game
from scmgc.models import load_spec
from scmgc.pipeline import check_model, write_shield
from scmgc.refine.examples import write_example
from scmgc.shield import shield_for_game

SHIELD_ARRAYS = ("states", "offsets", "joint", "lows", "highs")


@pytest.fixture
def explorations(monkeypatch) -> list[str]:
    """The names of the games explored while the test runs (the real explorer, counted)."""
    seen: list[str] = []
    real = verify.explore

    def counted(game, *args, **kwargs):
        seen.append(game.name)
        return real(game, *args, **kwargs)

    monkeypatch.setattr(verify, "explore", counted)
    monkeypatch.setattr(shield_module, "explore", counted)
    return seen


def rows(report) -> list[tuple]:
    return [(r.name, r.value, r.satisfied) for r in report.rows]


def test_check_then_shield_explore_the_spec_once(tmp_path, explorations):
    path = write_example(tmp_path)
    spec = load_spec(path)
    report = check_model(spec)
    shield = write_shield(spec, tmp_path / "shield.npz")
    assert explorations == ["small_warehouse"]

    assert rows(report) == rows(check_model(path))  # a check of the file, exploring again
    fresh = shield_for_game(load_game(path))
    assert len(explorations) == 3
    for name in SHIELD_ARRAYS:
        assert np.array_equal(getattr(shield, name), getattr(fresh, name)), name
    assert (report.states, shield.n_states) == (348, 264)  # the model, and its safe states


OTHER_MODELS = {"horizon": {"horizon": 3},
                "other-properties": {"texts": ('<<player1, player2>> Pmax=? [ F "collision" ]',)},
                "derived-model-type": {"model_type": "mdp"}}


@pytest.mark.parametrize("options", OTHER_MODELS.values(), ids=OTHER_MODELS.keys())
def test_a_check_of_another_model_explores_its_own(tmp_path, explorations, options):
    """--horizon, --pf and --model-type check a model other than the spec's as written: explored
    for the check, not taken from (nor kept in) the spec."""
    spec = load_spec(write_example(tmp_path))
    check_model(spec, **options)
    assert "explored" not in vars(spec)
