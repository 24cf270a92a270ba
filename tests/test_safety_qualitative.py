"""Shields and refinement decide "safe" by graph facts, never by a numeric threshold (issue 20,
item 6): a bad state reached with probability 1e-12 is reachable. The shield is a greatest
fixpoint over successor sets (no value enters it); refinement reads the probability's value,
which is exactly 0 where the prob0 precomputation says so and positive elsewhere, and compares
the safe value exactly. ``--sound`` agrees: its lower bound is positive, so the upper bound
(the one a shield would have to read) is not 0."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from scmgc import models
from scmgc.analysis.goals import SafetyGoal
from scmgc.prism_import import parse_properties
from scmgc.shield import Shield
from scmgc.verify import explore
from scmgc.verify.check import check_explored
from scmgc.verify.sound import Precision

#: Robot x may `go` (crash with probability risk) or `wait` (always safe); y only idles.
RISKY = """csg
player p1 robot endplayer
player p2 other endplayer
const double risk;
module robot
  x : [0..2] init 0; // 0 start, 1 done, 2 crashed
  [go] x=0 -> risk : (x'=2) + 1-risk : (x'=1);
  [wait] x=0 -> (x'=1);
  [stay] x>0 -> true;
endmodule
module other
  y : [0..1] init 0;
  [idle] true -> true;
endmodule
label "crash" = x=2;
"""
QUERY = '<<p1,p2>> Pmax=? [ F "crash" ]'


def _checked(tmp_path: Path, risk: str):
    path = tmp_path / "risky.prism"
    path.write_text(RISKY)
    (tmp_path / "risky.props").write_text(QUERY + "\n")
    game, _, _ = models.load_for_check(path, None, {"risk": risk})
    explored = explore(game)
    prop = replace(parse_properties(QUERY, game)[0], name="S", tag="safety")
    return game, explored, prop


@pytest.mark.parametrize("risk, value", [("1e-12", 1e-12), ("1e-300", 1e-300), ("0.25", 0.25)])
def test_a_tiny_probability_of_a_bad_state_is_unsafe(tmp_path: Path, risk: str, value: float) -> None:
    _, explored, prop = _checked(tmp_path, risk)
    plain, = check_explored(explored, [prop])
    assert plain.value == pytest.approx(value, rel=1e-9)
    assert SafetyGoal.of(prop, None).violated(plain.value)  # not "within 1e-6 of 0"
    sound, = check_explored(explored, [prop], sound=Precision(1e-9))
    assert sound.interval[0] > 0.0  # the upper bound is not 0 either
    # the shield withholds `go` in the start state: one successor of it is bad
    shield = Shield.from_explored(explored, _crash(explored))
    start = explored.states[int(explored.initial[0])]
    allowed = {shield.names(row) for row in shield.allowed_joint(start)}
    assert allowed == {("wait", "idle")}


def _crash(explored) -> np.ndarray:
    return np.array([explored.state_dict(s)["x"] == 2 for s in range(explored.n_states)])


def test_a_zero_probability_is_safe(tmp_path: Path) -> None:
    """Without the risky branch (risk 0: PRISM drops the update) the value is exactly 0 and the
    goal holds; the shield allows both actions."""
    _, explored, prop = _checked(tmp_path, "0")
    plain, = check_explored(explored, [prop])
    assert plain.value == 0.0 and not SafetyGoal.of(prop, None).violated(plain.value)
    shield = Shield.from_explored(explored, _crash(explored))
    start = explored.states[int(explored.initial[0])]
    assert {shield.names(row) for row in shield.allowed_joint(start)} == {("go", "idle"), ("wait", "idle")}
