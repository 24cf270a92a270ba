"""Forbid rules quantified over robots (`forbid all r: r.up when any s != r: ...`): each is the
rules written out per robot, in every form of the spec (text, formatter, YAML), and bad ones are
refused with one message at their position."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from scmgc.diagnostics import SpecError
from scmgc.frontend import load_checked, load_game, parse_spec
from scmgc.syntax.convert import to_dsl, to_yaml
from scmgc.syntax.format import format_text

BASE = '''scmg q
layout l = """
  ....
  .x..
  ..g.
"""
kinematics absolute
robot r1 at (0, 0)
robot r2 at (3, 0)
robot r3 at (0, 2)
cost collision limit 0
safety S1: <<r1, r2, r3>> Pmax=? [F collision]
'''

#: (quantified rule, the same rules written per robot)
EXPANSIONS = [
    ("forbid all r: r.up when any s != r: s.x = r.x & s.y = r.y - 1",
     ["forbid r1.up when r2.x = r1.x & r2.y = r1.y - 1 | r3.x = r1.x & r3.y = r1.y - 1",
      "forbid r2.up when r1.x = r2.x & r1.y = r2.y - 1 | r3.x = r2.x & r3.y = r2.y - 1",
      "forbid r3.up when r1.x = r3.x & r1.y = r3.y - 1 | r2.x = r3.x & r2.y = r3.y - 1"]),
    # r1 has no robot before it: its rule is `when false`, which forbids nothing
    ("forbid all r: r.left when any s < r: s.x = r.x - 2 & s.y = r.y",
     ["forbid r2.left when r1.x = r2.x - 2 & r1.y = r2.y",
      "forbid r3.left when r1.x = r3.x - 2 & r1.y = r3.y | r2.x = r3.x - 2 & r2.y = r3.y"]),
    ("forbid all r: r.down when all s > r: s.y != r.y + 1",
     ["forbid r1.down when r2.y != r1.y + 1 & r3.y != r1.y + 1",
      "forbid r2.down when r3.y != r2.y + 1",
      "forbid r3.down when true"]),
    # a plain rule may use the quantifiers too, nested ones included
    ("forbid r2.right when any s != r2: any t > s: t.x = s.x",
     ["forbid r2.right when r2.x = r1.x | r3.x = r1.x"]),  # s = r3: no robot after it
]


def _guards(game) -> list[str]:
    return [str(c.guard) for m in game.modules for c in m.commands]


@pytest.mark.parametrize("quantified, written_out", EXPANSIONS)
def test_a_quantified_rule_lowers_to_the_rules_per_robot(tmp_path: Path, quantified: str, written_out: list[str]) -> None:
    path = tmp_path / "q.scmg"
    one = load_game(path, text=BASE + quantified + "\n")
    many = load_game(path, text=BASE + "".join(line + "\n" for line in written_out))
    assert _guards(one) == _guards(many)
    assert _guards(one) != _guards(load_game(path, text=BASE))


@pytest.mark.parametrize("quantified", [q for q, _ in EXPANSIONS])
def test_a_quantified_rule_round_trips_through_the_printer_formatter_and_yaml(tmp_path: Path, quantified: str) -> None:
    text = BASE + quantified + "  // refine: S1\n"
    path = tmp_path / "q.scmg"
    spec = parse_spec(path, text)
    assert quantified in to_dsl(spec)
    assert format_text(text) == text
    yaml_path = tmp_path / "q.yaml"
    yaml_path.write_text(to_yaml(spec), encoding="utf-8")
    assert parse_spec(yaml_path).items[-1] == spec.items[-1]
    assert _guards(load_game(yaml_path)) == _guards(load_game(path, text=text))


@pytest.mark.parametrize("rule, message", [
    ("forbid all r1: r1.up when true", "`forbid all r1:` uses the robot's name `r1` as its variable"),
    ("forbid all r: s.up when true", "`forbid all r:` binds `r`, but the rule names `s`"),
    ("forbid all r: r.fly when true", "a robot has no action `fly` under absolute kinematics"),
    ("forbid all r: r.up when any s != q: s.x = r.x", "`any s != q:` compares with `q`, which is no robot"),
    ("forbid all r: r.up when r.z = 1", "robots have no attribute `z`"),
])
def test_a_bad_quantified_rule_is_refused_at_its_position(tmp_path: Path, rule: str, message: str) -> None:
    with pytest.raises(SpecError) as info:
        load_checked(tmp_path / "q.scmg", text=BASE + rule + "\n")
    (diag,) = info.value.diagnostics
    assert message in diag.message
    assert diag.span.line == BASE.count("\n") + 1


def test_a_quantified_rule_needs_robots(tmp_path: Path) -> None:
    generic = "scmg g\nmodule m\n  x : [0..1] init 0;\n  [a] true -> (x'=1);\nendmodule\n"
    with pytest.raises(SpecError, match="ranges over robots, but the spec declares none"):
        load_checked(tmp_path / "g.scmg", text=generic + "forbid all r: r.a when true\n")


@pytest.mark.parametrize("entry, message", [
    ("{robot: r1, for_all: r, action: up, when: 'true'}", "not both"),
    ("{action: up, when: 'true'}", "needs `robot` (one robot) or `for_all`"),
])
def test_a_yaml_forbid_names_one_robot_or_a_variable(tmp_path: Path, entry: str, message: str) -> None:
    path = tmp_path / "q.yaml"
    path.write_text(to_yaml(parse_spec(tmp_path / "q.scmg", BASE)) + f"forbid: [{entry}]\n", encoding="utf-8")
    with pytest.raises(SpecError, match=re.escape(message)):
        load_checked(path)
