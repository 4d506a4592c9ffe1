"""Selection of nodes and boundary facets by region specifications.

A region is a string naming a side of the bounding box (``"x_min"``,
``"x_max"``, ``"y_min"``, ``"y_max"``, ``"z_min"``, ``"z_max"``; in
axisymmetric bodies ``r`` may stand for ``x`` and ``z`` for ``y``), ``"all"``
(the whole boundary for facets, every node for nodes), or a table
``{box = [[lo...], [hi...]]}`` in metres. Coordinates match within
``1e-9`` times the body size.

Nodal conditions take the nodes in the region (a box includes its faces, so two boxes
that meet share the nodes on their common face). Boundary loads take the boundary
*quadrature points* in the region, each by its own position, so that a facet crossed by
the border of two boxes is divided between them exactly and the boxes' loads add up to
the load of one box over both: a point on a box face that lies inside the body's extent
belongs to the box on its upper side (a box includes its lower faces, and its upper
faces only where they are the body's own upper side or the box is flat along that
axis, as a box drawn around one face is).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from lmesim.geometry.discretization import Discretization, GeometryError

_AXES = {"x": 0, "y": 1, "z": 2}
_AXES_RZ = {"r": 0, "z": 1}


def node_mask(disc: Discretization, region: str | Mapping[str, Any]) -> np.ndarray:
    """Boolean (n,) mask of the nodes in ``region``."""
    nodes = disc.nodes
    scale = np.ptp(nodes, axis=0).max()
    tol = 1e-9 * scale
    if isinstance(region, str):
        if region == "all":
            return np.ones(len(nodes), dtype=bool)
        try:
            axis_name, side = region.split("_")
            axes = _AXES_RZ if disc.kind == "axisymmetric" and axis_name == "r" else _AXES
            if disc.kind == "axisymmetric" and axis_name == "z":
                axes = _AXES_RZ
            axis = axes[axis_name]
            if axis >= disc.dim or side not in ("min", "max"):
                raise KeyError(region)
        except (ValueError, KeyError):
            raise GeometryError(
                f"unknown region {region!r} (use all, x_min, x_max, y_min, ... or {{box = ...}})"
            ) from None
        coord = nodes[:, axis]
        target = coord.min() if side == "min" else coord.max()
        return np.abs(coord - target) < tol
    if isinstance(region, Mapping) and set(region) == {"box"}:
        box = np.asarray(region["box"], dtype=float)
        if box.shape != (2, disc.dim):
            raise GeometryError(f"region box must be [[lo...], [hi...]] with {disc.dim} values each")
        return np.all((nodes >= box[0] - tol) & (nodes <= box[1] + tol), axis=1)
    raise GeometryError(f"invalid region {region!r}")


def boundary_point_mask(disc: Discretization, region: str | Mapping[str, Any]) -> np.ndarray:
    """Boolean (g,) mask of the boundary quadrature points in ``region``, each by its own position.

    A side (``x_max``, ...) takes the points on it; a box takes the points inside it, its
    upper faces excluded where they lie inside the body's extent (the module docstring):
    boxes that meet divide the points between them, every point to exactly one.
    """
    bnd = disc.boundary
    if region == "all":
        return np.ones(bnd.qx.shape[0], dtype=bool)
    node_mask(disc, region)  # the same refusals (unknown side, malformed box) as for nodal conditions
    nodes = disc.nodes
    tol = 1e-9 * np.ptp(nodes, axis=0).max()
    x = bnd.qx
    if isinstance(region, str):
        axis, side = _side(disc, region)
        coord = nodes[:, axis]
        target = coord.min() if side == "min" else coord.max()
        return np.abs(x[:, axis] - target) < tol
    box = np.asarray(region["box"], dtype=float)
    lo, hi = box
    top = nodes.max(axis=0)
    upper_open = (hi < top - tol) & (hi - lo > tol)  # an upper face inside the body: the next box's
    below_hi = np.where(upper_open, x < hi - tol, x <= hi + tol)
    return np.all((x >= lo - tol) & below_hi, axis=1)


def _side(disc: Discretization, region: str) -> tuple[int, str]:
    """(axis, "min" | "max") of a side name already accepted by :func:`node_mask`."""
    axis_name, side = region.split("_")
    axes = _AXES_RZ if disc.kind == "axisymmetric" and axis_name in _AXES_RZ else _AXES
    return axes[axis_name], side
