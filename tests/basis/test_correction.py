"""Gradient correction and the patch test of section 4.1 (Table 4.1)."""

import numpy as np
import pytest

from lmesim.basis.body import BodyBasis
from lmesim.basis.correction import integration_defect
from lmesim.cases.patch_test import patch_node_set, patch_test_error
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
