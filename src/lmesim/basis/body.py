"""The LME basis of a discretised body: material points, boundary, corrections."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from lmesim.basis.boundary import boundary_shape_functions
from lmesim.basis.correction import corrected_gradients, symmetric_gradients
from lmesim.basis.lme import (
    DEFAULT_NEWTON_TOL,
    BasisError,
    LMEBasis,
    ShapeFunctions,
    lme_kernel,
)
from lmesim.geometry.discretization import Discretization


@dataclass
class BodyBasis:
    """Shape functions of a body at its material points and boundary points.

    Attributes
    ----------
    disc : the discretisation
    basis : the LME basis over ``disc.nodes``
    sf : values and trial gradients at the m material points (plain, or the symmetric
        corrected gradients when ``correction == "symmetric"``)
    test_grads : (nnz, d) test gradients (corrected when ``correction``; equal to
        ``sf.grads`` without correction and in the symmetric variant)
    hoop : (nnz,) ``N_a / r`` at the material points (axisymmetric), else zeros
    boundary : values at the boundary quadrature points
    correction : "symmetric" (default: one linearly consistent corrected gradient on both
        sides; conserves force and energy to round-off and converges at second order),
        True (test-side correction, Petrov-Galerkin: passes the patch test but does NOT
        conserve: its corrected test gradients do not sum to zero at a point, so the
        reactions miss the applied load and heat is created; it does not converge on
        perturbed sets with natural boundaries, ``tests/physics/test_balance.py``) or
        False (none: conserves, but fails the patch test on irregular sets)
    """

    disc: Discretization
    basis: LMEBasis
    sf: ShapeFunctions
    test_grads: np.ndarray
    hoop: np.ndarray
    boundary: ShapeFunctions
    correction: bool | str

    @classmethod
    def build(
        cls,
        disc: Discretization,
        gamma: float = 1.8,
        support_tol: float | None = None,
        newton_tol: float = DEFAULT_NEWTON_TOL,
        correction: bool | str = "symmetric",
    ) -> BodyBasis:
        """Evaluate the basis at the material points (host vertices always neighbours)."""
        basis = LMEBasis(disc.nodes, gamma, support_tol, newton_tol)
        mp = disc.points
        sf = basis.evaluate(mp.x, mp.h, required=disc.simplices[mp.simplex])
        boundary = boundary_shape_functions(disc, basis)
        bnd = disc.boundary
        normals = bnd.normals[bnd.qfacet]
        axisym = disc.kind == "axisymmetric"
        radius = mp.x[:, 0] if axisym else None
        if axisym and np.any(radius <= 0):
            raise BasisError("a material point lies on the axis r = 0")
        hoop = sf.values / radius[sf.row_of_entry()] if axisym else np.zeros(sf.values.size)
        if correction == "symmetric":
            grads = symmetric_gradients(sf, disc.nodes, mp.x, mp.weight, boundary, bnd.qweight, normals, radius)
            sf = dataclasses.replace(sf, grads=np.ascontiguousarray(grads), _cache={})
            test = sf.grads
        elif correction:
            test = corrected_gradients(sf, mp.weight, boundary, bnd.qweight, normals, radius)
        else:
            test = sf.grads
        return cls(disc, basis, sf, np.ascontiguousarray(test), hoop, boundary, correction)

    def probe_shape_functions(self, points: np.ndarray) -> ShapeFunctions:
        """Shape functions at probe points (m, d), each located in a host simplex.

        Points on the boundary are moved inside their host simplex by 1e-9 h
        (the LME multiplier is singular on the hull itself).

        Raises
        ------
        BasisError
            naming a point that lies outside the body.
        """
        disc = self.disc
        points = np.atleast_2d(np.asarray(points, dtype=float))
        host = locate(disc, points)
        if np.any(host < 0):
            q = int(np.flatnonzero(host < 0)[0])
            raise BasisError(f"probe point {points[q].tolist()} m lies outside the body")
        verts = disc.simplices[host]
        centroid = disc.nodes[verts].mean(axis=1)
        h = disc.simplex_h[host]
        inside = points + 1e-9 * (centroid - points)
        return self.basis.evaluate(inside, h, required=verts)


    def node_shape_functions(self, growth: float = 1.5, retries: int = 4) -> ShapeFunctions:
        """Shape functions at the nodes themselves, (n points) x (n nodes), for nodal output.

        ``u(x_a) = (N @ u)[a]`` is the field of the nodal coefficients ``u`` at node a.
        Each node is evaluated at its exact position with the node length ``h_a``, the
        mean ``h`` of its adjacent simplices (a sliver's small ``h`` no longer decides):

        * nodes inside the hull: the d-dimensional LME, the vertices of the node's star
          always neighbours;
        * nodes on flat faces of the hull (and nodes whose d-dimensional evaluation
          failed, on re-entrant faces): the limit of the basis on the boundary (weak
          Kronecker-delta property, property 3.1), i.e. the LME of the nodes on the
          intersection of the node's faces, of dimension ``d - rank(normals)``: the
          face's (d-1)-dimensional LME, an edge's 1D LME, and ``N_b = delta_ab`` at a
          vertex of the hull (a corner; every node of a polygonal curved boundary);
        * failures are retried with 20 times the Newton iterations, then with ``h``
          grown by ``growth`` (``retries`` times); a node that still fails gets
          ``N_b = delta_ab``, which also has the partition of unity and the linear
          reproduction at the node.

        So the operator never fails, and ``sum_b N_b(x_a) = 1``, ``sum_b N_b(x_a) x_b = x_a``
        hold at every node to the Newton tolerance. Only values are meaningful: ``grads``
        are the d-dimensional gradients where that basis was used and zeros elsewhere.
        ``lam`` and ``iterations`` are zeros.

        Parameters
        ----------
        growth : factor on ``h`` for each retry of a failed node (> 1)
        retries : number of retries before the Kronecker-delta fallback
        """
        disc = self.disc
        basis = self.basis
        nodes = disc.nodes
        n, d = nodes.shape
        star_ptr, star = _node_stars(disc.simplices, n)  # CSR node -> adjacent simplices
        h_node = np.add.reduceat(disc.simplex_h[star], star_ptr[:-1]) / np.diff(star_ptr)  # (n,)
        faces, hull = _node_faces(disc)
        rows: list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = [[] for _ in range(n)]
        # 1. nodes on no hull face: d-dimensional LME at the node, star vertices required
        todo = np.flatnonzero([not any(hull[f] for f in faces[a]) for a in range(n)])
        required = _star_vertices(disc.simplices, star_ptr, star, todo)
        failed = _evaluate_grown(basis, nodes[todo], h_node[todo], required, growth, retries,
                                 lambda j, idx, val, grd: rows[todo[j]].append((idx, val, grd)))
        # 2. nodes on hull faces, and boundary nodes that failed: limit on the boundary
        redo = todo[failed]
        boundary_nodes = np.concatenate([np.setdiff1d(np.arange(n), todo), redo[[bool(faces[a]) for a in redo]]])
        groups: dict[tuple[int, ...], list[int]] = {}
        for a in boundary_nodes:
            key = tuple(sorted(f for f in faces[a] if hull[f] or a in redo))
            groups.setdefault(key, []).append(int(a))
        face_nodes = _face_nodes(disc)
        for key, members in groups.items():
            members = np.array(members)
            normals = disc.boundary.normals[[_first_facet(disc, f) for f in key]]  # (k, d)
            _, sv, vt = np.linalg.svd(normals)
            rank = int(np.sum(sv > 1e-8 * sv[0]))
            if rank >= d:
                continue  # a vertex of the hull: Kronecker delta (below)
            frame = vt[rank:]  # (d - rank, d) orthonormal basis of the faces' intersection
            sub = face_nodes[key[0]]
            for f in key[1:]:
                sub = np.intersect1d(sub, face_nodes[f])
            sub = np.union1d(sub, members)
            if sub.size < d - rank + 1:
                continue
            local = nodes[sub] @ frame.T  # (k, d - rank)
            sub_basis = LMEBasis(local, basis.gamma, basis.support_tol, basis.newton_tol, basis.max_iter)
            req = _facet_neighbours(disc, members, sub)

            def store(j, idx, val, grd, members=members, sub=sub):
                rows[members[j]].append((sub[idx], val, np.zeros((idx.size, d))))

            _evaluate_grown(sub_basis, nodes[members] @ frame.T, h_node[members], req, growth, retries, store)
        # 3. assemble (Kronecker delta where nothing succeeded)
        counts = np.zeros(n, dtype=np.int64)
        parts_i, parts_v, parts_g = [], [], []
        for a in range(n):
            idx, val, grd = rows[a][0] if rows[a] else (np.array([a]), np.ones(1), np.zeros((1, d)))
            counts[a] = idx.size
            parts_i.append(idx)
            parts_v.append(val)
            parts_g.append(grd)
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts, out=offsets[1:])
        return ShapeFunctions(offsets, np.concatenate(parts_i).astype(np.int64), np.concatenate(parts_v),
                              np.concatenate(parts_g), n, np.zeros((n, d)), np.zeros(n, dtype=np.int64))

def locate(disc: Discretization, points: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    """Host simplex of each point (m, d), or -1 outside every simplex."""
    nodes = disc.nodes
    simplices = disc.simplices
    verts = nodes[simplices]  # (s, d+1, d)
    d = disc.dim
    t = verts[:, 1:, :] - verts[:, :1, :]  # (s, d, d)
    inv = np.linalg.inv(np.transpose(t, (0, 2, 1))) if d > 1 else 1.0 / t[:, :, 0][:, None, :]
    out = np.full(len(points), -1, dtype=np.int64)
    for q, x in enumerate(points):
        lam = np.einsum("sij,sj->si", inv, x - verts[:, 0, :])  # (s, d)
        bary = np.column_stack([1.0 - lam.sum(axis=1), lam])
        ok = np.flatnonzero(bary.min(axis=1) >= -tol)
        if ok.size:
            out[q] = ok[0]
    return out


def _node_stars(simplices: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR ``(ptr (n+1,), simplex (s (d+1),))`` of the simplices adjacent to each node."""
    flat = simplices.ravel()
    order = np.argsort(flat, kind="stable")
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(flat, minlength=n), out=ptr[1:])
    return ptr, order // simplices.shape[1]


