"""The words PRISM-games reserves: no identifier the backend emits may be one of them.

Taken from the keyword tokens of PRISM-games' grammar (``prism/src/parser/PrismParser.jj``,
the tokens before ``NOT``; ``array`` and ``of`` are commented out there). Labels, reward
structures and property names are printed quoted, so only bare identifiers are concerned:
constants, variables, formulas, modules, players and actions.

>>> is_reserved("clock"), is_reserved("Pmax"), is_reserved("r1_x")
(True, True, False)
"""

from __future__ import annotations

PRISM_KEYWORDS = frozenset("""
A bool clock const csg ctmc ctmdp C disc double dtmc E endinit endinvariant endmodule endobservables
endplayer endrewards endsystem false formula filter func F Fc global G init invariant I int label
maxmax maxmin max mdp minmax minmin min module X nondeterministic observable observables
Pmaxmax Pmaxmin Pmax Pminmax Pminmin Pmin P player pomdp popta probabilistic prob pta rate rewards
Rmaxmax Rmaxmin Rmax Rminmax Rminmin Rmin R S stochastic stpg smg system tptg true U W
""".split())


def is_reserved(name: str) -> bool:
    return name in PRISM_KEYWORDS
