"""The small LME bodies on which the numpy kernel twins are compared with the numba kernels."""

from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import grid_nodes, rectangle_nodes, rz_section_nodes

#: (kind, material points per simplex): planar and axisymmetric with 3 and 1 points, a 3D block with 4.
BODIES = [("planar", 3), ("planar", 1), ("axisymmetric", 3), ("axisymmetric", 1), ("3d", 4)]


def small_discretization(kind: str, points: int) -> Discretization:
    """A perturbed node set of ``kind`` (planar 7 x 5 rectangle, axisymmetric 6 x 5 r-z section, 3D 2 x 2 x 2 block)."""
    if kind == "axisymmetric":
        nodes = rz_section_nodes(0.1, 0.2, 0.0, 0.1, [6, 5], 0.2, 3)
    elif kind == "3d":
        nodes = grid_nodes([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2, 2, 2], 0.2, 3)
    else:
        nodes = rectangle_nodes([0.0, 0.0], [1.0, 0.8], [7, 5], 0.2, 3)
    return Discretization.build(nodes, kind="axisymmetric" if kind == "axisymmetric" else "planar",
                                points_per_simplex=points)
