"""The solvers behind ``LinearSolver``: AMG against SuperLU, the automatic choice, failures."""

import numpy as np
import pytest
import scipy.sparse as sp

from lmesim.basis.body import BodyBasis
from lmesim.core.errors import SolverError
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes, rz_section_nodes
from lmesim.geometry.regions import boundary_point_mask, node_mask
from lmesim.physics.conditions import Convection, NodalValue, Traction
from lmesim.solvers import linear
from lmesim.solvers.constraints import Constraints, TiedGroup
from lmesim.solvers.elastic import ElasticProblem, RigidPlaten, rigid_modes
from lmesim.solvers.linear import (
    AUTO_AMG_MIN_UNKNOWNS,
    AUTO_AMG_MIN_UNKNOWNS_REUSED,
    PARDISO_MIN_UNKNOWNS,
    AMGSolver,
    DirectSolver,
    PardisoSolver,
    checked_solve,
    make_solver,
    pardiso_available,
)
from lmesim.solvers.system import ConstrainedSystem
from lmesim.solvers.thermal import ThermalProblem


@pytest.fixture(autouse=True)
def _small_coarse_grid(monkeypatch):
    """Test problems have a few hundred unknowns: a coarse level of 20 makes real multigrid hierarchies."""
    monkeypatch.setattr(linear, "AMG_MAX_COARSE", 20)


def _disc(nx=24, ny=8, kind="planar"):
    if kind == "axisymmetric":  # a hollow cylinder r in [0.05, 0.15], z in [0, 0.3]
        return Discretization.build(rz_section_nodes(0.05, 0.15, 0.0, 0.3, [ny, nx], 0.2, 3), kind="axisymmetric")
    return Discretization.build(rectangle_nodes([0, 0], [0.3, 0.1], [nx, ny], 0.2, 3))


def _thermal(solver, correction="symmetric", **kw):
    disc = _disc()
    bb = BodyBasis.build(disc, 1.8, correction=correction)
    return ThermalProblem(bb, 7850.0, 500.0, 46.0, [NodalValue(node_mask(disc, "x_min"), 793.15)],
                          convections=[Convection(boundary_point_mask(disc, "x_max"), 25.0, 293.15)],
                          linear_solver=solver, **kw)


def _elastic(solver, correction="symmetric", kind="planar", platen=False):
    disc = _disc(kind=kind)
    bb = BodyBasis.build(disc, 1.8, correction=correction)
    clamp = node_mask(disc, "y_min" if kind == "axisymmetric" else "x_min")
    bcs = [NodalValue(clamp, 0.0, i) for i in range(2)]
    tractions = [Traction(boundary_point_mask(disc, "x_max"), [1e6, -2e6])]
    platens = [RigidPlaten("top", node_mask(disc, "y_max") & ~clamp, 1, force=-5e3)] if platen else []
    return ElasticProblem(bb, 200e9, 0.3, bcs, tractions, platens, linear_solver=solver)


def _close(a, b, rel):
    assert np.abs(a - b).max() <= rel * np.abs(b).max(), np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("correction", ["symmetric", True], ids=["symmetric_cg", "test_side_bicgstab"])
def test_amg_steady_conduction_matches_superlu(correction):
    direct = _thermal("direct", correction).steady()
    problem = _thermal("amg", correction)
    amg = problem.steady()
    assert problem.steady_system().solver.name == "amg"
    assert problem.steady_system().solver.symmetric == (correction != True)  # noqa: E712
    _close(amg - 293.15, direct - 293.15, 1e-8)


@pytest.mark.parametrize("kind, platen, correction", [
    ("planar", False, "symmetric"), ("planar", True, "symmetric"), ("axisymmetric", False, "symmetric"),
    ("planar", False, True)], ids=["plane_strain", "with_platen", "axisymmetric", "test_side"])
def test_amg_elasticity_matches_superlu(kind, platen, correction):
    direct = _elastic("direct", correction, kind, platen).solve()
    amg = _elastic("amg", correction, kind, platen).solve()
    _close(amg, direct, 1e-8)


