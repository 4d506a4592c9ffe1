"""LME basis properties: partition of unity, linear reproduction, gradient consistency."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lmesim.basis.lme import BasisError, LMEBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import grid_nodes

DIVISIONS = {1: [12], 2: [10, 8], 3: [4, 4, 4]}
POINTS = {1: 3, 2: 3, 3: 4}


def _basis_at_points(dim, perturbation, gamma, seed=1):
    nodes = grid_nodes([0.0] * dim, [1.0, 0.7, 0.5][:dim], DIVISIONS[dim], perturbation, seed)
    disc = Discretization.build(nodes, points_per_simplex=POINTS[dim])
    mp = disc.points
    sf = LMEBasis(nodes, gamma).evaluate(mp.x, mp.h, required=disc.simplices[mp.simplex])
    return nodes, mp, sf


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("perturbation", [0.0, 0.3])
@pytest.mark.parametrize("gamma", [0.8, 1.8, 9.44])
def test_consistency(dim, perturbation, gamma):
    nodes, mp, sf = _basis_at_points(dim, perturbation, gamma)
    h = mp.h[:, None]
    n = nodes.shape[0]
    assert np.abs(sf.interpolate(np.ones(n)) - 1.0).max() < 1e-12
    assert (np.abs(sf.interpolate(nodes) - mp.x) / h).max() < 1e-12
    grad_one = sf.gradient(np.ones(n)) * h  # (m, d), dimensionless
    assert np.abs(grad_one).max() < 1e-10
    grad_x = sf.gradient(nodes)  # (m, d, d): sum_a x_a (x) grad p_a
    assert np.abs(grad_x - np.eye(dim)).max() < 1e-10
    assert np.all(sf.values >= 0.0)


def test_gradient_matches_finite_difference():
    nodes = grid_nodes([0.0, 0.0], [1.0, 1.0], [6, 6], 0.25, 4)
    basis = LMEBasis(nodes, 2.5)
    x = np.array([[0.43, 0.57]])
    h = 1.0 / 6.0
    offsets, idx = basis.neighbourhoods(x, np.array([h]))
    sf = basis.evaluate(x, h, neighbours=(offsets, idx))
    eps = 1e-6
    for k in range(2):
        dx = np.zeros(2)
        dx[k] = eps
        plus = basis.evaluate(x + dx, h, neighbours=(offsets, idx)).values
        minus = basis.evaluate(x - dx, h, neighbours=(offsets, idx)).values
        fd = (plus - minus) / (2 * eps)
        assert np.abs(fd - sf.grads[:, k]).max() < 1e-6 * np.abs(sf.grads).max()


@settings(max_examples=30, deadline=None)
@given(
    x=st.floats(0.05, 0.95), y=st.floats(0.05, 0.95), gamma=st.floats(0.5, 10.0),
    seed=st.integers(0, 1000),
)
def test_reproduction_at_random_points(x, y, gamma, seed):
    nodes = grid_nodes([0.0, 0.0], [1.0, 1.0], [5, 5], 0.3, seed)
    basis = LMEBasis(nodes, gamma)
    point = np.array([[x, y]])
    sf = basis.evaluate(point, 0.2, required=np.arange(len(nodes))[None, :])
    assert abs(sf.values.sum() - 1.0) < 1e-12
    assert np.abs(sf.interpolate(nodes) - point).max() < 1e-12
    assert np.abs(sf.gradient(nodes)[0] - np.eye(2)).max() < 1e-10


def test_warm_start_reuses_multiplier():
    nodes, mp, sf = _basis_at_points(2, 0.2, 4.0)
    basis = LMEBasis(nodes, 4.0)
    again = basis.evaluate(mp.x, mp.h, lam0=sf.lam, neighbours=(sf.offsets, sf.indices))
    assert again.iterations.max() <= 1
    assert np.allclose(again.values, sf.values, atol=1e-13)


def test_point_outside_hull_is_named():
    nodes = grid_nodes([0.0, 0.0], [1.0, 1.0], [4, 4])
    with pytest.raises(BasisError, match=r"point 1 at \[1.2, 0.5\].*outside the convex hull"):
        LMEBasis(nodes, 1.8).evaluate(np.array([[0.5, 0.5], [1.2, 0.5]]), 0.25)


def test_degenerate_neighbourhood_is_reported():
    nodes = np.column_stack([np.linspace(0, 1, 6), np.zeros(6)])  # collinear in 2D
    with pytest.raises(BasisError, match="point 0"):
        LMEBasis(nodes, 1.8).evaluate(np.array([[0.5, 0.0]]), 0.2)


def test_too_few_neighbours_is_reported():
    nodes = grid_nodes([0.0, 0.0], [1.0, 1.0], [4, 4])
    with pytest.raises(BasisError, match="fewer than d\\+1"):
        LMEBasis(nodes, 50.0, support_tol=0.5).evaluate(np.array([[0.1, 0.1]]), 0.01)


def test_bad_gamma():
    with pytest.raises(BasisError, match="gamma must be > 0"):
        LMEBasis(np.zeros((3, 2)), 0.0)


def test_support_radius_truncation_controls_neighbours():
    nodes, mp, _ = _basis_at_points(2, 0.0, 1.8)
    reference = LMEBasis(nodes, 1.8, support_tol=1e-15).evaluate(mp.x, mp.h).matrix().toarray()
    errors = {}
    for tol in (1e-6, 1e-8):
        sf = LMEBasis(nodes, 1.8, support_tol=tol).evaluate(mp.x, mp.h)
        errors[tol] = np.abs(sf.matrix().toarray() - reference).max()
        assert sf.neighbour_counts().mean() < 60
    # The truncation perturbs the values by a small multiple of TOL, and shrinks with it.
    assert errors[1e-6] < 100 * 1e-6
    assert errors[1e-8] < 100 * 1e-8
    assert errors[1e-8] < 0.05 * errors[1e-6]


def test_sliver_simplex_converges_from_barycentric_guess():
    # A sliver tetrahedron: h = cbrt(volume) is tiny, its vertices lie 10+ h away and
    # plain Newton from lam = 0 stalls on underflowed weights.
    verts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, 0.004]])
    others = np.array([[2.0, 2.0, 2.0], [-1.0, 2.0, -1.0], [2.0, -1.0, 1.0]])
    nodes = np.vstack([verts, others])
    volume = abs(np.linalg.det(verts[1:] - verts[0])) / 6.0
    x = np.array([[0.3, 0.3, 0.001]])
    basis = LMEBasis(nodes, 1.8, max_iter=30)
    sf = basis.evaluate(x, volume ** (1 / 3), required=np.arange(4)[None, :])
    assert abs(sf.values.sum() - 1.0) < 1e-12
    assert np.abs(sf.interpolate(nodes) - x).max() < 1e-12
    assert np.abs(sf.gradient(nodes)[0] - np.eye(3)).max() < 1e-8


def test_default_truncation_is_1e6_with_a_radius_floor():
    from lmesim.basis.lme import FLOOR_FROM_GAMMA, MIN_DEFAULT_SUPPORT_RADIUS, default_support_tol
    from lmesim.basis.neighbours import support_radius

    assert default_support_tol(1.8) == 1e-6 and default_support_tol(0.8) == 1e-6
    assert FLOOR_FROM_GAMMA == pytest.approx(np.log(1e6) / 1.8**2, rel=1e-12)  # 4.26
    # formula typed from the docstring: TOL = exp(-gamma 1.8^2) once that is below 1e-6
    assert default_support_tol(8.02) == pytest.approx(np.exp(-8.02 * 1.8**2), rel=1e-12)
    for gamma in (0.5, 1.8, 4.0, 4.3, 4.8, 6.0, 9.44, 50.0):
        radius = support_radius(1.0, gamma, default_support_tol(gamma))
        assert radius >= MIN_DEFAULT_SUPPORT_RADIUS * (1 - 1e-12)
        assert radius == pytest.approx(max(np.sqrt(-np.log(1e-6) / gamma), 1.8), rel=1e-12)
    assert default_support_tol(1e4) > 0.0  # no underflow to an invalid TOL at huge gamma
    nodes = np.random.default_rng(0).random((20, 2))
    assert LMEBasis(nodes, 9.44).support_tol == default_support_tol(9.44)
    assert LMEBasis(nodes, 300.0).support_tol > 0.0
    assert LMEBasis(nodes, 9.44, support_tol=1e-3).support_tol == 1e-3  # a given TOL is kept
