"""Gradient correction and the patch test of section 4.1 (Table 4.1)."""

import numpy as np
import pytest

from lmesim.app.patch_test import patch_node_set, patch_test_error
from lmesim.basis.body import BodyBasis
from lmesim.basis.correction import integration_defect
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes


@pytest.mark.parametrize("kind,origin", [("planar", [0.0, 0.0]), ("axisymmetric", [0.2, 0.0])])
def test_correction_restores_divergence_identity(kind, origin):
    nodes = rectangle_nodes(origin, [1.0, 1.0], [7, 7], 0.3, 2)
    disc = Discretization.build(nodes, kind=kind, points_per_simplex=3)
    bnd = disc.boundary
    radius = disc.points.x[:, 0] if kind == "axisymmetric" else None
    args = (disc.points.weight, None, bnd.qweight, bnd.normals[bnd.qfacet], radius)
    plain = BodyBasis.build(disc, 1.8, correction=False)
    corrected = BodyBasis.build(disc, 1.8, correction=True)

    def defect(bb):
        return np.abs(integration_defect(bb.sf, bb.test_grads, args[0], bb.boundary,
                                         *args[2:])).max()

    assert defect(plain) > 1e-3  # the quadrature alone is not consistent
    assert defect(corrected) < 1e-13


@pytest.mark.parametrize("irregular", [False, True])
@pytest.mark.parametrize("gamma", [0.8, 1.8, 8.02, 9.44])
@pytest.mark.parametrize("points", [1, 3])
def test_patch_test_with_correction(irregular, gamma, points):
    err = patch_test_error(patch_node_set(irregular), gamma, points, correction=True)
    assert err < 1e-10


def test_patch_test_without_correction_fails_on_irregular_set():
    # Table 4.1 reports 1.5e-3 to 7.5e-2 on its irregular set: the defect is real.
    err = patch_test_error(patch_node_set(True), 8.02, 3, correction=False)
    assert 1e-4 < err < 1e-1


@pytest.mark.parametrize("irregular", [False, True])
@pytest.mark.parametrize("gamma", [0.8, 1.8, 6.0, 8.02, 9.44])
@pytest.mark.parametrize("points", [1, 3])
def test_symmetric_correction_passes_the_patch_test(irregular, gamma, points):
    # at the default truncation: from gamma 6 its radius floor matters (1.5 h instead of 1.8 h misses
    # round-off at gamma 6 and 8.02: 5e-10, 1.2e-9)
    assert patch_test_error(patch_node_set(irregular), gamma, points, "symmetric") < 1e-10


@pytest.mark.parametrize("gamma", [4.3, 4.8, 5.0])
def test_symmetric_correction_passes_the_patch_test_where_the_radius_floor_starts(gamma):
    # the irregular set (5 divisions, seed 3) that a 1.7 h floor failed at gamma 4.8-5 (1.8e-9, 1.1e-9:
    # review of 67611ee); at 1.8 h it is at round-off
    nodes = patch_node_set(True, divisions=5, seed=3)
    assert patch_test_error(nodes, gamma, 1, "symmetric") < 1e-10


def test_symmetric_gradients_are_linearly_consistent_and_divergence_consistent():
    from lmesim.assembly.pattern import SparsityPattern
    from lmesim.physics.elasticity import stiffness_matrix

    disc = Discretization.build(rectangle_nodes([0, 0], [1.0, 0.6], [7, 5], 0.3, 4), points_per_simplex=3)
    bb = BodyBasis.build(disc, 1.8, correction="symmetric")
    sf = bb.sf
    np.testing.assert_array_equal(bb.test_grads, sf.grads)  # Bubnov-Galerkin
    rows = sf.row_of_entry()
    total = np.zeros((sf.n_points, 2))
    moment = np.zeros((sf.n_points, 2, 2))
    np.add.at(total, rows, sf.grads)
    np.add.at(moment, rows, disc.nodes[sf.indices][:, :, None] * sf.grads[:, None, :])
    assert np.abs(total).max() < 1e-12
    assert np.abs(moment - np.eye(2)).max() < 1e-12
    bnd = disc.boundary
    defect = integration_defect(sf, sf.grads, disc.points.weight, bb.boundary, bnd.qweight, bnd.normals[bnd.qfacet])
    plain = BodyBasis.build(disc, 1.8, correction=False)
    before = integration_defect(plain.sf, plain.sf.grads, disc.points.weight, plain.boundary, bnd.qweight,
                                bnd.normals[bnd.qfacet])
    assert np.abs(defect).max() < 1e-12 * np.abs(before).max() + 1e-15
    k = stiffness_matrix(bb, SparsityPattern(sf, 2), 1.0, 0.3)
    assert abs(k - k.T).max() < 1e-13 * abs(k).max()


def test_symmetric_correction_keeps_second_order_convergence():
    from tests.solvers.test_elastic import _cantilever_error, _lame, _rate

    sizes = np.array([4, 8, 16])
    cantilever = [_cantilever_error(n, correction="symmetric") for n in sizes]
    lame = [_lame(n, correction="symmetric")[0] for n in sizes]
    assert 1.8 < _rate(2.0 / sizes, cantilever) < 2.3
    assert 1.8 < _rate(0.1 / sizes, lame) < 2.3 and lame[-1] < 1e-4
