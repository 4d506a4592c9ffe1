"""Boundary facets, outward normals, face groups and boundary quadrature.

Checks use the known faces of rectangles, boxes and an L-shape, and two identities
exact for any closed polyhedral boundary:

    sum_g w_g n_g = 0                  (int_dB n dS = 0)
    sum_g w_g n_g x_g^T = V I          (int_dB n x^T dS = int_B grad x dV)
"""

from __future__ import annotations

import numpy as np
import pytest

from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import grid_nodes, rectangle_nodes, rz_section_nodes, segment_nodes

X0, Y0, LX, LY = 0.1, 0.2, 0.3, 0.7
X1, Y1 = X0 + LX, Y0 + LY
BOX_LO = np.array([0.1, 0.2, 0.3])
BOX_SIZE = np.array([1.0, 0.7, 0.4])
BOX_HI = BOX_LO + BOX_SIZE
RI, RO, Z0, LEN = 0.02, 0.05, -0.1, 0.3


def rect(perturbation=0.0, seed=0, **kw):
    nodes = rectangle_nodes([X0, Y0], [LX, LY], [5, 7], perturbation=perturbation, seed=seed)
    return Discretization.build(nodes, **kw)


def box(perturbation=0.0, seed=0, divisions=(4, 3, 2), **kw):
    kw.setdefault("points_per_simplex", 4)
    return Discretization.build(grid_nodes(BOX_LO, BOX_SIZE, list(divisions), perturbation, seed), **kw)


def expected_rect_normal(mid):
    """Outward normal of the rectangle side that a facet midpoint lies on."""
    tol = 1e-12
    out = np.zeros_like(mid)
    out[np.abs(mid[:, 0] - X0) < tol] = [-1, 0]
    out[np.abs(mid[:, 0] - X1) < tol] = [1, 0]
    out[np.abs(mid[:, 1] - Y0) < tol] = [0, -1]
    out[np.abs(mid[:, 1] - Y1) < tol] = [0, 1]
    return out


@pytest.mark.parametrize("perturbation,seed", [(0.0, 0), (0.3, 1), (0.45, 7)])
def test_rectangle_normals_are_the_sides(perturbation, seed):
    disc = rect(perturbation, seed)
    bnd = disc.boundary
    mid = disc.nodes[bnd.facets].mean(axis=1)
    expected = expected_rect_normal(mid)
    assert np.all(np.linalg.norm(expected, axis=1) == 1), "a boundary facet is not on the rectangle's sides"
    np.testing.assert_allclose(bnd.normals, expected, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(bnd.normals, axis=1), 1.0, rtol=1e-14)
    # 2 * (5 + 7) edges of the grid lie on the sides
    assert len(bnd.facets) == 24
    # facet ordering follows the outward normal: tangent (t) with n = (t_y, -t_x)
    t = disc.nodes[bnd.facets[:, 1]] - disc.nodes[bnd.facets[:, 0]]
    np.testing.assert_allclose(np.column_stack([t[:, 1], -t[:, 0]]) / bnd.measures[:, None], bnd.normals, atol=1e-14)


@pytest.mark.parametrize("perturbation,seed", [(0.0, 0), (0.3, 2)])
def test_rectangle_perimeter_and_side_lengths(perturbation, seed):
    bnd = rect(perturbation, seed).boundary
    assert bnd.measures.sum() == pytest.approx(2 * (LX + LY), rel=1e-13)
    assert bnd.qweight.sum() == pytest.approx(2 * (LX + LY), rel=1e-13)
    for n, length in [((-1, 0), LY), ((1, 0), LY), ((0, -1), LX), ((0, 1), LX)]:
        on = np.all(np.isclose(bnd.normals, n), axis=1)
        assert bnd.measures[on].sum() == pytest.approx(length, rel=1e-13)


@pytest.mark.parametrize("perturbation,seed", [(0.0, 0), (0.3, 4)])
def test_rectangle_four_flat_faces(perturbation, seed):
    bnd = rect(perturbation, seed).boundary
    assert len(np.unique(bnd.face_id)) == 4
    for f in np.unique(bnd.face_id):
        on = bnd.face_id == f
        assert np.ptp(bnd.normals[on], axis=0).max() == 0.0  # one normal per face
    sizes = sorted(np.bincount(bnd.face_id).tolist())
    assert sizes == [5, 5, 7, 7]


@pytest.mark.parametrize("npts", [1, 2, 3, 4])
def test_boundary_quadrature_linear_exact(npts):
    # int over the perimeter of f = 2 + 3x - 5y:
    #   bottom/top (y = Y0/Y1): 2 LX + 3 (X1^2 - X0^2)/2 - 5 y LX
    #   left/right (x = X0/X1): 2 LY + 3 x LY - 5 (Y1^2 - Y0^2)/2
    bnd = rect(0.3, 3, boundary_points=npts).boundary
    f = 2 + 3 * bnd.qx[:, 0] - 5 * bnd.qx[:, 1]
    exact = sum(2 * LX + 1.5 * (X1**2 - X0**2) - 5 * y * LX for y in (Y0, Y1)) + sum(
        2 * LY + 3 * x * LY - 2.5 * (Y1**2 - Y0**2) for x in (X0, X1)
    )
    assert bnd.qweight @ f == pytest.approx(exact, rel=1e-13)


