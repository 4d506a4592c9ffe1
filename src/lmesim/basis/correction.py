"""Gradient correction for integration consistency (beyond the thesis).

Material-point quadrature of the non-polynomial LME functions breaks the
divergence identity ``integral grad N_a dV = boundary integral N_a n dS``, and the
patch test fails on irregular node sets (Table 4.1, about 1e-3). Variationally
consistent integration (Chen, Hillman & Rueter 2013; formulation notes §1)
restores it by correcting the *test* gradients with one constant vector per node:

    grad~N_a(x_p) = grad N_a(x_p) + xi_a N_a(x_p),

with ``xi_a`` chosen so that, for every node ``a``,

    sum_p w_p grad~N_a(x_p) = sum_g w_g N_a(x_g) n_g - e_r sum_p (w_p / r_p) N_a(x_p),

where ``g`` runs over the boundary quadrature points and the last term is the
hoop contribution of axisymmetric bodies (zero in planar ones). Weighting the
constant by ``N_a`` keeps the correction local and smooth. The trial side keeps
the plain gradients (which reproduce linear fields exactly), so the scheme is
Petrov-Galerkin: the linear patch test then passes to round-off at any
material-point density, for the price of a non-symmetric stiffness.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit

from lmesim.assembly.pattern import _position
from lmesim.basis.lme import ShapeFunctions


def integration_defect(
    sf: ShapeFunctions,
    grads: np.ndarray,
    weight: np.ndarray,
    boundary: ShapeFunctions,
    boundary_weight: np.ndarray,
    boundary_normal: np.ndarray,
    hoop_radius: np.ndarray | None = None,
) -> np.ndarray:
    """Per-node defect of the divergence identity, (n, d), in m^(d-1) (x 2 pi r if axisymmetric).

    Parameters
    ----------
    sf : shape functions at the material points (m points)
    grads : (nnz, d) the gradients to test (plain or corrected)
    weight : (m,) material-point weights
    boundary : shape function values at the g boundary quadrature points
    boundary_weight : (g,) boundary weights
    boundary_normal : (g, d) outward unit normals
    hoop_radius : (m,) radius of each material point for axisymmetric bodies, else None
    """
    d = sf.dim
    n = sf.n_nodes
    rows = sf.row_of_entry()
    volume_term = np.zeros((n, d))
    for k in range(d):
        volume_term[:, k] = np.bincount(sf.indices, grads[:, k] * weight[rows], minlength=n)
    surface = boundary.matrix().T @ (boundary_weight[:, None] * boundary_normal)  # (n, d)
    if hoop_radius is not None:
        surface[:, 0] -= np.bincount(sf.indices, sf.values * (weight / hoop_radius)[rows],
                                     minlength=n)
    return surface - volume_term


def corrected_gradients(
    sf: ShapeFunctions,
    weight: np.ndarray,
    boundary: ShapeFunctions,
    boundary_weight: np.ndarray,
    boundary_normal: np.ndarray,
    hoop_radius: np.ndarray | None = None,
) -> np.ndarray:
    """Test gradients ``grad~N_a(x_p)`` (nnz, d) that satisfy the divergence identity exactly.

    See the module docstring for the equations; arguments as in
    :func:`integration_defect`.
    """
    n = sf.n_nodes
    rows = sf.row_of_entry()
    defect = integration_defect(sf, sf.grads, weight, boundary, boundary_weight,
                                boundary_normal, hoop_radius)
    node_mass = np.bincount(sf.indices, sf.values * weight[rows], minlength=n)  # (n,)
    xi = np.zeros_like(defect)
    has = node_mass > 0
    xi[has] = defect[has] / node_mass[has, None]
    return sf.grads + sf.values[:, None] * xi[sf.indices]


# --- symmetric variant: one corrected gradient on both sides (docs/basis.md) -------------

@njit(cache=True)
def _consistency_system(indptr, indices, offsets, nbr, values, nodes, xp, weight):  # pragma: no cover
    """Matrix L (pattern data) and the per-point inverse second moments M_p^-1 (m, d, d).

    ``L_ab = sum_p w_p [N_a d_ab - N_a N_b (1 + y_a . M_p^-1 y_b)]``, ``y_a = x_a - x_p``,
    ``M_p = sum_a N_a y_a (x) y_a``.
    """
    m = offsets.shape[0] - 1
    d = nodes.shape[1]
    data = np.zeros(indices.shape[0])
    minv = np.zeros((m, d, d))
    for p in range(m):
        o0, o1 = offsets[p], offsets[p + 1]
        M = np.zeros((d, d))
        for e in range(o0, o1):
            for i in range(d):
                yi = nodes[nbr[e], i] - xp[p, i]
                for j in range(d):
                    M[i, j] += values[e] * yi * (nodes[nbr[e], j] - xp[p, j])
        mi = np.linalg.inv(M)
        minv[p] = mi
        w = weight[p]
        for ea in range(o0, o1):
            a = nbr[ea]
            for eb in range(o0, o1):
                b = nbr[eb]
                q = 0.0
                for i in range(d):
                    for j in range(d):
                        q += (nodes[a, i] - xp[p, i]) * mi[i, j] * (nodes[b, j] - xp[p, j])
                v = -values[ea] * values[eb] * (1.0 + q)
                if a == b:
                    v += values[ea]
                data[_position(indptr, indices, a, b)] += w * v
    return data, minv


@njit(cache=True)
def _apply_correction(offsets, nbr, values, grads, nodes, xp, minv, xi):  # pragma: no cover - compiled
    """``G_a = grad N_a + N_a [xi_a - xibar_p - D_p y_a]``, ``D_p = (sum_a N_a xi_a (x) y_a) M_p^-1``."""
    out = grads.copy()
    d = nodes.shape[1]
    for p in range(offsets.shape[0] - 1):
        o0, o1 = offsets[p], offsets[p + 1]
        xbar = np.zeros(d)
        S = np.zeros((d, d))
        for e in range(o0, o1):
            a = nbr[e]
            for i in range(d):
                xbar[i] += values[e] * xi[a, i]
                for j in range(d):
                    S[i, j] += values[e] * xi[a, i] * (nodes[a, j] - xp[p, j])
        D = S @ minv[p]
        for e in range(o0, o1):
            a = nbr[e]
            for i in range(d):
                dy = 0.0
                for j in range(d):
                    dy += D[i, j] * (nodes[a, j] - xp[p, j])
                out[e, i] += values[e] * (xi[a, i] - xbar[i] - dy)
    return out


def symmetric_gradients(
    sf: ShapeFunctions,
    nodes: np.ndarray,
    points: np.ndarray,
    weight: np.ndarray,
    boundary: ShapeFunctions,
    boundary_weight: np.ndarray,
    boundary_normal: np.ndarray,
    hoop_radius: np.ndarray | None = None,
) -> np.ndarray:
    """Gradients ``G_a(x_p)`` (nnz, d) for both trial and test sides (Bubnov-Galerkin).

    They reproduce linear fields at every point (``sum_a G_a = 0``, ``sum_a x_a (x) G_a = I``)
    and satisfy the divergence identity of :func:`integration_defect` (to round-off in
    planar bodies; in axisymmetry up to the quadrature error of ``int dV / r``), so the
    stiffness is symmetric and the linear patch test passes. The nodal vectors ``xi`` solve
    the symmetric positive semi-definite system ``L xi = r`` (null space: linear fields,
    orthogonal to ``r``), regularised by 1e-10 of its diagonal with iterative refinement.

    nodes : (n, d) node positions; points : (m, d) material points; the rest as in
    :func:`integration_defect`.
    """
    from lmesim.assembly.pattern import SparsityPattern

    pattern = SparsityPattern(sf, 1)
    defect = integration_defect(sf, sf.grads, weight, boundary, boundary_weight, boundary_normal, hoop_radius)
    data, minv = _consistency_system(pattern.indptr, pattern.indices, sf.offsets, sf.indices, sf.values,
                                     np.ascontiguousarray(nodes, dtype=float),
                                     np.ascontiguousarray(points, dtype=float), weight)
    L = pattern.matrix(data).tocsc()
    diag = np.abs(L.diagonal())
    shift = 1e-10 * (diag + diag.max() * (diag == 0))
    lu = spla.splu((L + sp.diags(shift)).tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                   options={"SymmetricMode": True})
    # linear fields are in the null space of L and give no correction; the part of the
    # defect along them (nonzero only through the axisymmetric hoop quadrature) cannot be
    # corrected: remove it, so that the regularised solve does not amplify it
    basis, _ = np.linalg.qr(np.column_stack([np.ones(len(nodes)), nodes]))
    defect = defect - basis @ (basis.T @ defect)
    xi = np.zeros_like(defect)
    for _ in range(3):  # iterative refinement: recovers the unregularised solution in range(L)
        xi += lu.solve(defect - L @ xi)
    return _apply_correction(sf.offsets, sf.indices, sf.values, sf.grads, np.ascontiguousarray(nodes, dtype=float),
                             np.ascontiguousarray(points, dtype=float), minv, np.ascontiguousarray(xi))
