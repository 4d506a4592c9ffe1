"""The lean (1D/2D/3D-specialised) LME kernel and its numpy twin against the reference kernel.

Every comparison runs twice: for ``lmesim.basis.kernels.lme_evaluate`` (numba) and for
``lmesim.basis.numpy_kernels.lme_evaluate`` (the small-problem path, no numba).

``lmesim.basis.kernels_reference.lme_evaluate_reference`` is the generic kernel of the
previous release, unchanged: same neighbour lists in, the values, gradients, statuses
and multipliers must agree to 1e-12 (gradients relative to the point's largest, or to
the Newton tolerance times the condition number of J where that is larger: the stop
``|r| < tol`` defines the multiplier only that well), and the failure statuses must be
the same.
"""

import numpy as np
import pytest

from lmesim.basis.fastexp import EXP_MIN_ARG, exp_array
from lmesim.basis.kernels import (
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    STATUS_SINGULAR,
    STATUS_TOO_FEW,
    lme_evaluate,
)
from lmesim.basis.kernels_reference import lme_evaluate_reference
from lmesim.basis.lme import BasisError, LMEBasis
from lmesim.basis.numpy_kernels import lme_evaluate as lme_evaluate_numpy
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import grid_nodes

DIVISIONS = {1: [20], 2: [12, 9], 3: [5, 4, 4]}


def _jacobian_condition(values, y, offsets):
    """(m,) condition number of J = sum p y y^T - r r^T per point (dimensionless y)."""
    m = offsets.shape[0] - 1
    cond = np.empty(m)
    for q in range(m):
        p, yq = values[offsets[q]:offsets[q + 1]], y[offsets[q]:offsets[q + 1]]
        r = p @ yq
        cond[q] = np.linalg.cond((p[:, None] * yq).T @ yq - np.outer(r, r))
    return cond


KERNELS = {"lean": lme_evaluate, "numpy": lme_evaluate_numpy}


@pytest.fixture(params=list(KERNELS))
def kernel(request):
    return KERNELS[request.param]


def _compare(kernel, points, h, gamma, nodes, offsets, indices, lam0, tol=1e-14, max_iter=100):
    """Run ``kernel`` and the reference; assert agreement; return ``kernel``'s results."""
    m = points.shape[0]
    g = np.full(m, gamma)
    lam_new, lam_ref = lam0.copy(), lam0.copy()
    v, gr, st, it = kernel(points, h, g, nodes, offsets, indices, lam_new, tol, max_iter)
    v_ref, g_ref, st_ref, it_ref = lme_evaluate_reference(points, h, g, nodes, offsets, indices, lam_ref, tol,
                                                          max_iter)
    assert np.array_equal(st, st_ref)
    ok = st == STATUS_OK
    rows = np.repeat(np.arange(m), np.diff(offsets))
    entry_ok = ok[rows]
    assert np.abs(v - v_ref)[entry_ok].max(initial=0.0) < 1e-12
    scaled, scaled_ref = gr * h[rows, None], g_ref * h[rows, None]
    peak = np.zeros(m)
    np.maximum.at(peak, rows, np.abs(scaled_ref).max(axis=1))
    y = (points[rows] - nodes[indices]) / h[rows, None]
    cond = _jacobian_condition(v_ref, y, offsets)
    cond[~np.isfinite(cond)] = 1.0  # singular J: failed points, not compared
    # The Newton stop |r| < tol defines the multiplier only to about tol |J^-1|: two
    # correct kernels may differ by tol cond(J) relative where that exceeds 1e-12.
    allowed = peak * np.maximum(1e-12, tol * cond)
    err = np.abs(scaled - scaled_ref).max(axis=1)
    assert np.all(err[entry_ok] <= allowed[rows][entry_ok])
    assert np.all(np.abs(lam_new - lam_ref)[ok] <= np.maximum(1e-10, 10 * tol * cond[ok, None]))
    # the same Newton path: the counts differ only where the stop is decided by round-off
    # (the stall test a few 1e-14 above the tolerance, after 40-60 Polyak steps)
    assert np.all(np.abs(it - it_ref)[ok] <= 3)
    assert abs(np.sum(it[ok] - it_ref[ok])) <= 0.05 * max(1, np.count_nonzero(ok))
    return v, gr, st, it, lam_new


