"""Counterexample-guided refinement (the paper's Figure 3 loop): see docs/refinement.md.

``refine(spec)`` checks the spec's game, and while a ``safety`` property fails takes the
counterexamples, writes ``forbid`` rules (guard strengthening, action elimination) back into the
spec text and checks again, keeping the ``functional`` properties' values.
"""

from scmgc.refine.loop import DEFAULT_PASSES, Iteration, ModelSummary, RefineResult, refine  # noqa: F401
