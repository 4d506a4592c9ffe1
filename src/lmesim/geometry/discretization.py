"""The discretised body: nodes, simplices, material points and boundary facets.

The simplices (given, or a Delaunay triangulation of the nodes) only place the
material points at Gauss points and fix ``h`` (sections 4.2-4.3); the fields live
on the nodes through the LME basis.

Volume measures (SI, m^3), the same everywhere in lmesim:

* ``planar`` 1D: per m^2 of cross-section; 2D (plane strain / plate): per metre
  of depth; 3D: true volume.
* ``axisymmetric`` (2D, column 0 = r, column 1 = z): per **full turn**,
  ``dV = 2 pi r dr dz`` and ``dS = 2 pi r ds``. Forces, heat flows and masses
  are therefore those of the whole ring.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import sparse
from scipy.spatial import Delaunay, QhullError, cKDTree

from lmesim.core.errors import InputError
from lmesim.geometry.material_points import MaterialPoints
from lmesim.geometry.quadrature import characteristic_length, simplex_measures, simplex_rule

Kind = Literal["planar", "axisymmetric"]

_FACE_OF_SIMPLEX = {
    1: ((0,), (1,)),
    2: ((1, 2), (2, 0), (0, 1)),
    3: ((1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1)),
}


class GeometryError(InputError):
    """Invalid node set or simplices; the message names the offending item."""


@dataclass
class BoundaryFacets:
    """Boundary facets of the triangulation (edges in 2D, faces in 3D, ends in 1D).

    Attributes
    ----------
    facets : (f, d) node indices of each facet
    normals : (f, d) outward unit normals
    measures : (f,) facet length / area (m^(d-1)), not yet weighted by 2 pi r
    simplex : (f,) host simplex of each facet
    face_id : (f,) index of the flat face of the hull (coplanar facet group)
    qx : (g, d) boundary quadrature points, metres
    qweight : (g,) boundary quadrature weights, m^2 (axisymmetric: full turn)
    qfacet : (g,) facet of each boundary quadrature point
    """

    facets: np.ndarray
    normals: np.ndarray
    measures: np.ndarray
    simplex: np.ndarray
    face_id: np.ndarray
    qx: np.ndarray
    qweight: np.ndarray
    qfacet: np.ndarray


@dataclass
class Discretization:
    """Nodes, simplices, material points and boundary of a body.

    Build it with :meth:`build`.
    """

    nodes: np.ndarray  # (n, d), metres
    simplices: np.ndarray  # (s, d+1)
    kind: Kind
    points: MaterialPoints
    boundary: BoundaryFacets
    simplex_h: np.ndarray  # (s,), metres

    @property
    def dim(self) -> int:
        return self.nodes.shape[1]

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    @classmethod
    def build(
        cls,
        nodes: np.ndarray,
        simplices: np.ndarray | None = None,
        kind: Kind = "planar",
        points_per_simplex: int = 3,
        boundary_points: int = 3,
    ) -> Discretization:
        """Validate the node set, triangulate if needed, place material points.

        Parameters
        ----------
        nodes : (n, d) node positions, metres (axisymmetric: r, z with r >= 0)
        simplices : (s, d + 1) node indices, or None for a Delaunay triangulation
        kind : "planar" or "axisymmetric" (2D only)
        points_per_simplex : material points per simplex (see ``simplex_rule``)
        boundary_points : Gauss-Legendre points per boundary facet (2D)
        """
        nodes = np.asarray(nodes, dtype=float)
        if nodes.ndim != 2 or not 1 <= nodes.shape[1] <= 3:
            raise GeometryError(f"nodes must be an (n, d) array with d in 1..3, got {nodes.shape}")
        n, d = nodes.shape
        if n < d + 1:
            raise GeometryError(f"need at least {d + 1} nodes in {d}D, got {n}")
        if not np.all(np.isfinite(nodes)):
            bad = int(np.argwhere(~np.isfinite(nodes))[0, 0])
            raise GeometryError(f"node {bad} has a non-finite coordinate {nodes[bad].tolist()}")
        if kind == "axisymmetric":
            if d != 2:
                raise GeometryError("axisymmetric bodies are 2D (r, z)")
            if nodes[:, 0].min() < -1e-12 * np.ptp(nodes[:, 0]):
                bad = int(np.argmin(nodes[:, 0]))
                raise GeometryError(f"node {bad} has r = {nodes[bad, 0]:g} m < 0")
        elif kind != "planar":
            raise GeometryError(f"unknown kind {kind!r} (planar or axisymmetric)")
        _check_duplicates(nodes)
        if simplices is None:
            simplices = _delaunay(nodes)
        simplices = np.asarray(simplices, dtype=np.int64)
        if simplices.ndim != 2 or simplices.shape[1] != d + 1:
            raise GeometryError(f"simplices must be (s, {d + 1}), got {simplices.shape}")
        if simplices.size and (simplices.min() < 0 or simplices.max() >= n):
            raise GeometryError("a simplex refers to a node index out of range")
        measures = simplex_measures(nodes, simplices)
        scale = np.ptp(nodes, axis=0).max()
        keep = measures > 1e-12 * scale**d
        if not np.any(keep):
            raise GeometryError("the nodes are degenerate (all simplices have zero measure)")
        dropped = simplices[~keep]
        simplices, measures = simplices[keep], measures[keep]
        simplices = _orient(nodes, simplices)
        h = characteristic_length(measures, d)
        points = _material_points(nodes, simplices, measures, h, kind, points_per_simplex)
        boundary = _boundary(nodes, simplices, kind, boundary_points, dropped)
        return cls(nodes, simplices, kind, points, boundary, h)


def _check_duplicates(nodes: np.ndarray) -> None:
    scale = np.ptp(nodes, axis=0).max()
    pairs = cKDTree(nodes).query_pairs(1e-9 * max(scale, 1e-300), output_type="ndarray")
    if len(pairs):
        a, b = (int(v) for v in pairs[0])
        raise GeometryError(
            f"duplicate nodes {a} and {b} at {nodes[a].tolist()} ({len(pairs)} duplicate pair(s))"
        )


def _delaunay(nodes: np.ndarray) -> np.ndarray:
    d = nodes.shape[1]
    if d == 1:
        order = np.argsort(nodes[:, 0])
        return np.column_stack([order[:-1], order[1:]])
    try:
        tri = Delaunay(nodes)
    except QhullError as exc:
        first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else "qhull failed"
        raise GeometryError(f"cannot triangulate the nodes (degenerate node set): {first_line}") from None
    if len(tri.coplanar):
        bad = int(tri.coplanar[0, 0])
        raise GeometryError(f"node {bad} at {nodes[bad].tolist()} was left out of the Delaunay triangulation")
    return tri.simplices.astype(np.int64)


def _orient(nodes: np.ndarray, simplices: np.ndarray) -> np.ndarray:
    """Order vertices so that every simplex has a positive orientation."""
    d = nodes.shape[1]
    if d == 1:
        flip = nodes[simplices[:, 1], 0] < nodes[simplices[:, 0], 0]
    else:
        edges = nodes[simplices[:, 1:]] - nodes[simplices[:, :1]]
        flip = np.linalg.det(edges) < 0
    out = simplices.copy()
    out[flip, 0], out[flip, 1] = simplices[flip, 1], simplices[flip, 0]
    return out


def _material_points(nodes, simplices, measures, h, kind, npts) -> MaterialPoints:
    d = nodes.shape[1]
    try:
        bary, w = simplex_rule(d, npts)
    except ValueError as exc:
        raise GeometryError(str(exc)) from None
    verts = nodes[simplices]  # (s, d+1, d)
    x = np.einsum("qv,svi->sqi", bary, verts).reshape(-1, d)  # (s*q, d)
    weight = (measures[:, None] * w[None, :]).ravel()
    if kind == "axisymmetric":
        weight = weight * 2.0 * np.pi * x[:, 0]
    q = len(w)
    host = np.repeat(np.arange(len(simplices)), q)
    return MaterialPoints(x, weight, np.repeat(h, q), host)


def _boundary(nodes, simplices, kind, npts, dropped=None) -> BoundaryFacets:
    d = nodes.shape[1]
    if d > 1:
        try:
            bary, w = simplex_rule(d - 1, npts if d == 2 else 3 if npts >= 3 else 1)
        except ValueError as exc:
            raise GeometryError(f"boundary_points: {exc}") from None
    local = np.array(_FACE_OF_SIMPLEX[d])  # (d+1, d)
    faces = simplices[:, local].reshape(-1, d)  # (s*(d+1), d), oriented outward
    owner = np.repeat(np.arange(len(simplices)), d + 1)
    key = np.sort(faces, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    on_boundary = counts[inverse.ravel()] == 1
    facets, host = faces[on_boundary], owner[on_boundary]
    verts = nodes[facets]  # (f, d, d)
    if d == 1:
        # The end points: outward normal points away from the simplex's other vertex.
        other = nodes[simplices[host]].sum(axis=1) - verts[:, 0]
        normals = np.sign(verts[:, 0] - other)
        measures = np.ones(len(facets))
    elif d == 2:
        t = verts[:, 1] - verts[:, 0]
        measures = np.linalg.norm(t, axis=1)
        normals = np.column_stack([t[:, 1], -t[:, 0]]) / measures[:, None]
    else:
        c = np.cross(verts[:, 1] - verts[:, 0], verts[:, 2] - verts[:, 0])
        measures = 0.5 * np.linalg.norm(c, axis=1)
        normals = c / (2.0 * measures[:, None])
    # Outward check: the normal must point away from the host simplex's centroid.
    centroid = nodes[simplices[host]].mean(axis=1)
    outward = np.einsum("fi,fi->f", normals, verts[:, 0] - centroid) > 0
    normals[~outward] *= -1.0
    if d == 2:
        facets[~outward] = facets[~outward][:, ::-1]
    if d > 1 and dropped is not None and len(dropped):
        inside = _facets_inside(nodes, simplices, facets, normals, measures, host, dropped)
        facets, host, normals, measures = facets[~inside], host[~inside], normals[~inside], measures[~inside]
        verts = nodes[facets]
    face_id = _group_flat_faces(nodes, normals, verts[:, 0])
    # Boundary quadrature.
    if d == 1:
        qx = verts[:, 0].copy()
        qw = np.ones(len(facets))
        qf = np.arange(len(facets))
    else:
        qx = np.einsum("qv,fvi->fqi", bary, verts).reshape(-1, d)
        qw = (measures[:, None] * w[None, :]).ravel()
        qf = np.repeat(np.arange(len(facets)), len(w))
    if kind == "axisymmetric":
        qw = qw * 2.0 * np.pi * qx[:, 0]
    return BoundaryFacets(facets, normals, measures, host, face_id, qx, qw, qf)


def _rows(a: np.ndarray) -> np.ndarray:
    """One opaque (void) value per row of an integer array, for set operations on rows."""
    a = np.ascontiguousarray(a)
    return a.view(np.dtype((np.void, a.dtype.itemsize * a.shape[1]))).ravel()


def _facets_inside(nodes, simplices, facets, normals, measures, host, dropped) -> np.ndarray:
    """Mask of unmatched facets that lie inside the body, not on its boundary.

    A dropped zero-measure simplex (Qhull's Delaunay triangulation of a regular
    grid splits each cell of cospherical nodes and leaves flat slivers) leaves the
    faces it shared with kept simplices unmatched, so they look like boundary
    although kept material lies just beyond them. Such a facet is recognised by
    the point a little outside its centroid falling inside a kept simplex that
    shares a node with it. A face of a sliver lying on the true boundary has
    nothing beyond it and stays.
    """
    n, d = nodes.shape
    local = np.array(_FACE_OF_SIMPLEX[d])
    dropped_faces = np.sort(dropped[:, local].reshape(-1, d), axis=1)
    cand = np.flatnonzero(np.isin(_rows(np.sort(facets, axis=1)), _rows(dropped_faces)))
    inside = np.zeros(len(facets), dtype=bool)
    if not cand.size:
        return inside
    s = len(simplices)
    node_simplex = sparse.csr_matrix(
        (np.ones(simplices.size), (simplices.ravel(), np.repeat(np.arange(s), d + 1))), shape=(n, s)
    )
    facet_node = sparse.csr_matrix(
        (np.ones(cand.size * d), (np.repeat(np.arange(cand.size), d), facets[cand].ravel())),
        shape=(cand.size, n),
    )
    pairs = (facet_node @ node_simplex).tocoo()
    fi, si = pairs.row, pairs.col
    other = si != host[cand][fi]
    fi, si = fi[other], si[other]
    step = 1e-6 * measures[cand] ** (1.0 / (d - 1))
    probe = nodes[facets[cand]].mean(axis=1) + step[:, None] * normals[cand]
    verts = nodes[simplices[si]]  # (k, d+1, d)
    edges = np.transpose(verts[:, 1:] - verts[:, :1], (0, 2, 1))  # columns: edge vectors
    lam = np.linalg.solve(edges, (probe[fi] - verts[:, 0])[..., None])[..., 0]
    lam = np.column_stack([1.0 - lam.sum(axis=1), lam])
    hit = lam.min(axis=1) > -1e-9
    inside[cand[np.unique(fi[hit])]] = True
    return inside


def _group_flat_faces(nodes: np.ndarray, normals: np.ndarray, anchor: np.ndarray) -> np.ndarray:
    """Label coplanar boundary facets (same outward normal and plane offset)."""
    scale = max(np.ptp(nodes, axis=0).max(), 1e-300)
    offset = np.einsum("fi,fi->f", normals, anchor) / scale
    key = np.column_stack([np.round(normals, 6), np.round(offset, 6)])
    _, face_id = np.unique(key, axis=0, return_inverse=True)
    return face_id.ravel().astype(np.int64)
