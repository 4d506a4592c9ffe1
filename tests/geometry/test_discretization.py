"""Material-point measures and moments of simple bodies, against typed formulas."""

from __future__ import annotations

import numpy as np
import pytest

from lmesim.core.errors import InputError
from lmesim.geometry.discretization import Discretization, GeometryError
from lmesim.geometry.nodesets import grid_nodes, rectangle_nodes, rz_section_nodes, segment_nodes

# Rectangle [0.1, 0.4] x [0.2, 0.9]: area 0.21 m^2 (per metre depth), centroid (0.25, 0.55).
RECT = dict(origin=[0.1, 0.2], size=[0.3, 0.7], divisions=[5, 7])
RECT_AREA = 0.3 * 0.7
RECT_CENTROID = np.array([0.25, 0.55])
# Box [0.1, 1.1] x [0.2, 0.9] x [0.3, 0.7]: volume 0.28 m^3, centroid (0.6, 0.55, 0.5).
BOX = dict(origin=[0.1, 0.2, 0.3], size=[1.0, 0.7, 0.4], divisions=[4, 3, 2])
BOX_VOLUME = 1.0 * 0.7 * 0.4
BOX_CENTROID = np.array([0.6, 0.55, 0.5])
# Hollow cylinder wall r in [0.02, 0.05], z in [-0.1, 0.2].
RI, RO, Z0, LEN = 0.02, 0.05, -0.1, 0.3


@pytest.mark.parametrize("perturbation", [0.0, 0.3])
@pytest.mark.parametrize("npts", [1, 3, 4, 6])
def test_rectangle_area_and_centroid(npts, perturbation):
    nodes = rectangle_nodes(**RECT, perturbation=perturbation, seed=3)
    disc = Discretization.build(nodes, points_per_simplex=npts)
    w, x = disc.points.weight, disc.points.x
    assert np.all(w > 0)
    assert w.sum() == pytest.approx(RECT_AREA, rel=1e-12)
    np.testing.assert_allclose(w @ x, RECT_AREA * RECT_CENTROID, rtol=1e-12)
    assert disc.points.count == npts * len(disc.simplices)


@pytest.mark.parametrize("npts", [3, 4, 6])
def test_rectangle_second_moment(npts):
    # int x^2 dA = (b^3 - a^3)/3 * Ly; int x y dA = (b^2 - a^2)/2 (d^2 - c^2)/2
    disc = Discretization.build(rectangle_nodes(**RECT, perturbation=0.2, seed=1), points_per_simplex=npts)
    w, x = disc.points.weight, disc.points.x
    assert np.sum(w * x[:, 0] ** 2) == pytest.approx((0.4**3 - 0.1**3) / 3 * 0.7, rel=1e-12)
    assert np.sum(w * x[:, 0] * x[:, 1]) == pytest.approx((0.4**2 - 0.1**2) / 2 * (0.9**2 - 0.2**2) / 2, rel=1e-12)


def test_centroid_rule_misses_second_moment():
    # the 1-point rule is degree 1 only: int x^2 is not exact (guards the test above)
    disc = Discretization.build(rectangle_nodes(**RECT), points_per_simplex=1)
    w, x = disc.points.weight, disc.points.x
    assert abs(np.sum(w * x[:, 0] ** 2) - (0.4**3 - 0.1**3) / 3 * 0.7) > 1e-7


@pytest.mark.parametrize("perturbation", [0.0, 0.3])
@pytest.mark.parametrize("npts", [1, 4])
def test_box_volume_and_centroid(npts, perturbation):
    disc = Discretization.build(grid_nodes(**BOX, perturbation=perturbation, seed=5), points_per_simplex=npts)
    w, x = disc.points.weight, disc.points.x
    assert np.all(w > 0)
    assert w.sum() == pytest.approx(BOX_VOLUME, rel=1e-12)
    np.testing.assert_allclose(w @ x, BOX_VOLUME * BOX_CENTROID, rtol=1e-12)


def test_box_second_moment():
    disc = Discretization.build(grid_nodes(**BOX, perturbation=0.25, seed=2), points_per_simplex=4)
    w, x = disc.points.weight, disc.points.x
    # int z^2 dV = Lx Ly (0.7^3 - 0.3^3) / 3
    assert np.sum(w * x[:, 2] ** 2) == pytest.approx(1.0 * 0.7 * (0.7**3 - 0.3**3) / 3, rel=1e-12)


@pytest.mark.parametrize("r_inner", [0.0, RI])
@pytest.mark.parametrize("perturbation", [0.0, 0.3])
@pytest.mark.parametrize("npts", [1, 3, 6])
def test_axisymmetric_full_turn_volume(npts, perturbation, r_inner):
    nodes = rz_section_nodes(r_inner, RO, Z0, LEN, [6, 10], perturbation=perturbation, seed=4)
    disc = Discretization.build(nodes, kind="axisymmetric", points_per_simplex=npts)
    w, x = disc.points.weight, disc.points.x
    volume = np.pi * (RO**2 - r_inner**2) * LEN
    # the weight 2 pi r dA is linear in r: the volume is exact for every rule
    assert w.sum() == pytest.approx(volume, rel=1e-12)
    if npts >= 3:
        # int z dV = V * z_c (integrand 2 pi r z: degree 2)
        assert np.sum(w * x[:, 1]) == pytest.approx(volume * (Z0 + LEN / 2), rel=1e-12)
        # int r dV = 2 pi L (ro^3 - ri^3) / 3 (integrand 2 pi r^2: degree 2)
        assert np.sum(w * x[:, 0]) == pytest.approx(2 * np.pi * LEN * (RO**3 - r_inner**3) / 3, rel=1e-12)


