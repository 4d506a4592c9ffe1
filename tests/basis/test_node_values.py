"""The nodal-value operator ``BodyBasis.node_shape_functions`` on irregular node sets."""

import numpy as np
import pytest

from lmesim.basis.body import BodyBasis
from lmesim.basis.lme import BasisError, ShapeFunctions
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import grid_nodes, rectangle_nodes


def _old_node_operator(bb: BodyBasis) -> ShapeFunctions:
    """The first nodal operator (app/runner.py): each node nudged 1e-9 toward the centroid
    of an arbitrary adjacent simplex, with that simplex's h."""
    disc = bb.disc
    host = np.full(disc.n_nodes, -1, dtype=np.int64)
    for v in range(disc.dim + 1):
        host[disc.simplices[:, v]] = np.arange(len(disc.simplices))
    verts = disc.simplices[host]
    centroid = disc.nodes[verts].mean(axis=1)
    inside = disc.nodes + 1e-9 * (centroid - disc.nodes)
    return bb.basis.evaluate(inside, disc.simplex_h[host], required=verts)


def _random_set(dim: int, seed: int, count: int) -> np.ndarray:
    """Uniform random nodes in the unit square / cube plus its corners."""
    rng = np.random.default_rng(seed)
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * dim, indexing="ij")).reshape(dim, -1).T
    return np.vstack([rng.random((count, dim)), corners])


def _check(bb: BodyBasis) -> ShapeFunctions:
    """Partition of unity, linear reproduction and exact linear interpolation at the nodes."""
    sf = bb.node_shape_functions()
    nodes = bb.disc.nodes
    n, d = nodes.shape
    assert sf.n_points == n and sf.n_nodes == n
    assert np.all(sf.values >= 0.0)
    assert np.abs(sf.interpolate(np.ones(n)) - 1.0).max() < 1e-13
    size = np.ptp(nodes, axis=0).max()
    assert np.abs(sf.interpolate(nodes) - nodes).max() < 1e-11 * size
    # a linear field's coefficients are its nodal values, and the operator gives them back
    u = 300.0 + nodes @ np.array([2.0, -5.0, 7.0][:d])  # K
    assert np.abs(sf.interpolate(u) - u).max() < 1e-10 * np.abs(u).max()
    return sf


def test_perturbed_two_to_one_patch_fails_with_the_old_operator_and_not_with_the_new():
    disc = Discretization.build(rectangle_nodes([0.0, 0.0], [2.0, 1.0], [16, 8], 0.3, 2))
    bb = BodyBasis.build(disc, 9.44, correction=False)  # the material points solve fine
    with pytest.raises(BasisError, match="did not converge"):
        _old_node_operator(bb)
    sf = _check(bb)
    # the 4 corners are vertices of the hull: Kronecker delta there, and only there
    single = np.flatnonzero(np.diff(sf.offsets) == 1)
    corners = np.flatnonzero(np.all((np.abs(disc.nodes) < 1e-12) | (np.abs(disc.nodes - [2.0, 1.0]) < 1e-12),
                                    axis=1))
    np.testing.assert_array_equal(single, corners)
    np.testing.assert_array_equal(sf.indices[sf.offsets[single]], single)


# Uniform random sets have slivers; seeds for which the material-point basis itself
# solves (on seeds 0, 2, 5 of the 2D sets it does not: that is not the nodal operator's).
@pytest.mark.parametrize("gamma", [1.8, 9.44])
@pytest.mark.parametrize("seed", [1, 4, 6])
def test_random_2d_delaunay_sets(seed, gamma):
    bb = BodyBasis.build(Discretization.build(_random_set(2, seed, 200)), gamma, correction=False)
    with pytest.raises(BasisError, match="did not converge"):
        _old_node_operator(bb)
    _check(bb)


@pytest.mark.parametrize("gamma", [1.8, 4.0])
@pytest.mark.parametrize("seed", [0, 1, 3, 4, 6])
def test_random_3d_tetrahedral_sets(seed, gamma):
    disc = Discretization.build(_random_set(3, seed, 150), points_per_simplex=4)
    bb = BodyBasis.build(disc, gamma, correction=False)
    with pytest.raises(BasisError, match="did not converge"):
        _old_node_operator(bb)
    _check(bb)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_perturbed_grids_boundary_nodes_use_the_face_basis(dim):
    nodes = grid_nodes([0.0] * dim, [2.0, 1.0, 1.0][:dim], [8, 4, 3][:dim], 0.3, 1)
    disc = Discretization.build(nodes, points_per_simplex=dim + 1)
    bb = BodyBasis.build(disc, 1.8, correction=False)
    sf = _check(bb)
    # a node on a face of the hull only weights nodes on that face (weak Kronecker delta)
    on_face = np.abs(disc.nodes[:, 0] - 2.0) < 1e-12
    rows = np.repeat(np.arange(sf.n_points), sf.neighbour_counts())
    face_rows = on_face[rows]
    assert np.all(on_face[sf.indices[face_rows]])
    assert np.all(sf.grads[face_rows] == 0.0)