def test_rigid_modes_help_the_elastic_hierarchy():
    """Smoothed aggregation with the rigid motions as near-null space needs fewer iterations than with none."""
    problem = _elastic("direct")
    system = problem.system()
    b = system.reduced @ np.random.default_rng(0).standard_normal(system.reduced.shape[0])
    its = []
    for near_null in (system.reduced_modes(rigid_modes(problem.bb.disc.nodes, "planar")), None):
        factor = AMGSolver().factorize(system.reduced, near_null=near_null)
        checked_solve(factor, system.reduced, b, "elastic solve")
        its.append(factor.iterations)
    assert its[0] < its[1], its


def test_transient_amg_matches_superlu_and_warm_starts():
    times = np.concatenate([[0.0], np.cumsum(np.full(6, 20.0))])
    runs = {}
    for name in ("direct", "amg"):
        problem = _thermal(name)
        initial = np.full(problem.bb.disc.n_nodes, 293.15)
        runs[name] = [temp.copy() for _, temp in problem.transient(initial, times)]
    for a, d in zip(runs["amg"], runs["direct"], strict=True):
        _close(a - 293.15, d - 293.15, 1e-8)


def test_amg_that_does_not_converge_names_the_problem():
    problem = _thermal("amg")
    system = problem.steady_system()
    system._factor.maxiter = 1  # noqa: SLF001 -- one V-cycle cannot reach 1e-10
    with pytest.raises(SolverError, match=r"^steady conduction: the AMG-preconditioned CG .* did not converge.*"
                                          r"linear_solver = \"direct\""):
        system.solve(problem.load(0.0))


def test_amg_solves_several_right_hand_sides():
    a = sp.diags([-1.0, 2.05, -1.0], [-1, 0, 1], shape=(400, 400)).tocsr()
    rhs = np.random.default_rng(1).standard_normal((400, 3))
    x = checked_solve(AMGSolver().factorize(a), a, rhs, "test")
    assert x.shape == (400, 3)
    _close(x, DirectSolver().factorize(a).solve(rhs), 1e-8)


def test_amg_zero_rhs_gives_zero():
    a = sp.diags([-1.0, 2.05, -1.0], [-1, 0, 1], shape=(50, 50)).tocsr()
    assert not AMGSolver().factorize(a).solve(np.zeros(50)).any()


#: what "direct" gives on this machine to a large system
DIRECT = "pardiso" if pardiso_available() else "superlu"
needs_pardiso = pytest.mark.skipif(not pardiso_available(), reason="MKL PARDISO (pypardiso) not installed")


def test_automatic_choice_by_size_and_definiteness():
    assert make_solver("auto", AUTO_AMG_MIN_UNKNOWNS - 1).name == DIRECT
    assert make_solver("auto", PARDISO_MIN_UNKNOWNS - 1).name == "superlu"  # PARDISO's overhead dominates
    assert make_solver("auto", None).name == "direct"  # chosen per matrix
    assert make_solver("auto", AUTO_AMG_MIN_UNKNOWNS).name == "amg"
    assert make_solver("auto", 10 * AUTO_AMG_MIN_UNKNOWNS, definite=False).name == DIRECT
    assert make_solver("auto", AUTO_AMG_MIN_UNKNOWNS_REUSED - 1, reused=True).name == "superlu"
    assert make_solver("auto", AUTO_AMG_MIN_UNKNOWNS_REUSED, reused=True).name == "amg"
    assert make_solver("direct", 10 * AUTO_AMG_MIN_UNKNOWNS).name == DIRECT
    assert make_solver("superlu", 10).name == "superlu"
    # a time-step matrix keeps SuperLU: its solves are cheaper than PARDISO's
    assert make_solver("direct", 10 * PARDISO_MIN_UNKNOWNS, reused=True).name == "superlu"
    assert make_solver("amg", 10).name == "amg"
    assert make_solver("amg", 10, symmetric=False).symmetric is False
    assert make_solver("amg", 10, definite=False).symmetric is False  # no CG on an indefinite matrix
    assert make_solver("amg", 10, tol=1e-12).tol == 1e-12
    with pytest.raises(ValueError, match="unknown linear solver 'mumps'"):
        make_solver("mumps", 10)


