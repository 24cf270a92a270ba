"""The k-step model of a runtime check, for an external engine: a step counter that stops the game
after k steps, so that PRISM-games builds exactly what ``scmgc check --init SNAPSHOT --horizon k``
looks at (it builds every reachable state; the embedded engine instead explores k steps deep).

A module ``step_counter`` with ``steps : [0..k]`` and one unlabelled command ``steps < k ->
steps' = steps + 1``, which takes part in every joint move (an independent move: PRISM-games'
csg semantics; in an mdp or smg it would interleave instead, so only a csg is accepted), and
``steps < k`` added to every other command's guard. After k steps nothing is enabled: the state is a
deadlock with a self-loop, so every property bounded by at most k steps has its value unchanged,
and the states are the first k steps' (each with its step count). Not a registered pass: it
takes an argument.
"""

from __future__ import annotations

from dataclasses import replace

from scmgc.diagnostics import SpecError
from scmgc.ir.expr import Binary, Lit, Ref, conj
from scmgc.ir.game import Assignment, Command, Game, IntType, Module, Update, Variable

COUNTER_MODULE = "step_counter"
COUNTER = "steps"


def with_step_counter(game: Game, k: int) -> Game:
    """``game`` stopped after ``k`` steps (see the module docstring)."""
    if game.model_type != "csg":
        raise SpecError(f"the step counter counts a csg's joint moves; a {game.model_type}'s unlabelled commands "
                        "interleave", hint="check the csg target (--model-type csg)")
    if k < 0:
        raise SpecError(f"a step counter needs a non-negative number of steps, not {k}")
    taken = {v.name for v in game.all_variables()} | {m.name for m in game.modules}
    if COUNTER in taken or COUNTER_MODULE in taken:
        raise SpecError(f"the model already has a variable or module named `{COUNTER}` or `{COUNTER_MODULE}`",
                        hint="the k-step model adds its step counter under these names")
    running = Binary("<", Ref(COUNTER), Lit(k))
    modules = tuple(replace(m, commands=tuple(replace(c, guard=conj(running, c.guard)) for c in m.commands))
                    for m in game.modules)
    tick = Command((), running, (Update(Lit(1.0), (Assignment(COUNTER, Binary("+", Ref(COUNTER), Lit(1))),)),),
                   f"step counter: the first {k} steps")
    counter = Module(COUNTER_MODULE, (Variable(COUNTER, IntType(Lit(0), Lit(k)), Lit(0)),), (tick,))
    return replace(game, modules=modules + (counter,))
