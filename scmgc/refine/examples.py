"""Small specs for doctests, tests and docs/refinement.md: a 4x3 warehouse with two robots
(warehouse layer) and its twin on a 3x3 grid in the generic layer (the paper's listing, shrunk),
and a 3x2 warehouse with three robots (refined with rules quantified over robots).

>>> import tempfile, pathlib
>>> from scmgc.frontend import load_game
>>> [m.name for m in load_game(write_example(pathlib.Path(tempfile.mkdtemp()))).modules]
['robot_r1', 'robot_r2', 'monitor_r1_r2']
"""

from __future__ import annotations

from pathlib import Path

SMALL_SPEC = '''// Two robots on a 4 x 3 warehouse: one shelf cell (x), one goal (g).
scmg small_warehouse

layout tiny = """
  ....
  .x..
  ..g.
"""

kinematics absolute
robot r1 at (0, 0)
robot r2 at (3, 0)

player player1 = r1
player player2 = r2

cost collision limit 0
label reach_target = any r: at(r, goal) and carrying(r)

functional P1: <<player1, player2>> Pmax=? [F reach_target]   expect 1.0
safety S1: <<player1, player2>> Pmax=? [F collision]          // refinement drives this to 0
'''

SMALL_GENERIC_SPEC = '''// The paper's listing on a 3 x 3 grid: robots never step onto each other, but may step into
// one free cell at once. Robot 1 starts in one corner, robot 2 in the opposite one.
scmg small_listing
targets csg

const int n = 2;
const int r1_x0 = 0;
const int r1_y0 = 0;
const int r2_x0 = n;
const int r2_y0 = n;

player player1
  robot1, [up1], [down1], [left1], [right1], [stay1]
endplayer

player player2
  robot2, [up2], [down2], [left2], [right2], [stay2]
endplayer

module robot1
  r1_x : [0..n] init r1_x0;
  r1_y : [0..n] init r1_y0;
  [up1]    r1_y < n & !(r1_x = r2_x & r1_y + 1 = r2_y) -> (r1_y' = r1_y + 1);
  [down1]  r1_y > 0 & !(r1_x = r2_x & r1_y - 1 = r2_y) -> (r1_y' = r1_y - 1);
  [left1]  r1_x > 0 & !(r1_x - 1 = r2_x & r1_y = r2_y) -> (r1_x' = r1_x - 1);
  [right1] r1_x < n & !(r1_x + 1 = r2_x & r1_y = r2_y) -> (r1_x' = r1_x + 1);
  [stay1]  true -> true;
endmodule

module robot2 = robot1 [
  r1_x = r2_x, r1_y = r2_y, r2_x = r1_x, r2_y = r1_y, r1_x0 = r2_x0, r1_y0 = r2_y0,
  up1 = up2, down1 = down2, left1 = left2, right1 = right2, stay1 = stay2
] endmodule

formula collision = r1_x = r2_x & r1_y = r2_y;
label "goal" = r1_x = n & r1_y = n;

functional P1: <<player1, player2>> Pmax=? [F "goal"]   expect 1.0
safety S1: <<player1, player2>> Pmax=? [F collision]
'''


THREE_ROBOT_SPEC = '''// Three robots on a 3 x 2 warehouse: one shelf cell (x), one goal (g).
scmg three_tiny
layout l = """
  .x.
  ..g
"""
kinematics absolute
robot r1 at (0, 0)
robot r2 at (2, 0)
robot r3 at (0, 1)
cost collision limit 0
label reach_target = any r: at(r, goal) and carrying(r)
functional P1: <<r1, r2, r3>> Pmax=? [F reach_target]   expect 1.0
safety S1: <<r1, r2, r3>> Pmax=? [F collision]
'''


def write_example(folder: Path, text: str = SMALL_SPEC, name: str = "small.scmg") -> Path:
    """Write ``text`` to ``folder/name``; returns the path."""
    path = Path(folder) / name
    path.write_text(text, encoding="utf-8")
    return path
