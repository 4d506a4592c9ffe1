"""LME shape function values on the boundary of the body.

On a face of conv X only the nodes of that face carry weight (property 3.1), and
there the d-dimensional LME reduces to the (d-1)-dimensional LME of the face's
nodes with the same beta. Evaluating the d-dimensional basis on the boundary
itself is singular (the multiplier diverges in the normal direction), so the
boundary quadrature points use the lower-dimensional basis of their flat face,
with ``h`` of the simplex that owns the facet. Boundary fluxes, tractions,
convection and the gradient correction all integrate with these values; their
gradients are the surface gradients (along the face), from the face's own LME.

:class:`BoundaryBasis` gathers, for the boundary quadrature points of chosen regions,
what a boundary term needs (the role of scikit-fem's ``FacetBasis`` or FEniCSx's
``ds``): values, surface gradients, reference normals and weights, the host material
point, and from a displacement the current position, tangent, normal and area stretch;
and the nodal equivalent surfaces ``S_a`` of eqs (5.6)-(5.9) (formulation notes section 5).
SI units; axisymmetric weights and surfaces are those of the whole ring (``2 pi r``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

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

    Returns a :class:`ShapeFunctions` over all nodes whose ``grads`` (g, d) are the
    surface gradients: the gradient of the face's (d-1)-dimensional LME mapped back to
    the global axes (tangent to the face; zero normal component). In 1D they are zeros.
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
    grads: list[np.ndarray] = []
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
        grads.append(sf.grads @ frame)  # (k, d-1) local -> (k, d) global, along the face
    row = np.concatenate(rows)
    order = np.argsort(row, kind="stable")
    counts = np.bincount(row, minlength=g)
    offsets = np.zeros(g + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    return ShapeFunctions(offsets, np.concatenate(cols)[order].astype(np.int64),
                          np.concatenate(vals)[order], np.ascontiguousarray(np.concatenate(grads)[order]),
                          disc.n_nodes,
                          np.zeros((g, d)), np.zeros(g, dtype=np.int64))


@dataclass
class BoundaryBasis:
    """The LME basis at the boundary quadrature points of a region (a facet basis).

    Attributes
    ----------
    points : (g,) indices of the region's points among ``disc.boundary.qx``
    sf : values and surface gradients at those points (g rows over all n nodes)
    x0 : (g, d) reference positions X, m
    normal0 : (g, d) outward unit reference normals N
    tangents0 : (g, d-1, d) orthonormal reference tangents with ``t1 x t2 = N`` (3D),
        ``rot(t) = N`` (2D)
    weight : (g,) reference quadrature weights dA, m^2 (axisymmetric: ``2 pi R`` times the length)
    host : (g,) material point nearest to each boundary point in the facet's host simplex
    axisymmetric : whether the body is an (r, z) section
    """

    points: np.ndarray
    sf: ShapeFunctions
    x0: np.ndarray
    normal0: np.ndarray
    tangents0: np.ndarray
    weight: np.ndarray
    host: np.ndarray
    axisymmetric: bool

    @classmethod
    def build(cls, disc: Discretization, boundary: ShapeFunctions, mask: np.ndarray | None = None) -> BoundaryBasis:
        """The basis of the boundary points in ``mask`` (g_all,) (all when None).

        boundary : the body's boundary shape functions (:func:`boundary_shape_functions`)
        """
        bnd = disc.boundary
        pts = np.arange(bnd.qx.shape[0]) if mask is None else np.flatnonzero(mask)
        sub = _select_rows(boundary, pts)
        normal0 = bnd.normals[bnd.qfacet[pts]]
        d = disc.dim
        tangents = (np.stack([_tangent_frame(nrm) for nrm in normal0]) if d > 1
                    else np.zeros((pts.size, 0, 1)))
        simplex = bnd.simplex[bnd.qfacet[pts]]
        host = np.empty(pts.size, dtype=np.int64)
        order = np.argsort(disc.points.simplex, kind="stable")
        first = np.searchsorted(disc.points.simplex[order], simplex)
        count = np.bincount(disc.points.simplex, minlength=len(disc.simplices))[simplex]
        for j in range(pts.size):
            cand = order[first[j]: first[j] + count[j]]
            host[j] = cand[np.argmin(np.linalg.norm(disc.points.x[cand] - bnd.qx[pts[j]], axis=1))]
        return cls(pts, sub, bnd.qx[pts].copy(), normal0, tangents, bnd.qweight[pts].copy(), host,
                   disc.kind == "axisymmetric")

    @property
    def size(self) -> int:
        return int(self.points.size)

    def matrix(self) -> sp.csr_matrix:
        """(g, n) values: ``(B @ f)[q] = sum_a N_a(X_q) f_a``."""
        return self.sf.matrix()

    def nodal_surface(self) -> np.ndarray:
        """The nodal equivalent surfaces ``S_a = sum_q w_q N_a(X_q)`` (n,), m^2 (whole ring in axisymmetry).

        On a regular node set this is the thesis's eqs (5.7)-(5.9) times ``2 pi`` (they are
        per radian): half of each adjacent boundary segment times the radius; it stays right
        on irregular sets (formulation notes section 5) and sums to the region's area.
        """
        return self.matrix().T @ self.weight

    def current(self, u: np.ndarray) -> dict[str, np.ndarray]:
        """Current position, tangents, normal and area stretch at the points for nodal displacements u (n, d).

        Returns ``x`` (g, d) m, ``tangents`` (g, d-1, d) (not normalised: ``F_s t0``),
        ``normal`` (g, d) unit, ``stretch`` (g,) ``da / dA`` (with ``r / R`` in axisymmetry).
        """
        B = self.matrix()
        x = self.x0 + B @ u
        d = self.x0.shape[1]
        if d == 1:
            return {"x": x, "tangents": self.tangents0, "normal": self.normal0.copy(), "stretch": np.ones(self.size)}
        rows = self.sf.row_of_entry()
        du = u[self.sf.indices]  # (nnz, d)
        tangents = np.empty_like(self.tangents0)
        for k in range(d - 1):
            dN = np.einsum("ei,ei->e", self.sf.grads, self.tangents0[rows, k])  # (nnz,) dN_a/ds_k
            tangents[:, k] = self.tangents0[:, k] + _row_sum(rows, dN[:, None] * du, self.size)
        if d == 2:
            t = tangents[:, 0]
            area = np.column_stack([t[:, 1], -t[:, 0]])
        else:
            area = np.cross(tangents[:, 0], tangents[:, 1])
        stretch = np.linalg.norm(area, axis=1)
        normal = area / stretch[:, None]
        if self.axisymmetric:
            stretch = stretch * x[:, 0] / self.x0[:, 0]
        return {"x": x, "tangents": tangents, "normal": normal, "stretch": stretch}


def _select_rows(sf: ShapeFunctions, rows: np.ndarray) -> ShapeFunctions:
    """The shape functions of the points ``rows`` only (same columns)."""
    counts = np.diff(sf.offsets)[rows]
    offsets = np.zeros(rows.size + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    entries = (np.concatenate([np.arange(sf.offsets[r], sf.offsets[r + 1]) for r in rows])
               if rows.size else np.zeros(0, dtype=np.int64))
    return ShapeFunctions(offsets, sf.indices[entries], sf.values[entries], sf.grads[entries], sf.n_nodes,
                          sf.lam[rows], sf.iterations[rows])


def _row_sum(rows: np.ndarray, values: np.ndarray, n_rows: int) -> np.ndarray:
    """Sum of per-entry vectors (nnz, d) over the entries of each row, (n_rows, d)."""
    out = np.zeros((n_rows, values.shape[1]))
    np.add.at(out, rows, values)
    return out
