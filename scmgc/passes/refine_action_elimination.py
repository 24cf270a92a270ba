"""Pass ``action-elimination``: drop every player action that, in every reachable not-yet-bad
state where it is enabled, has a step into a bad state of a violated ``safety`` property
(``forbid p.a when true``). The refine loop keeps such a rewrite only if the functional
properties keep their values; this pass alone does not check them.

>>> from scmgc.prism_import import parse_model
>>> game = parse_model('''csg
... player p1 m1 endplayer
... player p2 m2 endplayer
... module m1 x : [0..1]; [jump1] x = 0 -> (x'=1); [wait1] true -> true; endmodule
... module m2 y : [0..1]; [wait2] true -> true; endmodule
... label "bad" = x = 1;''')
>>> from dataclasses import replace
>>> from scmgc.ir.props import Eventually, ProbOp, Property
>>> from scmgc.ir.expr import LabelRef
>>> game = replace(game, properties=(Property(ProbOp(Eventually(LabelRef("bad")), optimum="max"), "S", "safety"),))
>>> from scmgc.ir.printer import print_expr
>>> [print_expr(c.guard) for c in action_elimination(game).module("m1").commands]
['false', 'true']
"""

from __future__ import annotations

from scmgc.analysis.rewrite import apply_rules
from scmgc.analysis.rounds import elimination_rules
from scmgc.ir.game import Game
from scmgc.passes import register


@register("action-elimination")
def action_elimination(game: Game) -> Game:
    """Forbid outright the actions that lead into a bad state wherever they are enabled."""
    rules = elimination_rules(game)
    return apply_rules(game, rules) if rules else game