def test_pardiso_refused_clearly_where_mkl_is_missing(monkeypatch):
    monkeypatch.setattr(linear, "_PARDISO_AVAILABLE", False)
    with pytest.raises(ValueError, match="needs MKL PARDISO: pip install pypardiso"):
        make_solver("pardiso", 10)
    assert make_solver("direct", 10 * PARDISO_MIN_UNKNOWNS).name == "superlu"  # "direct" falls back


def _saddle(n_u=60, n_t=30, seed=4):
    """A symmetric quasi-definite matrix [[A, B], [B^T, -C]] like the coupled u-T tangent."""
    rng = np.random.default_rng(seed)
    a = sp.diags([-1.0, 2.5, -1.0], [-1, 0, 1], shape=(n_u, n_u))
    c = sp.diags([-0.3, 1.0, -0.3], [-1, 0, 1], shape=(n_t, n_t))
    b = sp.random(n_u, n_t, density=0.1, random_state=rng)
    return sp.bmat([[a, b], [b.T, -c]]).tocsr()


@needs_pardiso
@pytest.mark.parametrize("kind", ["spd", "indefinite", "nonsymmetric"])
def test_pardiso_agrees_with_superlu(kind):
    rng = np.random.default_rng(2)
    if kind == "spd":
        a = sp.diags([-1.0, 2.05, -1.0], [-1, 0, 1], shape=(300, 300)).tocsr()
        solver = PardisoSolver(symmetric=True, definite=True)
    elif kind == "indefinite":
        a = _saddle()
        solver = PardisoSolver(symmetric=True, definite=False)
    else:
        a = (sp.diags([-1.3, 2.05, -0.7], [-1, 0, 1], shape=(300, 300)) + sp.random(300, 300, 0.01, random_state=rng)
             + 3 * sp.eye(300)).tocsr()
        solver = PardisoSolver(symmetric=False)
    rhs = rng.standard_normal((a.shape[0], 2))
    x = checked_solve(solver.factorize(a), a, rhs, "test", tol=1e-12)
    _close(x, DirectSolver().factorize(a.tocsc()).solve(rhs), 1e-10)
    x1 = checked_solve(solver.factorize(a), a, rhs[:, 0], "test", tol=1e-12)
    assert x1.shape == (a.shape[0],)


@needs_pardiso
def test_pardiso_uses_only_the_upper_triangle_of_a_symmetric_matrix():
    """The symmetric types read the upper triangle: an asymmetric lower part must not change the result."""
    a = _saddle()
    lower_changed = sp.triu(a) + sp.tril(2.0 * a, k=-1)
    rhs = np.ones(a.shape[0])
    x = PardisoSolver(symmetric=True, definite=False).factorize(lower_changed).solve(rhs)
    _close(x, DirectSolver().factorize(a.tocsc()).solve(rhs), 1e-10)
    # and the non-symmetric type does see it
    y = PardisoSolver(symmetric=False).factorize(lower_changed).solve(rhs)
    assert np.abs(y - x).max() > 1e-3 * np.abs(x).max()


@needs_pardiso
def test_pardiso_spd_type_refuses_an_indefinite_matrix():
    # (a singular matrix is named before it is factorised: ConstrainedSystem's null_modes)
    with pytest.raises(SolverError, match="PARDISO"):
        checked_solve(PardisoSolver(symmetric=True, definite=True).factorize(_saddle()), _saddle(),
                      np.ones(90), "test")


@needs_pardiso
def test_pardiso_handles_structurally_missing_diagonal_entries():
    a = sp.csr_matrix(np.array([[0.0, 1.0], [1.0, 0.0]]))  # no stored diagonal
    x = checked_solve(PardisoSolver(symmetric=True, definite=False).factorize(a), a, np.array([2.0, 3.0]), "test")
    np.testing.assert_allclose(x, [3.0, 2.0])


def test_auto_solver_of_a_small_problem_is_direct():
    problem = _thermal("auto")
    problem.steady()
    assert problem.steady_system().solver.name == "superlu"


