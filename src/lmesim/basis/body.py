"""The LME basis of a discretised body: material points, boundary, corrections."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from lmesim.basis.boundary import boundary_shape_functions
from lmesim.basis.correction import corrected_gradients, symmetric_gradients
from lmesim.basis.lme import (
    DEFAULT_NEWTON_TOL,
    DEFAULT_SUPPORT_TOL,
    BasisError,
    LMEBasis,
    ShapeFunctions,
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
    correction : False (none), True (test-side correction, Petrov-Galerkin) or
        "symmetric" (one linearly consistent corrected gradient on both sides)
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
        support_tol: float = DEFAULT_SUPPORT_TOL,
        newton_tol: float = DEFAULT_NEWTON_TOL,
        correction: bool | str = True,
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
