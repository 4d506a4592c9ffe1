"""The boundary basis of a region (issue 15 item 1) against closed forms.

* Nodal equivalent surfaces S_a on a regular axisymmetric face equal the thesis's eqs
  (5.7)-(5.8) times 2 pi (they are per radian): ``2 pi r_a h`` for a node inside the face,
  and they sum to the face's area pi R^2 (the corner nodes take the rest).
* Surface gradients reproduce linear fields along the face: ``sum_a G_a X_a`` is the
  projector on the face's tangent (patch test on the boundary), and ``sum_a G_a = 0``.
* The current geometry: a rigid rotation turns the normal and keeps the stretch 1; a
  uniform radial stretch by lambda of a z face gives the area ratio lambda^2 (r / R times
  the in-plane stretch); an axial stretch of the outer surface gives lambda.
* The host material point lies in the simplex that owns the boundary point's facet.
"""

from __future__ import annotations

import numpy as np
import pytest

from lmesim.basis.body import BodyBasis
from lmesim.basis.boundary import BoundaryBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rz_section_nodes
from lmesim.geometry.regions import boundary_point_mask

R, L = 0.0032, 0.0324
NR, NZ = 5, 50


@pytest.fixture(scope="module")
def body():
    disc = Discretization.build(rz_section_nodes(0.0, R, 0.0, L, [NR, NZ], 0.0, 0), kind="axisymmetric",
                                points_per_simplex=1)
    return disc, BodyBasis.build(disc, 1.8)


def _region(body, name):
    disc, bb = body
    return BoundaryBasis.build(disc, bb.boundary, boundary_point_mask(disc, name))


def test_nodal_surfaces_are_the_thesis_equivalent_surfaces(body):
    disc, _ = body
    b = _region(body, "z_min")
    S = b.nodal_surface()
    h = R / NR
    face = np.flatnonzero(np.abs(disc.nodes[:, 1]) < 1e-12)
    r = disc.nodes[face, 0]
    inner = (r > 1.5 * h) & (r < R - 1.5 * h)  # nodes whose both neighbours are face nodes away from the ends
    # eqs 5.7-5.8 x 2 pi; the LME tails beyond the neighbours move them by ppm (2e-6 measured)
    np.testing.assert_allclose(S[face[inner]], 2 * np.pi * r[inner] * h, rtol=1e-5)
    assert S.sum() == pytest.approx(np.pi * R**2, rel=1e-12)
    assert np.all(S[np.setdiff1d(np.arange(disc.n_nodes), face)] == 0.0)  # only the face's nodes carry weight
    side = _region(body, "r_max").nodal_surface()
    assert side.sum() == pytest.approx(2 * np.pi * R * L, rel=1e-12)


def test_surface_gradients_reproduce_linear_fields_along_the_face(body):
    disc, _ = body
    b = _region(body, "r_max")
    rows = b.sf.row_of_entry()
    G = b.sf.grads  # (nnz, 2)
    X = disc.nodes[b.sf.indices]  # (nnz, 2)
    sum_g = np.zeros((b.size, 2))
    np.add.at(sum_g, rows, G)
    np.testing.assert_allclose(sum_g, 0.0, atol=1e-9 / (R / NR))
    proj = np.zeros((b.size, 2, 2))
    np.add.at(proj, rows, X[:, :, None] * G[:, None, :])  # sum_a X_a (x) G_a
    t = b.tangents0[:, 0]
    np.testing.assert_allclose(proj, t[:, :, None] * t[:, None, :], atol=1e-8)
    assert np.allclose(np.abs(t[:, 1]), 1.0)  # the outer surface's tangent is axial


def test_current_normal_and_area_stretch(body):
    disc, _ = body
    X = disc.nodes
    face = _region(body, "z_min")
    np.testing.assert_allclose(face.normal0, [[0.0, -1.0]] * face.size)
    c = face.current(np.zeros_like(X))
    np.testing.assert_allclose(c["stretch"], 1.0)
    lam = 1.2  # uniform radial stretch: da / dA = lam (in plane) * lam (r / R)
    c = face.current(np.column_stack([(lam - 1) * X[:, 0], np.zeros(len(X))]))
    np.testing.assert_allclose(c["stretch"], lam**2, rtol=1e-9)
    np.testing.assert_allclose(c["x"][:, 0], lam * face.x0[:, 0], rtol=1e-9)
    side = _region(body, "r_max")
    c = side.current(np.column_stack([np.zeros(len(X)), (lam - 1) * X[:, 1]]))  # axial stretch
    np.testing.assert_allclose(c["stretch"], lam, rtol=1e-9)
    th = 0.3  # a rigid rotation in the (r, z) plane: the normal turns with it, no stretch
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    c = side.current(X @ rot.T - X)
    np.testing.assert_allclose(c["normal"], side.normal0 @ rot.T, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(c["tangents"][:, 0], axis=1), 1.0, atol=1e-9)


def test_host_point_lies_in_the_facets_simplex(body):
    disc, _ = body
    b = _region(body, "all")
    bnd = disc.boundary
    assert np.array_equal(disc.points.simplex[b.host], bnd.simplex[bnd.qfacet[b.points]])
    assert np.all(b.weight > 0) or np.any(b.x0[:, 0] == 0)