def _material_points(dim, perturbation, seed=2):
    nodes = grid_nodes([0.0] * dim, [1.0, 0.8, 0.6][:dim], DIVISIONS[dim], perturbation, seed)
    disc = Discretization.build(nodes, points_per_simplex=3 if dim < 3 else 4)
    return nodes, disc.points.x, disc.points.h, disc.simplices[disc.points.simplex]


def test_fast_exp_matches_numpy():
    rng = np.random.default_rng(0)
    x = np.concatenate([-rng.random(200_000) * 40.0, -rng.random(20_000) * 708.0, np.linspace(-1, 0, 1001),
                        [0.0, EXP_MIN_ARG, -1e-300, -5e-324]])
    ref = np.exp(x)
    assert (np.abs(exp_array(x) - ref) / ref).max() < 1.02 * np.finfo(float).eps
    below = exp_array(np.array([-708.5, -745.0, -1e4, -np.inf]))
    assert np.all(below == 0.0)
    assert np.isnan(exp_array(np.array([np.nan]))[0])


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("perturbation", [0.0, 0.3])
@pytest.mark.parametrize("gamma", [0.8, 1.8, 4.0, 9.44])
def test_same_results_as_reference_kernel(kernel, dim, perturbation, gamma):
    nodes, x, h, required = _material_points(dim, perturbation)
    basis = LMEBasis(nodes, gamma)
    offsets, indices = basis.neighbourhoods(x, h, required)
    v, gr, st, it, lam = _compare(kernel, x, h, gamma, nodes, offsets, indices, np.zeros_like(x))
    assert np.all(st == STATUS_OK)
    # warm start from a nearby multiplier, as in a time step whose points moved a little
    _compare(kernel, x, h, gamma, nodes, offsets, indices, lam * 0.9 + 0.01)


def test_failure_statuses_match_reference(kernel):
    nodes = grid_nodes([0.0, 0.0], [1.0, 1.0], [4, 4])
    basis = LMEBasis(nodes, 1.8)
    points = np.array([[0.5, 0.5], [1.2, 0.5], [0.3, 0.6], [1.0, 1.0 + 1e-3]])
    h = np.full(4, 0.25)
    off, idx = basis.neighbourhoods(points, h)
    _, _, st, _, _ = _compare(kernel, points, h, 1.8, nodes, off, idx, np.zeros_like(points))
    assert st.tolist() == [STATUS_OK, STATUS_NOT_CONVERGED, STATUS_OK, STATUS_NOT_CONVERGED]
    # too few neighbours, and a stop at max_iter
    _, _, st, _, _ = _compare(kernel, points[:1], h[:1], 1.8, nodes, np.array([0, 2]), np.array([5, 6]),
                              np.zeros((1, 2)))
    assert st.tolist() == [STATUS_TOO_FEW]
    _, _, st, _, _ = _compare(kernel, points[2:3], h[:1], 1.8, nodes, off[2:4] - off[2], idx[off[2]:off[3]],
                              np.zeros((1, 2)), max_iter=2)
    assert st.tolist() == [STATUS_NOT_CONVERGED]
    # collinear nodes in 2D: J is singular
    line = np.column_stack([np.linspace(0, 1, 6), np.zeros(6)])
    _, _, st, _, _ = _compare(kernel, np.array([[0.5, 0.0]]), np.array([0.2]), 1.8, line, np.array([0, 6]),
                              np.arange(6), np.zeros((1, 2)))
    assert st.tolist() == [STATUS_SINGULAR]
    # the same in 3D: a point outside, and coplanar nodes
    cube = grid_nodes([0.0] * 3, [1.0] * 3, [3, 3, 3])
    pts3 = np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 1.3]])
    off3, idx3 = LMEBasis(cube, 1.8).neighbourhoods(pts3, np.full(2, 0.3))
    _, _, st, _, _ = _compare(kernel, pts3, np.full(2, 0.3), 1.8, cube, off3, idx3, np.zeros_like(pts3))
    assert st.tolist() == [STATUS_OK, STATUS_NOT_CONVERGED]
    plane = cube[cube[:, 2] == 0.0]
    _, _, st, _, _ = _compare(kernel, np.array([[0.5, 0.5, 0.0]]), np.array([0.3]), 1.8, plane,
                              np.array([0, len(plane)]), np.arange(len(plane)), np.zeros((1, 3)))
    assert st.tolist() == [STATUS_SINGULAR]


