"""What checking, refinement and shields share, on the game IR and the embedded engine's explored
game only (no files, no front end): safety goals (:mod:`~scmgc.analysis.goals`), witnesses
(:mod:`~scmgc.analysis.counterexample`), the symbolic one-step semantics and weakest
preconditions (:mod:`~scmgc.analysis.semantics`), and the forbid rules built from them
(:mod:`~scmgc.analysis.rewrite`, :mod:`~scmgc.analysis.rounds`, :mod:`~scmgc.analysis.simplify`).
See docs/architecture.md for the layers.
"""
