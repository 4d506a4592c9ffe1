"""Boxes that split a boundary face divide it exactly: every boundary quadrature point belongs to one box.

Issue 15: two ``heat_flux`` boxes meeting at r = 2.5 mm on the end face of a cylinder with
nodes every 1 mm lost the 2-3 mm facet (a facet was taken only when all its nodes were in
the box): 611 J in instead of 736 J. Boundary loads now take the quadrature points by
their own positions, so the two boxes' areas (and so their loads) add up to the face's, to
round-off. The boundary rule has 3 Gauss points per facet, the facet midpoint among them:
the split at 2.5 mm passes through a quadrature point (the tie), which goes to the box
above it, never to both or neither.
"""

from __future__ import annotations

import numpy as np
import pytest

from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import grid_nodes, rectangle_nodes, rz_section_nodes
from lmesim.geometry.regions import boundary_point_mask

R, L = 0.005, 0.01


def _cylinder() -> Discretization:
    return Discretization.build(rz_section_nodes(0.0, R, 0.0, L, [5, 4]), kind="axisymmetric")


def _boxes(split: float) -> tuple[dict, dict]:
    return {"box": [[0.0, L], [split, L]]}, {"box": [[split, L], [R, L]]}


@pytest.mark.parametrize("split", [0.0025, 0.0023, 0.002, 0.003])
def test_two_boxes_split_the_end_face_exactly(split):
    disc = _cylinder()
    w = disc.boundary.qweight
    face = boundary_point_mask(disc, "z_max")
    lower, upper = (boundary_point_mask(disc, b) for b in _boxes(split))
    assert not np.any(lower & upper)  # no point twice
    np.testing.assert_array_equal(lower | upper, face)  # no point lost
    assert w[lower].sum() + w[upper].sum() == pytest.approx(np.pi * R**2, rel=1e-13)
    assert w[face].sum() == pytest.approx(np.pi * R**2, rel=1e-13)
    # each box has its own part: the quadrature points on either side of the split
    r = disc.boundary.qx[:, 0]
    assert np.all(r[lower] < split) and np.all(r[upper] >= split - 1e-12)


def test_the_tie_goes_to_the_upper_box():
    disc = _cylinder()
    x = disc.boundary.qx
    at_split = boundary_point_mask(disc, "z_max") & np.isclose(x[:, 0], 0.0025, rtol=0, atol=1e-15)
    assert at_split.sum() == 1  # the midpoint of the 2-3 mm facet lies on the split
    lower, upper = (boundary_point_mask(disc, b) for b in _boxes(0.0025))
    assert upper[at_split].all() and not lower[at_split].any()


def test_a_box_up_to_the_body_side_keeps_its_upper_face():
    """A box whose upper face is the body's side (or beyond it) keeps the points on it; a flat box its face."""
    disc = Discretization.build(rectangle_nodes([0.0, 0.0], [0.3, 0.1], [6, 2]))
    w = disc.boundary.qweight
    assert w[boundary_point_mask(disc, {"box": [[0.3, 0.0], [0.3, 0.1]]})].sum() == pytest.approx(0.1, rel=1e-13)
    assert w[boundary_point_mask(disc, {"box": [[0.0, 0.0], [0.3, 0.1]]})].sum() == pytest.approx(0.8, rel=1e-13)
    assert w[boundary_point_mask(disc, {"box": [[0.0, -1.0], [1.0, 1.0]]})].sum() == pytest.approx(0.8, rel=1e-13)


def test_boxes_split_a_face_in_3d():
    disc = Discretization.build(grid_nodes([0, 0, 0], [1.0, 0.7, 0.4], [2, 2, 2]), points_per_simplex=4)
    w = disc.boundary.qweight
    parts = [boundary_point_mask(disc, {"box": [[0.0, 0.0, 0.4], [0.3, 0.7, 0.4]]}),
             boundary_point_mask(disc, {"box": [[0.3, 0.0, 0.4], [1.0, 0.35, 0.4]]}),
             boundary_point_mask(disc, {"box": [[0.3, 0.35, 0.4], [1.0, 0.7, 0.4]]})]
    total = np.zeros_like(parts[0], dtype=int)
    for p in parts:
        total += p
    face = boundary_point_mask(disc, "z_max")
    np.testing.assert_array_equal(total, face.astype(int))
    assert sum(w[p].sum() for p in parts) == pytest.approx(0.7, rel=1e-13)
