"""Linear solvers behind one interface, with a residual check on every solve.

A :class:`LinearSolver` factorises a sparse matrix once and solves for as many
right-hand sides as needed; :func:`checked_solve` verifies each solution (finite,
relative residual below a tolerance) so that a singular or ill-conditioned system
fails with a :class:`~lmesim.core.errors.SolverError` instead of returning
displacements of 1e11 m. :func:`null_modes` names the rigid modes (or the uniform
temperature) that the constraints leave free, before anything is factorised.

Dirichlet values are imposed on nodal coefficients by elimination
(:mod:`lmesim.solvers.constraints`). LME shape functions have the weak
Kronecker-delta property on the boundary of conv X (property 3.1), so a boundary
node's coefficient is the field value there.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lmesim.core.errors import SolverError

#: Largest accepted relative residual ``|A x - b| / (|A| |x| + |b|)`` of a linear solve.
RESIDUAL_TOL = 1e-8


class Factorization(Protocol):
    """A factorised matrix."""

    def solve(self, rhs: np.ndarray) -> np.ndarray:  # (N,) or (N, k) -> same shape
        ...


class LinearSolver(Protocol):
    """Factorises sparse matrices; swap it for an iterative solver without touching the callers."""

    name: str

    def factorize(self, matrix: sp.spmatrix) -> Factorization:
        ...


class _SuperLU:
    def __init__(self, lu):
        self._lu = lu

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        return self._lu.solve(rhs)


class DirectSolver:
    """SuperLU with a symmetric minimum-degree ordering (our matrices are structurally symmetric).

    Diagonal pivots are preferred (threshold 0.1): 30 % less fill and a 3-5x faster
    factorisation than the default COLAMD (docs/performance.md).
    """

    name = "superlu"

    def factorize(self, matrix: sp.spmatrix) -> Factorization:
        try:
            lu = spla.splu(sp.csc_matrix(matrix), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                           options={"SymmetricMode": True})
        except RuntimeError as exc:
            raise SolverError(f"singular system ({exc}); is the body held against rigid motion "
                              "and is its temperature level fixed?") from None
        return _SuperLU(lu)


def checked_solve(factorization: Factorization, matrix: sp.spmatrix, rhs: np.ndarray, what: str,
                  tol: float = RESIDUAL_TOL) -> np.ndarray:
    """Solve and verify: finite entries and ``|A x - b| <= tol (|A|_inf |x| + |b|)`` (inf-norms).

    Raises
    ------
    SolverError
        naming ``what`` (e.g. "steady conduction") and the residual found.
    """
    x = factorization.solve(rhs)
    if not np.all(np.isfinite(x)):
        raise SolverError(f"{what}: the solution is not finite (singular or ill-posed system)")
    a_norm = float(abs(matrix).sum(axis=1).max()) if matrix.shape[0] else 0.0
    scale = a_norm * float(np.abs(x).max(initial=0.0)) + float(np.abs(rhs).max(initial=0.0))
    residual = float(np.abs(matrix @ x - rhs).max(initial=0.0))
    if scale > 0 and residual > tol * scale:
        raise SolverError(f"{what}: linear solve residual {residual / scale:.2e} (relative) exceeds {tol:g}: "
                          "the system is singular or too ill-conditioned")
    return x


def null_modes(matrix: sp.spmatrix, modes: Mapping[str, np.ndarray], tol: float = 1e-9) -> list[str]:
    """Names of the ``modes`` (vectors on the matrix's unknowns) that the matrix annihilates.

    A mode ``r`` counts as free when ``|A r| <= tol |A|_inf |r|``: a rigid motion that no
    constraint touches, or a uniform temperature with no imposed temperature and no
    convection. Modes that vanish on the unknowns (fully constrained) are skipped.
    """
    a_norm = float(abs(matrix).sum(axis=1).max()) if matrix.shape[0] else 0.0
    free = []
    for name, r in modes.items():
        r_norm = float(np.abs(r).max(initial=0.0))
        if r_norm == 0.0:
            continue
        if float(np.abs(matrix @ r).max(initial=0.0)) <= tol * a_norm * r_norm:
            free.append(name)
    return free