def _star_vertices(simplices: np.ndarray, ptr: np.ndarray, star: np.ndarray, which: np.ndarray) -> np.ndarray:
    """(len(which), r) vertices of each node's star, padded with -1."""
    verts = [np.unique(simplices[star[ptr[a]:ptr[a + 1]]]) for a in which]
    width = max((v.size for v in verts), default=1)
    out = np.full((len(which), width), -1, dtype=np.int64)
    for j, v in enumerate(verts):
        out[j, :v.size] = v
    return out


def _first_facet(disc: Discretization, face: int) -> int:
    return int(np.flatnonzero(disc.boundary.face_id == face)[0])


def _node_faces(disc: Discretization) -> tuple[list[set[int]], np.ndarray]:
    """Flat boundary faces of each node (list of n sets) and whether each face lies on the hull."""
    bnd = disc.boundary
    faces: list[set[int]] = [set() for _ in range(disc.n_nodes)]
    for facet, face in zip(bnd.facets, bnd.face_id, strict=True):
        for a in facet:
            faces[a].add(int(face))
    n_faces = int(bnd.face_id.max()) + 1 if bnd.face_id.size else 0
    scale = max(np.ptp(disc.nodes, axis=0).max(), 1e-300)
    hull = np.zeros(n_faces, dtype=bool)
    for f in range(n_faces):
        k = _first_facet(disc, f)
        height = (disc.nodes - disc.nodes[bnd.facets[k, 0]]) @ bnd.normals[k]  # (n,) outward distance
        hull[f] = height.max() <= 1e-9 * scale
    return faces, hull


