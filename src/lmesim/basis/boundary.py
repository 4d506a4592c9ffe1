"""LME shape function values on the boundary of the body.

On a face of conv X only the nodes of that face carry weight (property 3.1), and
there the d-dimensional LME reduces to the (d-1)-dimensional LME of the face's
nodes with the same beta. Evaluating the d-dimensional basis on the boundary
itself is singular (the multiplier diverges in the normal direction), so the
boundary quadrature points use the lower-dimensional basis of their flat face,
with ``h`` of the simplex that owns the facet. Boundary fluxes, tractions,
convection and the gradient correction all integrate with these values.
"""

from __future__ import annotations

import numpy as np

from lmesim.basis.lme import LMEBasis, ShapeFunctions
from lmesim.geometry.discretization import Discretization


def _tangent_frame(normal: np.ndarray) -> np.ndarray:
    """(d-1, d) orthonormal tangent vectors of a plane with unit ``normal`` (d,)."""
    d = normal.shape[0]
    if d == 2:
        return np.array([[-normal[1], normal[0]]])
    helper = np.eye(3)[np.argmin(np.abs(normal))]
    t1 = np.cross(normal, helper)
    t1 /= np.linalg.norm(t1)
    return np.vstack([t1, np.cross(normal, t1)])


def boundary_shape_functions(disc: Discretization, basis: LMEBasis) -> ShapeFunctions:
    """Values of the LME basis at the boundary quadrature points ``disc.boundary.qx``.

    Returns a :class:`ShapeFunctions` over all nodes whose ``grads`` are zeros
    (only values are defined on the boundary).
    """
    bnd = disc.boundary
    d = disc.dim
    g = bnd.qx.shape[0]
    if d == 1:
        node = bnd.facets[bnd.qfacet, 0]
        offsets = np.arange(g + 1, dtype=np.int64)
        return ShapeFunctions(offsets, node.astype(np.int64), np.ones(g), np.zeros((g, 1)),
                              disc.n_nodes, np.zeros((g, 1)), np.zeros(g, dtype=np.int64))
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    vals: list[np.ndarray] = []
    q_face = bnd.face_id[bnd.qfacet]
    for face in np.unique(bnd.face_id):
        facets = np.flatnonzero(bnd.face_id == face)
        face_nodes = np.unique(bnd.facets[facets])
        frame = _tangent_frame(bnd.normals[facets[0]])  # (d-1, d)
        local_nodes = disc.nodes[face_nodes] @ frame.T  # (k, d-1)
        qs = np.flatnonzero(q_face == face)
        local_q = bnd.qx[qs] @ frame.T
        h = disc.simplex_h[bnd.simplex[bnd.qfacet[qs]]]
        required = np.searchsorted(face_nodes, bnd.facets[bnd.qfacet[qs]])
        face_basis = LMEBasis(local_nodes, basis.gamma, basis.support_tol, basis.newton_tol,
                              basis.max_iter)
        sf = face_basis.evaluate(local_q, h, required=required)
        rows.append(np.repeat(qs, sf.neighbour_counts()))
        cols.append(face_nodes[sf.indices])
        vals.append(sf.values)
    row = np.concatenate(rows)
    order = np.argsort(row, kind="stable")
    counts = np.bincount(row, minlength=g)
    offsets = np.zeros(g + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    return ShapeFunctions(offsets, np.concatenate(cols)[order].astype(np.int64),
                          np.concatenate(vals)[order], np.zeros((row.size, d)), disc.n_nodes,
                          np.zeros((g, d)), np.zeros(g, dtype=np.int64))
