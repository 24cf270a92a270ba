"""Linear systems of transient Markov chains, ``(I - Q) y = b``, solved block by block in
topological order (:func:`scmgc.verify.topological.blocks`).

One sparse LU of the whole chain fills in along the chain's cycles: on the 10 x 10 grid
crossing (10,000 states, a 4-dimensional grid) one factorisation took 0.2 s and the sound
certificates make about a hundred, and on the 18 x 18 one (104,976 states) a single one did not
finish in minutes. Most models move forward in some coordinate (a robot's progress, a counter),
so their chains split into many small strongly connected components: solved sinks first, each
block's system reads only itself and blocks already solved, and the LU of a block fills in
within the block only. The solution is the same (up to rounding); each block's is refined
against its own residual, which is the whole system's residual on those rows.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp

from scmgc.verify import topological

#: Rounds of iterative refinement per block (the certificates read residuals down to rounding).
REFINE = 2


def solve_transient(inner: sp.csr_matrix, b: np.ndarray) -> np.ndarray | None:
    """``y`` with ``(I - inner) y = b`` (``inner``: a square substochastic matrix from which every
    state can leave), or None if a block's LU fails or gives a non-finite solution."""
    import scipy.sparse.linalg as spla  # here: it imports scipy.linalg, a tenth of a second at start-up

    n = inner.shape[0]
    inner = sp.csr_matrix(inner)
    y = np.zeros(n)
    for part in topological.blocks(inner, np.arange(n), np.ones(n, bool)):
        rows = inner[part]
        rhs = b[part] + rows @ y  # y is still 0 on this block and the later ones: the earlier blocks' share
        A = (sp.identity(len(part), format="csc") - rows[:, part]).tocsc()
        try:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", spla.MatrixRankWarning)
                lu = spla.splu(A)
                sol = lu.solve(rhs)
                for _ in range(REFINE):
                    sol = sol + lu.solve(rhs - A @ sol)
        except (RuntimeError, ValueError):
            return None
        if not np.isfinite(sol).all():
            return None
        y[part] = sol
    return y
