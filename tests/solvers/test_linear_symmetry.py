"""Unsymmetric tangents (issue 15, item 6): the symmetry flag reaches every direct-solver path and an
unsymmetric matrix is solved as it is, never through its upper triangle."""

import numpy as np
import pytest
import scipy.sparse as sp

from lmesim.solvers import linear
from lmesim.solvers.linear import DirectSolver, PardisoSolver, checked_solve, direct_solver, make_solver
from lmesim.solvers.newton import Evaluation, NewtonFailure, NewtonSettings, _scaled_solve, newton
from lmesim.solvers.reduction import ReducedTangent

needs_pardiso = pytest.mark.skipif(not linear.pardiso_available(), reason="MKL PARDISO not installed")

N = 150


def _unsymmetric(n=N, seed=0):
    """Structurally symmetric, numerically far from symmetric, rows scaled over ten orders (u and T dofs)."""
    rng = np.random.default_rng(seed)
    a = sp.diags([-1.3 * np.ones(n - 1), 3.0 * np.ones(n), -0.2 * np.ones(n - 1)], [-1, 0, 1]).tocsr()
    r = sp.random(n, n, 0.03, random_state=rng)
    pattern = ((r + r.T) != 0).astype(float)
    a = a + pattern.multiply(sp.csr_matrix(rng.uniform(-0.5, 0.5, (n, n))))  # independent values at (i,j), (j,i)
    d = np.where(np.arange(n) % 3 == 2, 1e-1, 1e9)
    s = sp.diags(np.sqrt(d))
    a = (s @ a @ s).tocsr()
    a.sort_indices()
    assert abs(a - a.T).max() > 0.1 * abs(a).max()
    return a


def _residual(a, x, b):
    """Componentwise backward error: max_i |A x - b|_i / (|A| |x| + |b|)_i (blind to the row scales)."""
    x = x.reshape(len(b), -1)
    b2 = b.reshape(len(b), -1)
    return float((np.abs(a @ x - b2) / (abs(a) @ np.abs(x) + np.abs(b2))).max())


def test_superlu_unsymmetric_mode():
    a = _unsymmetric()
    b = np.ones(N)
    solver = DirectSolver(symmetric=False)
    assert solver.options["options"]["SymmetricMode"] is False
    assert _residual(a, solver.factorize(a).solve(b), b) <= 1e-10
    # (SuperLU's symmetric mode only prefers diagonal pivots: it is an LU of the whole matrix too)
    assert _residual(a, DirectSolver(symmetric=True).factorize(a).solve(b), b) <= 1e-10


@needs_pardiso
def test_pardiso_unsymmetric_type_solves_and_the_symmetric_one_would_not():
    a = _unsymmetric()
    b = np.ones(N)
    solver = PardisoSolver(symmetric=False)
    assert solver.matrix_type == linear.PARDISO_NONSYMMETRIC
    x = checked_solve(solver.factorize(a), a, b, "test", tol=1e-10)
    assert _residual(a, x, b) <= 1e-10
    # ignoring the flag (the upper triangle read as the whole symmetric matrix) gives another answer
    wrong = PardisoSolver(symmetric=True, definite=False).factorize(a).solve(b)
    assert _residual(a, wrong, b) > 1e-3


@needs_pardiso
def test_the_flag_flows_through_make_solver_and_direct_solver(monkeypatch):
    monkeypatch.setattr(linear, "PARDISO_MIN_UNKNOWNS", 50)
    a = _unsymmetric()
    b = np.ones(N)
    for solver in (make_solver("direct", N, symmetric=False, definite=False),
                   make_solver("direct", None, symmetric=False, definite=False),
                   make_solver("pardiso", N, symmetric=False),
                   direct_solver(N, symmetric=False, definite=False)):
        assert _residual(a, solver.factorize(a).solve(b), b) <= 1e-10, solver
    assert make_solver("superlu", symmetric=False).symmetric is False
    assert direct_solver(N, symmetric=False, reused=True).symmetric is False


@pytest.mark.parametrize("backend", ["superlu", pytest.param("pardiso", marks=needs_pardiso)])
def test_newton_scaled_solve_and_reduced_tangent_solve_unsymmetric(backend, monkeypatch):
    monkeypatch.setattr(linear, "PARDISO_MIN_UNKNOWNS", 50)
    a = _unsymmetric()
    b = np.random.default_rng(1).standard_normal(N)
    solver = DirectSolver(False) if backend == "superlu" else PardisoSolver(symmetric=False)
    x = _scaled_solve(solver, a.tocsc(), b, "test")
    assert _residual(a, x, b) <= 1e-10
    rt = ReducedTangent(a.indptr, a.indices, N, sp.identity(N, format="csr"), symmetric=False, solver=backend)
    y = rt.factorize(a.data).solve(b)
    assert _residual(a, y, b) <= 1e-10
    # symmetric=True reads the upper triangle only (PARDISO): the answer of another matrix, which its
    # own check (against that stored triangle) cannot see, so the flag must be right
    if backend == "pardiso":
        sym = ReducedTangent(a.indptr, a.indices, N, sp.identity(N, format="csr"), symmetric=True, solver=backend)
        assert _residual(a, sym.factorize(a.data).solve(b), b) > 1e-3


@needs_pardiso
def test_newton_symmetric_flag_chooses_the_default_solver(monkeypatch):
    """An unsymmetric linear problem: one Newton step with symmetric=False; the symmetric default
    solver (PARDISO's upper triangle) fails its residual check instead of returning a wrong step."""
    monkeypatch.setattr(linear, "PARDISO_MIN_UNKNOWNS", 50)
    a = _unsymmetric().tocsc()
    b = np.random.default_rng(2).standard_normal(N) * np.sqrt(np.abs(a.diagonal()))
    mech = np.arange(N) % 3 != 2

    def evaluate(q):
        return Evaluation(a @ q - b, lambda: a, mech, ~mech, float(np.abs(b).max()), float(np.abs(b).max()))

    q, ev, report = newton(evaluate, np.zeros(N), NewtonSettings(tol=1e-10), symmetric=False)
    assert report.converged and report.iterations <= 2
    with pytest.raises(NewtonFailure, match="residual"):
        newton(evaluate, np.zeros(N), NewtonSettings(tol=1e-10), symmetric=True)