@needs_pardiso
def test_direct_by_size_picks_per_matrix(monkeypatch):
    chooser = make_solver("direct", None, symmetric=True, definite=False)
    a = _saddle()
    assert isinstance(chooser.factorize(a), linear._SuperLU)  # noqa: SLF001 -- 90 unknowns
    monkeypatch.setattr(linear, "PARDISO_MIN_UNKNOWNS", 50)
    f = chooser.factorize(a)
    assert isinstance(f, linear._Pardiso)  # noqa: SLF001
    _close(f.solve(np.ones(90)), DirectSolver().factorize(a.tocsc()).solve(np.ones(90)), 1e-10)


def test_auto_keeps_the_direct_solver_longer_for_the_reused_step_matrix(monkeypatch):
    monkeypatch.setattr(linear, "AUTO_AMG_MIN_UNKNOWNS", 1)
    problem = _thermal("auto")
    assert problem.steady_system().solver.name == "amg"
    assert problem.transient_system(10.0).solver.name == "superlu"  # (a few hundred unknowns)


def test_constrained_system_passes_group_means_as_near_null_space():
    c = Constraints(6)
    c.fix(np.array([0]), 0.0)
    c.tie(TiedGroup("g", np.array([3, 4, 5]), force=lambda t: 1.0))
    a = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(6, 6)).tocsr() + sp.eye(6)
    system = ConstrainedSystem(a, c, "test")
    b = system.reduced_modes({"r": np.array([9.0, 1.0, 2.0, 3.0, 4.0, 8.0])})
    np.testing.assert_allclose(b.ravel(), [1.0, 2.0, 5.0])
    assert system.reduced_modes(None) is None


class _Counting:
    """A direct solver that counts its factorisations."""

    name = "counting"

    def __init__(self):
        self.count = 0

    def factorize(self, matrix):
        self.count += 1
        return DirectSolver().factorize(matrix)


def test_graded_grid_keeps_a_bounded_cache_with_unchanged_results():
    from lmesim.solvers.stepping import time_grid

    times = time_grid(3600.0, 200.0, 1.0, 1.15)
    distinct = len({round(float(d), 12) for d in np.diff(times)})
    assert distinct > 20
    results = {}
    for size in (2, 1000):
        problem = _thermal("direct", max_factorizations=size)
        counter = _Counting()
        problem._solver = lambda n, c=counter, **kw: c  # noqa: SLF001 -- count what the cache builds
        initial = np.full(problem.bb.disc.n_nodes, 293.15)
        results[size] = []
        for _, temp in problem.transient(initial, times):
            results[size].append(temp.copy())
            assert len(problem._transient) <= size  # noqa: SLF001
        assert counter.count == distinct  # a monotone graded grid never needs a dropped one again
    for a, b in zip(results[2], results[1000], strict=True):
        np.testing.assert_array_equal(a, b)


def test_cache_is_least_recently_used():
    problem = _thermal("direct", max_factorizations=2)
    first = problem.transient_system(1.0)
    problem.transient_system(2.0)
    assert problem.transient_system(1.0) is first  # used again: now the most recent
    problem.transient_system(3.0)  # drops 2.0, the least recently used
    assert list(problem._transient) == [1.0, 3.0]  # noqa: SLF001
    assert problem.transient_system(1.0) is first


def test_cache_size_below_one_is_refused():
    with pytest.raises(ValueError, match="max_factorizations"):
        _thermal("direct", max_factorizations=0)


def test_case_key_refuses_pardiso_where_mkl_is_missing(monkeypatch):
    from lmesim.analyses.solver_keys import linear_solver_choice

    check = linear_solver_choice("direct", "superlu", "pardiso")
    assert check("superlu") is None
    assert "one of direct, superlu, pardiso" in check("amg")
    monkeypatch.setattr(linear, "_PARDISO_AVAILABLE", False)
    assert "pip install pypardiso" in check("pardiso")
    monkeypatch.setattr(linear, "_PARDISO_AVAILABLE", True)
    assert check("pardiso") is None