def test_boundary_quadrature_cubic_exact_with_two_points():
    # int over the perimeter of x^3: 2 (X1^4 - X0^4)/4 + LY (X0^3 + X1^3)
    bnd = rect(0.2, 3, boundary_points=2).boundary
    exact = (X1**4 - X0**4) / 2 + LY * (X0**3 + X1**3)
    assert bnd.qweight @ bnd.qx[:, 0] ** 3 == pytest.approx(exact, rel=1e-13)


def test_boundary_points_lie_on_their_facets():
    disc = rect(0.3, 5)
    bnd = disc.boundary
    a = disc.nodes[bnd.facets[bnd.qfacet, 0]]
    b = disc.nodes[bnd.facets[bnd.qfacet, 1]]
    # collinear with the facet and strictly between its ends
    cross = (b - a)[:, 0] * (bnd.qx - a)[:, 1] - (b - a)[:, 1] * (bnd.qx - a)[:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-15)
    s = np.einsum("gi,gi->g", bnd.qx - a, b - a) / np.einsum("gi,gi->g", b - a, b - a)
    assert np.all((s > 0) & (s < 1))
    np.testing.assert_allclose(np.bincount(bnd.qfacet, bnd.qweight), bnd.measures, rtol=1e-14)


@pytest.mark.parametrize("perturbation,seed", [(0.0, 0), (0.3, 6)])
def test_rectangle_divergence_identities(perturbation, seed):
    bnd = rect(perturbation, seed).boundary
    np.testing.assert_allclose(bnd.qweight @ bnd.normals[bnd.qfacet], 0.0, atol=1e-15)
    wn = bnd.qweight[:, None] * bnd.normals[bnd.qfacet]
    np.testing.assert_allclose(wn.T @ bnd.qx, LX * LY * np.eye(2), atol=1e-14)


def l_shape():
    """[0, 2]^2 without the quadrant [1, 2] x [1, 2], as 2 triangles per 0.5 m cell."""
    h = 0.5
    cells = [(i, j) for i in range(4) for j in range(4) if not (i >= 2 and j >= 2)]
    tris = []
    for i, j in cells:
        a, b, c, d = (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)
        tris += [(a, b, c), (a, c, d)]
    keys = sorted({v for t in tris for v in t})
    index = {k: n for n, k in enumerate(keys)}
    nodes = h * np.array(keys, dtype=float)
    return Discretization.build(nodes, np.array([[index[v] for v in t] for t in tris]), points_per_simplex=3)


def test_l_shape_non_convex_boundary():
    disc = l_shape()
    bnd = disc.boundary
    assert disc.points.weight.sum() == pytest.approx(3.0)
    assert bnd.measures.sum() == pytest.approx(8.0)
    assert len(np.unique(bnd.face_id)) == 6
    mid = disc.nodes[bnd.facets].mean(axis=1)
    # the re-entrant sides x = 1 (y > 1) and y = 1 (x > 1) face +x and +y
    reentrant_x = np.isclose(mid[:, 0], 1.0) & (mid[:, 1] > 1)
    reentrant_y = np.isclose(mid[:, 1], 1.0) & (mid[:, 0] > 1)
    assert reentrant_x.sum() == 2 and reentrant_y.sum() == 2
    np.testing.assert_allclose(bnd.normals[reentrant_x], [[1, 0]] * 2, atol=1e-15)
    np.testing.assert_allclose(bnd.normals[reentrant_y], [[0, 1]] * 2, atol=1e-15)
    np.testing.assert_allclose(bnd.qweight @ bnd.normals[bnd.qfacet], 0.0, atol=1e-14)
    np.testing.assert_allclose((bnd.qweight[:, None] * bnd.normals[bnd.qfacet]).T @ bnd.qx, 3.0 * np.eye(2), atol=1e-13)


def expected_box_normal(centroid):
    out = np.zeros_like(centroid)
    for axis in range(3):
        out[np.abs(centroid[:, axis] - BOX_LO[axis]) < 1e-12, axis] = -1
        out[np.abs(centroid[:, axis] - BOX_HI[axis]) < 1e-12, axis] = 1
    return out


BOX_CASES = [
    (0.0, 0, (4, 3, 2)),  # regular grid: Qhull leaves zero-volume slivers in the cells
    (0.0, 0, (2, 2, 2)),
    (0.0, 0, (1, 1, 1)),
    (0.3, 1, (4, 3, 2)),
    (0.45, 3, (3, 3, 3)),
]


