"""Pass ``guard-strengthening``: one round of counterexample-guided refinement on the IR.

Every step of the explored csg from a reachable state into a bad state of a violated ``safety``
property becomes a guard strengthening ``guard & !W`` of one player's action, ``W`` the weakest
precondition of the bad step (see :mod:`scmgc.analysis.rewrite`). A game whose safety properties
hold (or that is not a csg) is returned unchanged. ``scmgc refine`` runs the same round in a loop,
checks the functional properties, and writes the rules back into the spec.

>>> from scmgc.frontend import load_game
>>> from scmgc.refine.examples import SMALL_SPEC, write_example
>>> import tempfile, pathlib
>>> game = load_game(write_example(pathlib.Path(tempfile.mkdtemp())))
>>> refined = guard_strengthening(game)
>>> sum(c.guard != d.guard for m, n in zip(game.modules, refined.modules) for c, d in zip(m.commands, n.commands)) > 0
True
>>> from scmgc.verify import check
>>> for _ in range(3):  # a robot made to wait opens new (safe or unsafe) steps: iterate
...     refined = guard_strengthening(refined)
>>> [r.value for r in check(refined).results], guard_strengthening(refined) == refined
([1.0, 0.0], True)
"""

from __future__ import annotations

from scmgc.analysis.rewrite import apply_rules
from scmgc.analysis.rounds import strengthening_rules
from scmgc.ir.game import Game
from scmgc.passes import register


@register("guard-strengthening")
def guard_strengthening(game: Game) -> Game:
    """Forbid each bad step's yielding action where its weakest precondition holds."""
    rules = strengthening_rules(game)
    return apply_rules(game, rules) if rules else game
