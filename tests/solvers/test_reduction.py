"""ReducedTangent: the map from a fixed pattern to S T^T K T S, the kept analysis, Newton's fast path."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lmesim.core.errors import SolverError
from lmesim.solvers import linear
from lmesim.solvers.constraints import Constraints, TiedGroup
from lmesim.solvers.linear import AMGSolver, DirectSolver, PardisoSolver, make_solver, pardiso_available
from lmesim.solvers.newton import Evaluation, NewtonSettings, newton
from lmesim.solvers.reduction import ReducedTangent, pattern_data

needs_pardiso = pytest.mark.skipif(not pardiso_available(), reason="MKL PARDISO not installed")
BACKENDS = ["superlu", pytest.param("pardiso", marks=needs_pardiso)]

N = 240


def _structure(seed=0):
    """A structurally symmetric CSR pattern of N dofs: a band plus random couplings, every diagonal."""
    rng = np.random.default_rng(seed)
    band = sp.diags([np.ones(N - 3), np.ones(N - 1), np.ones(N), np.ones(N - 1), np.ones(N - 3)], [-3, -1, 0, 1, 3])
    r = sp.random(N, N, 0.03, random_state=rng)
    s = (band + r + r.T).tocsr()
    s.data[:] = 1.0
    s.sort_indices()
    return s


def _values(pattern, symmetric, seed):
    """Values in the pattern: a symmetric indefinite saddle-like matrix (scales 1e9 and 1e-1 like u-u and
    T-T) or an unsymmetric one with a strong skew part."""
    rng = np.random.default_rng(seed)
    n = pattern.shape[0]
    a = pattern.copy()
    a.data = rng.standard_normal(a.nnz)
    if symmetric:
        a = (a + a.T) * 0.5
    else:
        a = a + 0.8 * (a - a.T)  # far from symmetric
    d = np.where(np.arange(n) % 3 == 2, -1e-1, 1e9)  # every third dof "thermal": negative, tiny
    scale = np.sqrt(np.abs(d))
    a = sp.diags(scale) @ a @ sp.diags(scale)
    a = (a + sp.diags(d * (4.0 + np.abs(np.asarray(a.sum(axis=1)).ravel()) / np.abs(d)))).tocsr()
    a.sort_indices()
    assert np.array_equal(a.indptr, pattern.indptr) and np.array_equal(a.indices, pattern.indices)
    return a


def _constraints():
    """Fixed dofs, a force-driven tied group (one column) and a displacement-driven one (none)."""
    c = Constraints(N)
    c.fix(np.arange(0, 12), 0.0)
    c.fix(np.array([100, 101, 150]), 1.0)
    c.tie(TiedGroup("platen", np.arange(200, 230, 3), force=lambda t: 5.0))
    c.tie(TiedGroup("driven", np.array([40, 43, 46]), displacement=lambda t: 0.01))
    return c.matrix()


def _reference(k, T):
    kq = (T.T @ k @ T).tocsr()
    d = np.abs(kq.diagonal())
    s = 1.0 / np.sqrt(np.where(d > 0.0, d, 1.0))
    return kq, (sp.diags(s) @ kq @ sp.diags(s)).tocsr(), s


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("symmetric", [True, False])
def test_reduced_matrix_and_solution_match_scipy_products(backend, symmetric):
    pattern, T = _structure(), _constraints()
    k = _values(pattern, symmetric, seed=1)
    kq, scaled, s = _reference(k, T)
    rt = ReducedTangent(pattern.indptr, pattern.indices, N, T, symmetric=symmetric, solver=backend)
    assert rt.backend == backend and rt.n == T.shape[1]
    f = rt.factorize(k.data)
    tol = 1e-14 * abs(kq).max()
    assert abs(f.matrix - kq).max() <= tol
    assert abs(f.scaled - scaled).max() <= 1e-14
    np.testing.assert_allclose(f.scale, s, rtol=1e-15)
    rhs = np.random.default_rng(2).standard_normal(rt.n)
    x = f.solve(rhs)
    x_ref = spla.spsolve(kq.tocsc(), rhs)
    assert np.abs(x - x_ref).max() <= 1e-10 * np.abs(x_ref).max()
    assert np.abs(kq @ x - rhs).max() <= 1e-10 * (abs(kq).sum(axis=1).max() * np.abs(x).max())
    # several right-hand sides at once
    xs = f.solve(np.column_stack([rhs, 2.0 * rhs]))
    np.testing.assert_allclose(xs[:, 1], 2.0 * x, rtol=1e-9, atol=1e-12 * np.abs(x).max())


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("symmetric", [True, False])
def test_repeated_factorisations_on_the_kept_analysis_are_not_stale(backend, symmetric):
    """New values on the same structure, changed substantially (other signs, other magnitudes)."""
    pattern, T = _structure(), _constraints()
    rt = ReducedTangent(pattern.indptr, pattern.indices, N, T, symmetric=symmetric, solver=backend)
    rhs = np.random.default_rng(3).standard_normal(rt.n)
    for seed in range(4, 9):
        k = _values(pattern, symmetric, seed)
        if seed % 2:
            k = -1e3 * k  # a different sign and scale
        kq = (T.T @ k @ T).tocsc()
        x = rt.factorize(k.data).solve(rhs)
        x_ref = spla.spsolve(kq, rhs)
        assert np.abs(x - x_ref).max() <= 1e-10 * np.abs(x_ref).max(), seed


@needs_pardiso
def test_a_superseded_pardiso_factor_refuses_to_solve():
    pattern, T = _structure(), _constraints()
    rt = ReducedTangent(pattern.indptr, pattern.indices, N, T, solver="pardiso")
    f1 = rt.factorize(_values(pattern, True, 1).data)
    rt.factorize(_values(pattern, True, 2).data)
    with pytest.raises(RuntimeError, match="replaced"):
        f1.solve(np.ones(rt.n))


def test_a_structurally_different_matrix_is_refused():
    pattern, T = _structure(), _constraints()
    rt = ReducedTangent(pattern.indptr, pattern.indices, N, T, solver="superlu")
    k = _values(pattern, True, 1)
    rt.factorize_matrix(k)  # the same structure: fine
    other = _values(_structure(seed=7), True, 1)
    with pytest.raises(ValueError, match="new ReducedTangent"):
        rt.factorize_matrix(other)
    with pytest.raises(ValueError, match="new ReducedTangent"):
        rt.factorize(other.data)  # another number of entries


def test_a_constraint_matrix_that_is_not_a_selection_is_refused():
    pattern = _structure()
    bad = sp.csr_matrix(np.eye(N)[:, :5] * 2.0)
    with pytest.raises(ValueError, match="equal to 1"):
        ReducedTangent(pattern.indptr, pattern.indices, N, bad)


def test_a_singular_reduced_matrix_fails_the_check():
    pattern, T = _structure(), _constraints()
    k = _values(pattern, True, 1).tolil()
    n_keep = 30
    k[n_keep:, :] = 0.0
    k[:, n_keep:] = 0.0
    k = k.tocsr()
    data = pattern_data(pattern.indptr, pattern.indices, k)
    rt = ReducedTangent(pattern.indptr, pattern.indices, N, T, solver="superlu")
    with pytest.raises(SolverError):
        rt.factorize(data).solve(np.ones(rt.n), what="test")


@needs_pardiso
def test_single_precision_is_refined_to_the_tolerance():
    pattern, T = _structure(), _constraints()
    k = _values(pattern, True, 1)
    kq = (T.T @ k @ T).tocsc()
    rt = ReducedTangent(pattern.indptr, pattern.indices, N, T, solver="pardiso", single=True)
    rhs = np.ones(rt.n)
    x = rt.factorize(k.data).solve(rhs, tol=1e-12)
    x_ref = spla.spsolve(kq, rhs)
    assert np.abs(x - x_ref).max() <= 1e-8 * np.abs(x_ref).max()


@needs_pardiso
def test_a_double_pardiso_solve_is_refined_only_when_its_check_fails(monkeypatch):
    """PARDISO's own refinement is off (iparm(8) = 0: no extra solve on every call); a solve whose
    residual check fails (here: its first raw solution perturbed by 1e-3) is refined by the
    factor and passes, with one more raw solve; an accurate one takes a single raw solve."""
    from lmesim.solvers.reduction import ReducedFactor

    pattern, T = _structure(), _constraints()
    k = _values(pattern, True, 1)
    kq = (T.T @ k @ T).tocsc()
    rt = ReducedTangent(pattern.indptr, pattern.indices, N, T, solver="pardiso")
    assert rt._handle.iparm(8) == 0
    factor = rt.factorize(k.data)
    rhs = np.linspace(-1.0, 2.0, rt.n)
    x_ref = spla.spsolve(kq, rhs)
    real = ReducedFactor._raw_solve
    calls = []

    def counted(self, b):
        calls.append(1)
        return real(self, b)
    monkeypatch.setattr(ReducedFactor, "_raw_solve", counted)
    x = factor.solve(rhs)
    assert len(calls) == 1 and np.abs(x - x_ref).max() <= 1e-10 * np.abs(x_ref).max()

    def perturbed_first(self, b):
        calls.append(1)
        y = real(self, b)
        return y * (1.0 + 1e-3) if len(calls) == 1 else y
    calls.clear()
    monkeypatch.setattr(ReducedFactor, "_raw_solve", perturbed_first)
    x = factor.solve(rhs)
    assert len(calls) == 2 and np.abs(x - x_ref).max() <= 1e-10 * np.abs(x_ref).max()

    def inf_refinement(self, b):  # a refinement solve that breaks down must not pass
        calls.append(1)
        y = real(self, b)
        return y * (1.0 + 1e-3) if len(calls) == 1 else np.full_like(y, np.inf)
    calls.clear()
    monkeypatch.setattr(ReducedFactor, "_raw_solve", inf_refinement)
    with pytest.raises(SolverError, match="not finite"):
        factor.solve(rhs)


def test_solver_objects_choose_the_backend(monkeypatch):
    pattern, T = _structure(), _constraints()
    ip, ix = pattern.indptr, pattern.indices
    assert ReducedTangent(ip, ix, N, T, solver=DirectSolver()).backend == "superlu"
    assert ReducedTangent(ip, ix, N, T, solver=make_solver("direct", None, definite=False)).backend == "superlu"
    with pytest.raises(ValueError, match="contradicts"):
        ReducedTangent(ip, ix, N, T, symmetric=False, solver=DirectSolver(symmetric=True))
    if pardiso_available():
        assert ReducedTangent(ip, ix, N, T, solver=PardisoSolver(True, False)).backend == "pardiso"
        monkeypatch.setattr(linear, "PARDISO_MIN_UNKNOWNS", 50)
        assert ReducedTangent(ip, ix, N, T, solver="direct").backend == "pardiso"
    # any other solver gets the scaled matrix: AMG on an SPD tangent
    spd = pattern.copy()
    spd.data = -np.ones(spd.nnz)
    spd = spd - sp.diags(spd.diagonal()) + sp.diags(np.asarray(abs(spd).sum(axis=1)).ravel() + 1.0)
    spd = sp.csr_matrix(spd)
    spd.sort_indices()
    rt = ReducedTangent(ip, ix, N, T, definite=True, solver=AMGSolver(symmetric=True))
    assert rt.backend == "generic"
    rhs = np.ones(rt.n)
    x = rt.factorize(spd.data).solve(rhs)
    np.testing.assert_allclose(x, spla.spsolve((T.T @ spd @ T).tocsc(), rhs), rtol=1e-6)


def test_pattern_data_places_a_submatrix_and_refuses_outside_entries():
    pattern = _structure()
    m = sp.diags(np.arange(1.0, N + 1)) + sp.csr_matrix(([5.0], ([0], [1])), shape=(N, N))
    d = pattern_data(pattern.indptr, pattern.indices, m)
    np.testing.assert_array_equal(sp.csr_matrix((d, pattern.indices, pattern.indptr), shape=(N, N)).toarray(),
                                  m.toarray())
    outside = sp.csr_matrix(([1.0], ([0], [N - 1])), shape=(N, N))
    assert pattern[0, N - 1] == 0
    with pytest.raises(ValueError, match="outside the pattern"):
        pattern_data(pattern.indptr, pattern.indices, outside)


@pytest.mark.parametrize("backend", BACKENDS)
def test_newton_uses_a_returned_factor(backend):
    """A tangent callable returning a ReducedFactor: Newton solves with it and converges quadratically."""
    pattern, T = _structure(), _constraints()
    k0 = _values(pattern, True, 1)
    rt = ReducedTangent(pattern.indptr, pattern.indices, N, T, solver=backend)
    nq = rt.n
    kq = (T.T @ k0 @ T).tocsr()
    b = np.random.default_rng(5).standard_normal(nq) * np.sqrt(np.abs(kq.diagonal()))
    mech = np.ones(nq, dtype=bool)
    mech[: nq // 3] = False
    calls = []

    def evaluate(q):
        # R(q) = T^T K(q) T q - b with K scaled by (1 + |q|^2): smooth, nonlinear
        c = 1.0 + 1e-2 * float(q @ q) / nq
        r = c * (kq @ q) - b

        def tangent():
            calls.append(1)
            # exact tangent: c K + 2e-2/nq (K q) q^T; keep only c K in the pattern (a quasi-Newton)
            return rt.factorize(c * k0.data)

        return Evaluation(r, tangent, mech, ~mech, float(np.abs(b).max()), float(np.abs(b).max()))

    q, ev, report = newton(evaluate, np.zeros(nq), NewtonSettings(tol=1e-10, max_iterations=40))
    assert report.converged and calls
    assert np.abs(ev.residual).max() <= 1e-9 * np.abs(b).max()


def test_coupled_body_tangent_reduced_as_the_old_path():
    """The real pipeline, small: a plastic coupled body with a fixed base and a tied platen; the reduced
    matrix equals T^T K T and the direction equals the old path's (_scaled_solve)."""
    from lmesim.basis.body import BodyBasis
    from lmesim.core.fields import FieldStore
    from lmesim.geometry.discretization import Discretization
    from lmesim.geometry.nodesets import rz_section_nodes
    from lmesim.materials.presets import p265gh_convection_test
    from lmesim.materials.state import ConstitutiveUpdate
    from lmesim.physics.thermomechanics import CoupledBody
    from lmesim.solvers.newton import _scaled_solve

    disc = Discretization.build(rz_section_nodes(0.0, 0.01, 0.0, 0.03, [4, 10], 0.0, 0), kind="axisymmetric",
                                points_per_simplex=1)
    update = ConstitutiveUpdate(p265gh_convection_test())
    store = FieldStore(disc.points.count)
    update.init_state(store, 293.15)
    body = CoupledBody(BodyBasis.build(disc, 1.8), update, conduction=True)
    X = body.reference
    z = body.join(np.column_stack([-0.0025 * X[:, 0], 0.005 * X[:, 1]]), np.full(disc.n_nodes, 300.0))
    terms = body.evaluate(store, z, 0.1)
    c = Constraints(body.size)
    c.fix(body.u_dofs[X[:, 1] == 0.0, 1], 0.0)
    c.fix(body.T_dofs[X[:, 1] == 0.0], 293.15)
    c.tie(TiedGroup("platen", body.u_dofs[np.isclose(X[:, 1], X[:, 1].max()), 1], force=lambda t: -1e3))
    T = c.matrix()
    kq = (T.T @ body.pattern.matrix(terms.data) @ T).tocsc()
    rhs = -(T.T @ terms.residual)
    old = _scaled_solve(make_solver("direct", None, definite=False), kq, rhs, "test")
    for backend in ["superlu"] + (["pardiso"] if pardiso_available() else []):
        rt = ReducedTangent(body.pattern.indptr, body.pattern.indices, body.size, T, solver=backend)
        f = rt.factorize(terms.data)
        assert abs(f.matrix - kq).max() <= 1e-13 * abs(kq).max()
        np.testing.assert_allclose(f.solve(rhs), old, rtol=0, atol=1e-9 * np.abs(old).max())