@pytest.mark.parametrize("gamma", [8.0, 9.0, 9.5])
def test_skinny_triangles_at_high_gamma(kernel, gamma):
    # Perturbed 12:1 cells: Delaunay slivers whose h = sqrt(area) puts the vertices many
    # h away, at the locality of a nearly linear interpolant. lmesim must converge at every
    # material point (the barycentric restart of LMEBasis.evaluate included) and keep the
    # consistency conditions; the lean kernel must agree with the reference.
    nodes = grid_nodes([0.0, 0.0], [1.0, 0.05], [30, 3], 0.35, 11)
    disc = Discretization.build(nodes, points_per_simplex=3)
    mp = disc.points
    required = disc.simplices[mp.simplex]
    basis = LMEBasis(nodes, gamma)
    offsets, indices = basis.neighbourhoods(mp.x, mp.h, required)
    _compare(kernel, mp.x, mp.h, gamma, nodes, offsets, indices, np.zeros_like(mp.x))
    sf = basis.evaluate(mp.x, mp.h, required=required)
    n = len(nodes)
    assert np.abs(sf.interpolate(np.ones(n)) - 1.0).max() < 1e-12
    assert (np.abs(sf.interpolate(nodes) - mp.x) / mp.h[:, None]).max() < 1e-11
    assert np.abs(sf.gradient(nodes) - np.eye(2)).max() < 1e-8


@pytest.mark.parametrize("dim", [2, 3])
def test_points_near_the_hull_converge(kernel, dim):
    # Points 1e-6 h inside a face of the hull: the multiplier is large (the far nodes'
    # weights underflow); the Newton iteration must still converge, in both kernels.
    nodes = grid_nodes([0.0] * dim, [1.0] * dim, [6] * dim, 0.0)
    rng = np.random.default_rng(4)
    points = rng.uniform(0.2, 0.8, (40, dim))
    points[:, -1] = 1e-6 / 6
    h = np.full(40, 1.0 / 6)
    basis = LMEBasis(nodes, 1.8, max_iter=200)
    off, idx = basis.neighbourhoods(points, h)
    _, _, st, _, _ = _compare(kernel, points, h, 1.8, nodes, off, idx, np.zeros_like(points), max_iter=200)
    assert np.all(st == STATUS_OK)
    sf = basis.evaluate(points, h, neighbours=(off, idx))
    assert np.abs(sf.interpolate(nodes) - points).max() < 1e-12


def test_outside_hull_message_unchanged():
    nodes = grid_nodes([0.0] * 3, [1.0] * 3, [3, 3, 3])
    with pytest.raises(BasisError, match=r"point 1 at \[0.5, 0.5, 1.3\] m lies outside the convex hull"):
        LMEBasis(nodes, 1.8).evaluate(np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 1.3]]), 0.3)
    with pytest.raises(BasisError, match=r"point 0 at \[1.5\] m lies outside"):  # a radius reaching 2 nodes
        LMEBasis(grid_nodes([0.0], [1.0], [5]), 1.8, support_tol=1e-10).evaluate(np.array([[1.5]]), 0.2)