@pytest.mark.parametrize("perturbation,seed,divisions", BOX_CASES)
def test_box_normals_are_the_faces(perturbation, seed, divisions):
    disc = box(perturbation, seed, divisions)
    bnd = disc.boundary
    c = disc.nodes[bnd.facets].mean(axis=1)
    expected = expected_box_normal(c)
    assert np.all(np.abs(expected).sum(axis=1) == 1), "a boundary facet is not on a face of the box"
    np.testing.assert_allclose(bnd.normals, expected, atol=1e-14)


@pytest.mark.parametrize("perturbation,seed,divisions", BOX_CASES)
def test_box_surface_faces_and_divergence(perturbation, seed, divisions):
    bnd = box(perturbation, seed, divisions).boundary
    a, b, c = BOX_SIZE
    assert bnd.measures.sum() == pytest.approx(2 * (a * b + b * c + c * a), rel=1e-13)
    assert bnd.qweight.sum() == pytest.approx(2 * (a * b + b * c + c * a), rel=1e-13)
    assert len(np.unique(bnd.face_id)) == 6
    for f in np.unique(bnd.face_id):
        on = bnd.face_id == f
        axis = int(np.argmax(np.abs(bnd.normals[on][0])))
        others = [k for k in range(3) if k != axis]
        assert bnd.measures[on].sum() == pytest.approx(np.prod(BOX_SIZE[others]), rel=1e-13)
    np.testing.assert_allclose(bnd.qweight @ bnd.normals[bnd.qfacet], 0.0, atol=1e-14)
    wn = bnd.qweight[:, None] * bnd.normals[bnd.qfacet]
    np.testing.assert_allclose(wn.T @ bnd.qx, a * b * c * np.eye(3), atol=1e-13)


@pytest.mark.parametrize("perturbation,seed,divisions", BOX_CASES[:2])
def test_box_boundary_hosts_and_linear_quadrature(perturbation, seed, divisions):
    disc = box(perturbation, seed, divisions)
    bnd = disc.boundary
    # each facet is a face of its (kept) host simplex
    for facet, host in zip(bnd.facets, bnd.simplex, strict=True):
        assert set(facet) <= set(disc.simplices[host])
    # int over the surface of f = x + 2y - z, face by face (a linear f integrates to area * value at face centre)
    centre = BOX_LO + BOX_SIZE / 2
    exact = 0.0
    for axis in range(3):
        area = np.prod(np.delete(BOX_SIZE, axis))
        for value in (BOX_LO[axis], BOX_HI[axis]):
            p = centre.copy()
            p[axis] = value
            exact += area * (p[0] + 2 * p[1] - p[2])
    f = bnd.qx[:, 0] + 2 * bnd.qx[:, 1] - bnd.qx[:, 2]
    assert bnd.qweight @ f == pytest.approx(exact, rel=1e-13)


@pytest.mark.parametrize("r_inner", [0.0, RI])
@pytest.mark.parametrize("perturbation", [0.0, 0.3])
def test_axisymmetric_full_turn_surfaces(r_inner, perturbation):
    nodes = rz_section_nodes(r_inner, RO, Z0, LEN, [6, 10], perturbation=perturbation, seed=8)
    bnd = Discretization.build(nodes, kind="axisymmetric").boundary
    n, w = bnd.normals, bnd.qweight
    outer = np.isclose(n[bnd.qfacet], [1, 0]).all(axis=1)
    inner = np.isclose(n[bnd.qfacet], [-1, 0]).all(axis=1)
    ends = np.isclose(np.abs(n[bnd.qfacet, 1]), 1.0)
    assert (outer | inner | ends).all()
    assert w[outer].sum() == pytest.approx(2 * np.pi * RO * LEN, rel=1e-13)
    assert w[inner].sum() == pytest.approx(2 * np.pi * r_inner * LEN, rel=1e-13, abs=1e-18)
    # each end: an annulus pi (ro^2 - ri^2)
    for sign in (-1, 1):
        end = np.isclose(n[bnd.qfacet, 1], sign)
        assert w[end].sum() == pytest.approx(np.pi * (RO**2 - r_inner**2), rel=1e-13)
    # planar (per metre depth) measures are not weighted by 2 pi r: the perimeter of the section
    assert bnd.measures.sum() == pytest.approx(2 * (RO - r_inner + LEN), rel=1e-13)
    # full-turn divergence: int n_z dS = 0, int n_r dS = int (1/r) dV = 2 pi L (ro - ri)
    assert w @ n[bnd.qfacet, 1] == pytest.approx(0.0, abs=1e-15)
    assert w @ n[bnd.qfacet, 0] == pytest.approx(2 * np.pi * LEN * (RO - r_inner), rel=1e-13)


def test_segment_end_normals():
    disc = Discretization.build(segment_nodes(-0.5, 2.0, 5, perturbation=0.2, seed=1))
    bnd = disc.boundary
    order = np.argsort(bnd.qx[:, 0])
    np.testing.assert_allclose(bnd.qx[order, 0], [-0.5, 1.5])
    np.testing.assert_allclose(bnd.normals[order, 0], [-1.0, 1.0])
    np.testing.assert_allclose(bnd.qweight, 1.0)
    assert len(np.unique(bnd.face_id)) == 2
