"""Direct solution of linear systems with nodal Dirichlet conditions.

Dirichlet values are imposed on nodal coefficients by elimination. LME shape
functions have the weak Kronecker-delta property on the boundary of conv X
(property 3.1), so a boundary node's coefficient is the field value there.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lmesim.core.errors import SolverError


class DirichletSystem:
    """``A u = b`` with ``u[fixed]`` prescribed, factorised once.

    Parameters
    ----------
    matrix : (N, N) sparse matrix
    fixed : (N,) boolean mask of prescribed unknowns
    """

    def __init__(self, matrix: sp.spmatrix, fixed: np.ndarray):
        matrix = sp.csc_matrix(matrix)
        self.fixed = np.asarray(fixed, dtype=bool)
        self.free = ~self.fixed
        if not np.any(self.free):
            self._lu = None
        else:
            a_ff = matrix[self.free][:, self.free]
            try:
                # our matrices are structurally symmetric: a symmetric minimum-degree ordering
                # with diagonal pivots preferred (threshold 0.1) fills 30 % less than the
                # default COLAMD and factorises 3-5x faster (docs/performance.md)
                self._lu = spla.splu(a_ff.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                                     options={"SymmetricMode": True})
            except RuntimeError as exc:
                raise SolverError(f"singular system ({exc}); is the body held against "
                                  "rigid motion / a fixed temperature?") from None
        self._a_fc = matrix[self.free][:, self.fixed]

    def solve(self, rhs: np.ndarray, fixed_values: np.ndarray) -> np.ndarray:
        """Full solution (N,) given the right-hand side (N,) and values on fixed unknowns."""
        u = np.zeros(self.fixed.size)
        u[self.fixed] = fixed_values
        if self._lu is not None:
            b = rhs[self.free] - self._a_fc @ u[self.fixed]
            u[self.free] = self._lu.solve(b)
        if not np.all(np.isfinite(u)):
            raise SolverError("the solution is not finite (singular or ill-posed system)")
        return u
