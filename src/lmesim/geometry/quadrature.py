"""Quadrature rules on simplices, used to place material points (section 5.2).

Each rule gives barycentric coordinates ``(q, d+1)`` and weights ``(q,)`` that sum
to one (multiply by the simplex measure). All weights are positive, so that every
material point carries a positive volume.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from scipy.special import roots_jacobi, roots_legendre

#: Material points per simplex supported for each dimension.
SUPPORTED_POINTS = {1: (1, 2, 3, 4), 2: (1, 3, 4, 6), 3: (1, 4)}


@cache
def simplex_rule(dim: int, npoints: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss rule on the reference simplex.

    Parameters
    ----------
    dim : 1, 2 or 3
    npoints : points per simplex, one of ``SUPPORTED_POINTS[dim]``

    Returns
    -------
    bary : (npoints, dim + 1) barycentric coordinates
    weights : (npoints,) positive weights summing to 1

    Notes
    -----
    Segment: Gauss-Legendre. Triangle: centroid (degree 1), the interior
    3-point rule (degree 2), the conical (collapsed) Gauss product 2x2 with a
    Gauss-Jacobi factor (degree 3, positive weights, unlike the Strang-Fix rule
    with its negative centroid weight) and Dunavant's 6-point rule (degree 4).
    Tetrahedron: centroid and the 4-point degree-2 rule.
    """
    if npoints not in SUPPORTED_POINTS.get(dim, ()):
        raise ValueError(
            f"{npoints} material points per simplex is not supported in {dim}D "
            f"(choose from {SUPPORTED_POINTS.get(dim, ())})"
        )
    if dim == 1:
        xi, w = roots_legendre(npoints)
        s = 0.5 * (xi + 1.0)
        bary = np.column_stack([1.0 - s, s])
        return bary, 0.5 * w
    if dim == 2:
        if npoints == 1:
            return np.full((1, 3), 1.0 / 3.0), np.ones(1)
        if npoints == 3:
            a, b = 2.0 / 3.0, 1.0 / 6.0
            bary = np.array([[a, b, b], [b, a, b], [b, b, a]])
            return bary, np.full(3, 1.0 / 3.0)
        if npoints == 4:
            # x = u, y = v (1 - u); weight (1 - u) du dv: Gauss-Jacobi(1, 0) in u.
            u, wu = roots_jacobi(2, 1.0, 0.0)  # on [-1, 1], weight (1 - t)
            u = 0.5 * (u + 1.0)
            wu = wu / 4.0  # maps the (1 - t) dt weight to (1 - u) du on [0, 1]
            v, wv = roots_legendre(2)
            v = 0.5 * (v + 1.0)
            wv = 0.5 * wv
            pts, ws = [], []
            for ui, wi in zip(u, wu, strict=True):
                for vj, wj in zip(v, wv, strict=True):
                    x, y = ui, vj * (1.0 - ui)
                    pts.append([1.0 - x - y, x, y])
                    ws.append(wi * wj)
            w = np.array(ws)
            return np.array(pts), w / w.sum()
        # Dunavant degree 4, 6 points.
        a1, w1 = 0.445948490915965, 0.223381589678011
        a2, w2 = 0.091576213509771, 0.109951743655322
        pts = []
        for a in (a1, a2):
            b = 1.0 - 2.0 * a
            pts += [[a, a, b], [a, b, a], [b, a, a]]
        w = np.array([w1] * 3 + [w2] * 3)
        return np.array(pts), w / w.sum()
    if npoints == 1:
        return np.full((1, 4), 0.25), np.ones(1)
    a, b = 0.5854101966249685, 0.1381966011250105
    bary = np.array([[a, b, b, b], [b, a, b, b], [b, b, a, b], [b, b, b, a]])
    return bary, np.full(4, 0.25)


def simplex_measures(nodes: np.ndarray, simplices: np.ndarray) -> np.ndarray:
    """Length, area or volume of each simplex (m, m^2, m^3).

    nodes: (n, d); simplices: (s, d + 1). Returns (s,), positive.
    """
    verts = nodes[simplices]  # (s, d+1, d)
    edges = verts[:, 1:, :] - verts[:, :1, :]  # (s, d, d)
    d = nodes.shape[1]
    det = np.linalg.det(edges) if d > 1 else edges[:, 0, 0]
    return np.abs(det) / {1: 1.0, 2: 2.0, 3: 6.0}[d]


def characteristic_length(measures: np.ndarray, dim: int) -> np.ndarray:
    """``h`` per simplex (section 4.3): length, sqrt(area) or cbrt(volume), metres."""
    return measures ** (1.0 / dim)
