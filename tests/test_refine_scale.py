"""Refinement with three robots and per-state rules (`generalise=False`; by default three robots
get quantified rules, tests/test_refine_generalise.py) finishes, its refined spec is safe
(checked again with the embedded engine), and rules for joint actions with an idling robot stay
short (issue 10)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scmgc.refine import refine
from scmgc.analysis.goals import safety_goals
from scmgc.analysis.rewrite import bad_groups, strengthen
from scmgc.analysis.semantics import CsgSemantics
from scmgc.refine.examples import THREE_ROBOT_SPEC
from scmgc.refine.spec_text import SpecNames, load_spec_text
from scmgc.refine.writeback import forbid_line
from scmgc.verify import explore

pytestmark = pytest.mark.slow  # three-robot refinements: about 8 s (docs/testing.md)

THREE_ROBOTS = THREE_ROBOT_SPEC


@pytest.fixture(scope="module")
def three_robots(tmp_path_factory):
    """The three-robot spec refined in two runs: one round (written to a checkpoint), then the
    checkpoint refined to the end (the same rules as one run: tests/test_refine_progress.py)."""
    folder = tmp_path_factory.mktemp("three")
    spec, checkpoint = folder / "three.scmg", folder / "three.partial.scmg"
    spec.write_text(THREE_ROBOTS, encoding="utf-8")
    first = refine(spec, max_iters=1, checkpoint=checkpoint, generalise=False)
    return spec, checkpoint, first, refine(checkpoint, generalise=False)


def test_three_robots_refine_to_a_safe_spec(three_robots) -> None:
    _, _, first, rest = three_robots
    assert first.iterations[0].values == {"P1": 1.0, "S1": 1.0}
    assert not first.ok and rest.ok, rest.message
    assert [it.model.states for it in first.iterations + rest.iterations[1:]] == [888, 1889, 468, 400]
    assert [len(it.rules) for it in first.iterations[:1] + rest.iterations] == [165, 28, 1, 0]
    # the joint actions the refined model allows over its reachable states: the figure the
    # quantified rules are compared with (PER_STATE_JOINT_ACTIONS in test_refine_generalise.py)
    assert rest.iterations[-1].model.choices == 759
    # the last check is of the refined spec as written (reloaded through the front end): no
    # joint behaviour collides from the initial state, and the delivery stays possible
    assert {r.property.name: r.value for r in rest.results} == {"P1": 1.0, "S1": 0.0}
    assert max(len(line) for it in rest.iterations for line in it.lines) < 2500


def test_rules_for_an_idling_robot_are_short_and_cover_the_bad_steps(three_robots) -> None:
    _, checkpoint, _, _ = three_robots
    loaded = load_spec_text(checkpoint, checkpoint.read_text(encoding="utf-8"))
    explored = explore(loaded.base_game)
    semantics = CsgSemantics(explored.game, explored.player_actions)
    goal = safety_goals(loaded.base_game)[0]
    groups = bad_groups(explored, semantics, explored.evaluate(goal.bad), goal.bad, "S1")
    idle = [g for g in groups if g.relaxed is not None]
    assert idle and all(-1 in g.profile for g in idle)
    # one joint action's groups (simplifying every exact rule takes a minute): the one whose
    # exact rule is longest, 26,712 characters when this test was written
    profile = tuple(explored.player_actions[i].index(a) for i, a in enumerate(("r1_up", "r2_down")))
    idle = [g for g in idle if g.profile == profile + (-1,)]
    names = SpecNames.of(loaded.checked)
    exact = [len(forbid_line(r, names)) for r in strengthen(explored, semantics, idle)]
    relaxed = [len(forbid_line(r, names)) for r in strengthen(explored, semantics, idle, relaxed=True)]
    print(f"rules for joint actions with an idling robot: exact up to {max(exact)} chars, relaxed up to "
          f"{max(relaxed)} chars")
    assert max(exact) > 10 * max(relaxed) and max(relaxed) < 2500
    for g in idle:
        # both conditions hold in every source state of the group's bad steps
        rows = explored.states[g.states]
        for w in (g.condition, g.relaxed):
            assert np.all(np.broadcast_to(explored.compiler.compile(w)(rows), (len(rows),)))
