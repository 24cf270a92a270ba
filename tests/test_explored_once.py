"""The main job (`scmgc pipeline`) explores the refined spec once for its check and its shield:
check_model and write_shield take the caller's exploration of the spec's game as written, and
report what a check and a shield of the spec file, each exploring it, report; a check of another
model (a horizon, other properties, a derived model type) explores its own."""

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
OTHER_MODELS = {"horizon": {"horizon": 3},
                "other-properties": {"texts": ('<<player1, player2>> Pmax=? [ F "collision" ]',)},
                "derived-model-type": {"model_type": "mdp"}}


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


def test_check_and_shield_read_the_callers_exploration(tmp_path, explorations):
    path = write_example(tmp_path)
    spec = load_spec(path)
    explored = verify.explore(spec.base_game)
    report = check_model(spec, explored=explored)
    shield = write_shield(spec, tmp_path / "shield.npz", explored=explored)
    assert explorations == ["small_warehouse"]  # the caller's, none in the check or the shield

    assert rows(report) == rows(check_model(path))  # a check of the file, exploring again
    fresh = shield_for_game(load_game(path))
    assert len(explorations) == 3
    for name in SHIELD_ARRAYS:
        assert np.array_equal(getattr(shield, name), getattr(fresh, name)), name
    assert (report.states, shield.n_states) == (348, 264)  # the model, and its safe states


@pytest.mark.parametrize("options", OTHER_MODELS.values(), ids=OTHER_MODELS.keys())
def test_a_check_of_another_model_explores_its_own(tmp_path, explorations, options):
    spec = load_spec(write_example(tmp_path))
    explored = verify.explore(spec.base_game)
    check_model(spec, explored=explored, **options)
    assert len(explorations) == 2  # the caller's exploration does not fit: the check explored its model