def _face_nodes(disc: Discretization) -> dict[int, np.ndarray]:
    bnd = disc.boundary
    return {int(f): np.unique(bnd.facets[bnd.face_id == f]) for f in np.unique(bnd.face_id)}


def _facet_neighbours(disc: Discretization, members: np.ndarray, sub: np.ndarray) -> np.ndarray:
    """(k, r) positions in ``sub`` of the nodes sharing a boundary facet with each member, -1 padded."""
    facets = disc.boundary.facets
    out = []
    for a in members:
        near = np.unique(facets[np.any(facets == a, axis=1)])
        out.append(np.searchsorted(sub, near[np.isin(near, sub)]))
    width = max((v.size for v in out), default=1)
    req = np.full((len(members), width), -1, dtype=np.int64)
    for j, v in enumerate(out):
        req[j, :v.size] = v
    return req


def _evaluate_grown(basis: LMEBasis, points: np.ndarray, h: np.ndarray, required: np.ndarray,
                    growth: float, retries: int, store) -> np.ndarray:
    """Evaluate without raising, growing ``h`` for the failed points; returns the failed (mask).

    ``store(j, indices, values, grads)`` receives each converged point j.
    """
    points = np.ascontiguousarray(points, dtype=float)
    m, d = points.shape
    pending = np.arange(m)
    h = np.array(h, dtype=float)
    # first as given, then with 20x the Newton iterations (a node 1e-3 h from the hull of its
    # neighbours needs a large multiplier: 100-700 Polyak steps), then with growing h
    schedule = [(1.0, basis.max_iter)] + [(growth**k, 20 * basis.max_iter) for k in range(retries + 1)]
    for factor, max_iter in schedule:
        if not pending.size:
            break
        hp = h[pending] * factor
        hp.flags.writeable = False  # the signature LMEBasis.evaluate compiles (one cached kernel)
        offsets, indices = basis.neighbourhoods(points[pending], hp, required[pending])
        lam = np.zeros((pending.size, d))
        values, grads, status, _ = lme_kernel(indices.size)(points[pending], hp, np.full(pending.size, basis.gamma),
                                                            basis.nodes, offsets, indices, lam, basis.newton_tol,
                                                            max_iter)
        for j in np.flatnonzero(status == 0):
            o0, o1 = offsets[j], offsets[j + 1]
            store(pending[j], indices[o0:o1], values[o0:o1], grads[o0:o1])
        pending = pending[status != 0]
    failed = np.zeros(m, dtype=bool)
    failed[pending] = True
    return failed
