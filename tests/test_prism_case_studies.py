"""PRISM-games' published zero-sum CSG case studies (aloha, jamming, robot coordination) load and
give PRISM-games' own expected values (the ``// RESULT:`` lines of its test suite, copied in
``tests/fixtures/prism_games_case_studies``). They exercise unlabelled commands of independent
modules, several joint labels per module, primed variables inside updates (jamming) and ``[]``
transition rewards of a csg (robot coordination)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from scmgc.prism_import import load_model, parse_result_annotations, read_properties
from scmgc.verify import check

CASE_STUDIES = Path(__file__).resolve().parent / "fixtures" / "prism_games_case_studies"
RELATIVE = 1e-6

# (model, constants as the PRISM-games tests' .args give them, states PRISM-games builds)
MODELS = [
    ("aloha_backoff2.prism", {"bcmax": 2, "D": 8, "q": 0.9}),
    ("jamming4.prism", {"slots": 5}),
    ("robot_coordination2.prism", {"l": 5, "q": 0.1, "k": 5}),
]


def _answers(model: str, constants: dict):
    game = load_model(CASE_STUDIES / model)
    props = (CASE_STUDIES / f"{model}.props").read_text()
    read = read_properties(props, game, f"{model}.props", on_unsupported="collect")
    game = replace(game, constants=game.constants + read.constants, labels=game.labels + read.labels)
    result = check(game, read.properties, constants)
    return dict(zip(read.indices, result.results)), parse_result_annotations(props)


@pytest.mark.parametrize("model, constants", MODELS, ids=[m for m, _ in MODELS])
def test_case_study_matches_prism_games(model, constants):
    answers, expected = _answers(model, constants)
    assert len(expected) >= 2
    for index, _, text in expected:
        result = answers[index]
        assert result.unsupported is None, (index, result.unsupported)
        assert result.value == pytest.approx(float(text), rel=RELATIVE), (model, index)


EXPORTS = CASE_STUDIES / "export"


def _prism_games_export(name: str) -> tuple[list[str], set]:
    """PRISM-games' exported states (``i:(v1,...)``) and choices (source, joint action,
    sorted (target, probability) pairs)."""
    states = (EXPORTS / f"{name}.prism.sta").read_text().splitlines()[2:]
    choices: dict[tuple[int, int, str], list] = {}
    for line in (EXPORTS / f"{name}.prism.tra").read_text().splitlines()[2:]:
        src, choice, dst, prob, actions = line.split(" ", 4)
        choices.setdefault((int(src), int(choice), actions), []).append((int(dst), round(float(prob), 9)))
    return states, {(s, a, tuple(sorted(t))) for (s, _, a), t in choices.items()}


@pytest.mark.parametrize("name, sizes", [("aloha_backoff2", (214, 289, 366)), ("medium_access2", (33, 85, 137))])
def test_explored_game_is_prism_games_export(name, sizes):
    from scmgc.verify import explore

    g = explore(load_model(EXPORTS / f"{name}.prism"))
    states, choices = _prism_games_export(name)
    assert (g.n_states, g.n_choices, g.n_transitions) == sizes
    ours = [f"{i}:(" + ",".join(str(v).lower() for v in g.state_dict(i).values()) + ")" for i in range(g.n_states)]
    assert ours == states  # same states, in PRISM-games' order
    explored = set()
    for s in range(g.n_states):
        for c in range(g.choice_offsets[s], g.choice_offsets[s + 1]):
            joint = ",".join(g.player_actions[i][a] if a >= 0 else "-" for i, a in enumerate(g.choice_joint[c]))
            moves = range(g.trans_offsets[c], g.trans_offsets[c + 1])
            explored.add((s, f"[{joint}]", tuple(sorted((int(g.targets[t]), round(float(g.probs[t]), 9)) for t in moves))))
    assert explored == choices
