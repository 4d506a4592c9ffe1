"""Region selection of nodes and boundary quadrature points."""

from __future__ import annotations

import numpy as np
import pytest

from lmesim.geometry.discretization import Discretization, GeometryError
from lmesim.geometry.nodesets import grid_nodes, rectangle_nodes, rz_section_nodes
from lmesim.geometry.regions import boundary_point_mask, node_mask


def test_rectangle_sides_and_box():
    disc = Discretization.build(rectangle_nodes([0.1, 0.2], [0.3, 0.7], [3, 7], perturbation=0.3, seed=1))
    assert node_mask(disc, "all").all()
    for region, axis, value, count in [("x_min", 0, 0.1, 8), ("x_max", 0, 0.4, 8), ("y_min", 1, 0.2, 4),
                                       ("y_max", 1, 0.9, 4)]:
        mask = node_mask(disc, region)
        assert mask.sum() == count
        np.testing.assert_allclose(disc.nodes[mask, axis], value)
    mask = node_mask(disc, {"box": [[0.0, 0.0], [0.25, 0.45]]})
    inside = (disc.nodes[:, 0] <= 0.25) & (disc.nodes[:, 1] <= 0.45)
    np.testing.assert_array_equal(mask, inside)


def test_boundary_point_mask_side_length():
    disc = Discretization.build(rectangle_nodes([0.1, 0.2], [0.3, 0.7], [3, 7], perturbation=0.3, seed=1))
    w = disc.boundary.qweight
    assert w[boundary_point_mask(disc, "all")].sum() == pytest.approx(2.0)
    assert w[boundary_point_mask(disc, "x_max")].sum() == pytest.approx(0.7)
    assert w[boundary_point_mask(disc, "y_min")].sum() == pytest.approx(0.3)


def test_axisymmetric_r_and_z_names():
    disc = Discretization.build(rz_section_nodes(0.02, 0.05, 0.0, 0.3, [3, 6]), kind="axisymmetric")
    np.testing.assert_array_equal(node_mask(disc, "r_max"), node_mask(disc, "x_max"))
    np.testing.assert_array_equal(node_mask(disc, "z_min"), node_mask(disc, "y_min"))
    w = disc.boundary.qweight
    assert w[boundary_point_mask(disc, "r_max")].sum() == pytest.approx(2 * np.pi * 0.05 * 0.3)
    assert w[boundary_point_mask(disc, "z_max")].sum() == pytest.approx(np.pi * (0.05**2 - 0.02**2))


def test_box_faces_in_3d():
    disc = Discretization.build(grid_nodes([0, 0, 0], [1.0, 0.7, 0.4], [2, 2, 2]), points_per_simplex=4)
    w = disc.boundary.qweight
    assert w[boundary_point_mask(disc, "z_max")].sum() == pytest.approx(0.7)
    assert w[boundary_point_mask(disc, "x_min")].sum() == pytest.approx(0.28)


@pytest.mark.parametrize("region", ["z_min", "x_middle", "left", "r_min", {"box": [[0, 0]]}, {"lo": 1}, 3])
def test_bad_regions(region):
    disc = Discretization.build(rectangle_nodes([0, 0], [1, 1], [2, 2]))
    with pytest.raises(GeometryError):
        node_mask(disc, region)
