"""A constrained linear system ``A u = b`` with ``u = T q + g``, factorised once.

Before factorising it checks that the constraints remove every null mode the caller
names (rigid motions, a uniform temperature): a body held by tractions only, or a
steady conduction problem with fluxes only, fails here with a message that names the
free modes, instead of "completing" with displacements of 1e11 m.

A system solved at every time step does as little per solve as it can: with
time-independent constraints (:attr:`Constraints.time_independent`: numbers, no tied
group) the offset ``g`` and its load ``T^T A g`` are computed once; without tied groups
``T`` is a selection of the free dofs, applied by indexing instead of sparse products;
and the residual check of every solve uses the norm of the reduced matrix computed once.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import scipy.sparse as sp

from lmesim.core.errors import SolverError
from lmesim.solvers.constraints import Constraints
from lmesim.solvers.linear import RESIDUAL_TOL, DirectSolver, LinearSolver, checked_solve, matrix_norm, null_modes


def reduced_modes(t: sp.spmatrix, modes: Mapping[str, np.ndarray] | None) -> np.ndarray | None:
    """Full-space ``modes`` {name: (N,)} on the reduced unknowns of ``u = T q``, (nq, k): least squares.

    ``T`` (N, nq) has one 1 per row on the unknowns it carries, so ``T^T T`` is diagonal
    (the size of each tied group) and ``q = T^T r / diag(T^T T)``: a free dof keeps its
    value, a group takes its mean. None when there are no modes.
    """
    if not modes:
        return None
    r = np.column_stack([np.asarray(v, dtype=float) for v in modes.values()])
    counts = np.asarray(t.sum(axis=0)).ravel()
    return (t.T @ r) / np.maximum(counts, 1.0)[:, None]


class ConstrainedSystem:
    """``A u = b`` under :class:`Constraints`, reduced to ``T^T A T q = T^T (b - A g) + f_master``.

    Parameters
    ----------
    matrix : (N, N) sparse matrix A
    constraints : fixed dofs and tied groups
    what : name of the problem, for messages ("steady conduction", "elastic solve")
    modes : {name: (N,) vector} null modes of the unconstrained A to check (rigid motions, ...)
    solver : the linear solver (default: SuperLU, :class:`DirectSolver`), or a function
        of the number of reduced unknowns that returns one (e.g. ``lambda n:
        make_solver("auto", n)``: the size is known only after the reduction)
    advice : what to add when a mode is free, for the message
    near_null : {name: (N,) vector} the near-null space given to a solver that takes one
        (AMG: the rigid motions of elasticity); default ``modes``
    """

    def __init__(self, matrix: sp.spmatrix, constraints: Constraints, what: str,
                 modes: Mapping[str, np.ndarray] | None = None,
                 solver: LinearSolver | Callable[[int], LinearSolver] | None = None,
                 advice: str = "add a condition that fixes it",
                 near_null: Mapping[str, np.ndarray] | None = None):
        self.matrix = sp.csr_matrix(matrix)
        self.constraints = constraints
        self.what = what
        t = constraints.matrix()
        self._t = t
        self.reduced = (t.T @ self.matrix @ t).tocsc()
        if modes:
            free = self._free_modes(modes)
            if free:
                raise SolverError(f"{what}: the conditions leave {', '.join(free)} free: {advice}")
        self._factor = None
        self._constant: tuple[np.ndarray, np.ndarray] | None = None  # (g, T^T A g - master loads), cached
        self._free = None if constraints.groups else np.flatnonzero(np.asarray(t.sum(axis=1)).ravel() > 0)
        self._norm = matrix_norm(self.reduced)
        self.solver: LinearSolver | None = None
        if self.reduced.shape[0]:
            chosen = solver or DirectSolver()
            self.solver = chosen if hasattr(chosen, "factorize") else chosen(self.reduced.shape[0])
            if getattr(self.solver, "accepts_near_null", False):
                b = self.reduced_modes(near_null if near_null is not None else modes)
                self._factor = self.solver.factorize(self.reduced, near_null=b)
            else:
                self._factor = self.solver.factorize(self.reduced)

    def reduced_modes(self, modes: Mapping[str, np.ndarray] | None) -> np.ndarray | None:
        """The full-space ``modes`` on the reduced unknowns, (nq, k) (:func:`reduced_modes`)."""
        return reduced_modes(self._t, modes)

    def _free_modes(self, modes: Mapping[str, np.ndarray]) -> list[str]:
        admissible = {name: r for name, r in modes.items() if not self.constraints.holds(r)}
        return null_modes(self.matrix, admissible)

    def _lifted(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``g`` (N,) at time t and the part of the reduced right-hand side it makes,
        ``T^T A g - f_master`` (nq,); computed once for time-independent constraints."""
        if self._constant is not None:
            return self._constant
        g = self.constraints.offset(t)
        lifted = self._reduce(self.matrix @ g) - self.constraints.master_loads(t)
        if self.constraints.time_independent:
            self._constant = (g, lifted)
        return g, lifted

    def _reduce(self, v: np.ndarray) -> np.ndarray:
        """``T^T v`` (nq,) for a full vector (N,)."""
        return v[self._free] if self._free is not None else self._t.T @ v

    def solve(self, rhs: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Full solution ``u`` (N,) for the full right-hand side ``b`` (N,) at time t (s)."""
        g, lifted = self._lifted(t)
        if self._factor is None:
            return g.copy()
        q = self._checked_solve(self._reduce(rhs) - lifted)
        if self._free is None:
            return self._t @ q + g
        u = g.copy()
        u[self._free] = q
        return u

    def _checked_solve(self, b: np.ndarray, tol: float = RESIDUAL_TOL) -> np.ndarray:
        """:func:`~lmesim.solvers.linear.checked_solve` on the reduced system, with its norm computed once."""
        return checked_solve(self._factor, self.reduced, b, self.what, tol, norm=self._norm)

    def residual(self, u: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """``A u - b`` (N,): the reactions on constrained dofs (zero elsewhere up to round-off)."""
        return self.matrix @ u - rhs


class DirichletSystem:
    """``A u = b`` with ``u[fixed]`` given at each solve (a convenience over :class:`ConstrainedSystem`).

    matrix : (N, N) sparse; fixed : (N,) boolean mask of the prescribed unknowns
    """

    def __init__(self, matrix: sp.spmatrix, fixed: np.ndarray, what: str = "linear solve"):
        self.fixed = np.asarray(fixed, dtype=bool)
        self._values = np.zeros(int(self.fixed.sum()))
        constraints = Constraints(self.fixed.size)
        constraints.fix(self.fixed, lambda t: self._values)
        self._system = ConstrainedSystem(matrix, constraints, what)

    def solve(self, rhs: np.ndarray, fixed_values: np.ndarray) -> np.ndarray:
        """Full solution (N,) given the right-hand side (N,) and the values on the fixed unknowns."""
        self._values = np.asarray(fixed_values, dtype=float)
        return self._system.solve(rhs)
