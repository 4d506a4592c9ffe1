"""Selection of nodes and boundary facets by region specifications.

A region is a string naming a side of the bounding box (``"x_min"``,
``"x_max"``, ``"y_min"``, ``"y_max"``, ``"z_min"``, ``"z_max"``; in
axisymmetric bodies ``r`` may stand for ``x`` and ``z`` for ``y``), ``"all"``
(the whole boundary for facets, every node for nodes), or a table
``{box = [[lo...], [hi...]]}`` in metres. Coordinates match within
``1e-9`` times the body size.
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
    """Boolean (g,) mask of boundary quadrature points on facets inside ``region``."""
    bnd = disc.boundary
    if region == "all":
        return np.ones(bnd.qx.shape[0], dtype=bool)
    nodes_in = node_mask(disc, region)
    facet_in = np.all(nodes_in[bnd.facets], axis=1)
    return facet_in[bnd.qfacet]