def test_axisymmetric_weight_is_two_pi_r_da():
    nodes = rz_section_nodes(RI, RO, Z0, LEN, [3, 4])
    planar = Discretization.build(nodes, points_per_simplex=3)
    axi = Discretization.build(nodes, kind="axisymmetric", points_per_simplex=3)
    np.testing.assert_allclose(axi.points.weight, 2 * np.pi * planar.points.x[:, 0] * planar.points.weight)


@pytest.mark.parametrize("npts", [1, 2, 3, 4])
def test_segment_length(npts):
    disc = Discretization.build(segment_nodes(-0.5, 2.0, 7, perturbation=0.3, seed=1), points_per_simplex=npts)
    assert disc.points.weight.sum() == pytest.approx(2.0, rel=1e-13)
    assert disc.points.weight @ disc.points.x[:, 0] == pytest.approx(2.0 * 0.5, rel=1e-13)


@pytest.mark.parametrize("dim", [2, 3])
def test_points_inside_host_and_h(dim):
    nodes = grid_nodes([0.0] * dim, [1.0, 0.5, 0.8][:dim], [3, 4, 2][:dim], perturbation=0.3, seed=9)
    disc = Discretization.build(nodes, points_per_simplex={2: 6, 3: 4}[dim])
    mp = disc.points
    verts = disc.nodes[disc.simplices[mp.simplex]]  # (m, d+1, d)
    edges = np.transpose(verts[:, 1:] - verts[:, :1], (0, 2, 1))
    lam = np.linalg.solve(edges, (mp.x - verts[:, 0])[..., None])[..., 0]
    lam = np.column_stack([1 - lam.sum(axis=1), lam])
    assert np.all(lam > 0)
    # h = sqrt(area) / cbrt(volume) of the host simplex; volumes sum back per simplex
    vol = np.abs(np.linalg.det(edges)) / {2: 2.0, 3: 6.0}[dim]
    np.testing.assert_allclose(mp.h, vol ** (1.0 / dim), rtol=1e-12)
    per_simplex = np.bincount(mp.simplex, mp.weight, minlength=len(disc.simplices))
    np.testing.assert_allclose(per_simplex[mp.simplex], vol, rtol=1e-12)


def test_simplices_positively_oriented():
    nodes = rectangle_nodes([0, 0], [1, 1], [2, 2])
    disc = Discretization.build(nodes, simplices=np.array([[0, 3, 1], [1, 3, 4], [3, 6, 7], [3, 7, 4],
                                                           [1, 4, 2], [2, 4, 5], [4, 7, 8], [4, 8, 5]]))
    v = disc.nodes[disc.simplices]
    e = v[:, 1:] - v[:, :1]
    assert np.all(np.linalg.det(e) > 0)
    assert disc.points.weight.sum() == pytest.approx(1.0)


def test_given_simplices_used_as_is():
    # a unit square cut into 2 triangles along the other diagonal than Delaunay might pick
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    disc = Discretization.build(nodes, simplices=np.array([[0, 1, 3], [1, 2, 3]]), points_per_simplex=1)
    np.testing.assert_allclose(np.sort(disc.points.x, axis=0), [[1 / 3, 1 / 3], [2 / 3, 2 / 3]])
    np.testing.assert_allclose(disc.points.weight, [0.5, 0.5])


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(nodes=np.zeros((4, 4))), "d in 1..3"),
        (dict(nodes=np.array([[0.0, 0.0], [1.0, 0.0]])), "at least 3 nodes"),
        (dict(nodes=np.array([[0.0, 0.0], [1.0, np.nan], [0.0, 1.0]])), "node 1"),
        (dict(nodes=np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])), "duplicate nodes 1 and 3"),
        (dict(nodes=np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])), "degenerate"),
        (dict(nodes=np.array([[-0.1, 0.0], [1.0, 0.0], [0.0, 1.0]]), kind="axisymmetric"), "node 0 has r"),
        (dict(nodes=np.array([[0.0], [1.0]]), kind="axisymmetric"), "2D"),
        (dict(nodes=np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), kind="spherical"), "unknown kind"),
        (dict(nodes=np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), simplices=[[0, 1, 5]]), "out of range"),
        (dict(nodes=np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), simplices=[[0, 1]]), "simplices must be"),
        (dict(nodes=np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), points_per_simplex=5), "5 material points"),
        (dict(nodes=np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), boundary_points=7), "boundary_points"),
    ],
)
def test_bad_input_raises_geometry_error(kwargs, match):
    with pytest.raises(GeometryError, match=match) as info:
        Discretization.build(**kwargs)
    assert isinstance(info.value, InputError)
    assert "\n" not in str(info.value)
