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

from lmesim.assembly import graph, numpy_kernels
from lmesim.basis import correction_numpy
from lmesim.basis.lme import ShapeFunctions
from lmesim.core.jit import njit, prange, use_numba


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
#
# The nodal system is a conduction-like scalar form: with the per-entry operators
# ``P_a(p) = [N_a, N_a y_a]`` (q = d + 1 columns) and ``Q_a(p) = w_p [N_a, N_a M_p^-1 y_a]``,
# ``L_ab = delta_ab sum_p w_p N_a - sum_p Q_a . P_b``. It is assembled row-parallel over
# the node -> material-point adjacency, as the kernels of ``lmesim.assembly.pattern`` do,
# but in one fused kernel that also builds the (sorted) node graph and accumulates each
# row in a dense scratch row instead of searching the sorted row for every pair: the
# scipy product ``N^T N`` and the searching row assembly this replaced cost 0.4 s + 1.4 s at
# 1e5 points, this kernel 0.35-0.45 s (docs/performance.md).


@njit(cache=True, parallel=True)
def _moments(offsets, nbr, values, nodes, xp, weight):  # pragma: no cover - compiled
    """Per-entry operators of the nodal system and the per-point ``M_p^-1``.

    offsets: (m+1,), nbr: (nnz,), values: (nnz,), nodes: (n, d), xp: (m, d), weight: (m,).
    Returns ``trial`` (nnz, d+1) = ``[N_a, N_a y_a]`` with ``y_a = x_a - x_p``, ``test``
    (nnz, d+1) = ``w_p [N_a, N_a M_p^-1 y_a]`` (so that ``trial_a . diag(1, M_p^-1) trial_b
    w_p = test_a . trial_b``) and ``minv`` (m, d, d), ``M_p = sum_a N_a y_a (x) y_a``.
    """
    m = offsets.shape[0] - 1
    d = nodes.shape[1]
    trial = np.empty((nbr.shape[0], d + 1))
    test = np.empty((nbr.shape[0], d + 1))
    minv = np.empty((m, d, d))
    for p in prange(m):
        o0, o1 = offsets[p], offsets[p + 1]
        M = np.zeros((d, d))
        for e in range(o0, o1):
            trial[e, 0] = values[e]
            for i in range(d):
                yi = nodes[nbr[e], i] - xp[p, i]
                trial[e, 1 + i] = values[e] * yi
                for j in range(d):
                    M[i, j] += values[e] * yi * (nodes[nbr[e], j] - xp[p, j])
        mi = np.linalg.inv(M)
        minv[p] = mi
        w = weight[p]
        for e in range(o0, o1):
            test[e, 0] = w * values[e]
            for i in range(d):
                s = 0.0
                for j in range(d):
                    s += mi[i, j] * trial[e, 1 + j]
                test[e, 1 + i] = w * s
    return trial, test, minv


@njit(cache=True, parallel=True)
def _assemble_system(offsets, nbr, values, weight, trial, test, node_ptr, node_points, node_entries,
                     n):  # pragma: no cover - compiled
    """CSR ``(indptr, indices, data)`` of ``L`` with sorted rows, parallel over blocks of rows.

    Pass 1 counts the nodes that share a material point with each row's node; pass 2
    accumulates ``L_ab = w_p N_a d_ab - test_a . trial_b`` into a dense scratch row indexed
    by the column (no search in the sorted row), then gathers it. Each block of rows owns
    a marker and a scratch array of n, so there are no write races.
    """
    nblocks = min(n, 256)
    counts = np.zeros(n, dtype=np.int64)
    q = trial.shape[1]
    for blk in prange(nblocks):
        mark = np.full(n, -1, dtype=np.int64)
        for a in range(blk * n // nblocks, (blk + 1) * n // nblocks):
            c = 0
            for t in range(node_ptr[a], node_ptr[a + 1]):
                p = node_points[t]
                for e in range(offsets[p], offsets[p + 1]):
                    b = nbr[e]
                    if mark[b] != a:
                        mark[b] = a
                        c += 1
            counts[a] = c
    indptr = np.zeros(n + 1, dtype=np.int64)
    for a in range(n):
        indptr[a + 1] = indptr[a] + counts[a]
    indices = np.empty(indptr[n], dtype=np.int64)
    data = np.empty(indptr[n])
    for blk in prange(nblocks):
        mark = np.full(n, -1, dtype=np.int64)
        acc = np.zeros(n)
        for a in range(blk * n // nblocks, (blk + 1) * n // nblocks):
            c = indptr[a]
            mass = 0.0
            for t in range(node_ptr[a], node_ptr[a + 1]):
                p = node_points[t]
                ea = node_entries[t]
                mass += weight[p] * values[ea]
                for e in range(offsets[p], offsets[p + 1]):
                    b = nbr[e]
                    v = 0.0
                    for k in range(q):
                        v -= test[ea, k] * trial[e, k]
                    if mark[b] != a:
                        mark[b] = a
                        acc[b] = v
                        indices[c] = b
                        c += 1
                    else:
                        acc[b] += v
            acc[a] += mass
            row = indices[indptr[a]:indptr[a + 1]]
            row.sort()
            for t in range(indptr[a], indptr[a + 1]):
                data[t] = acc[indices[t]]
    return indptr, indices, data


@njit(cache=True, parallel=True)
def _apply_correction(offsets, nbr, values, grads, nodes, xp, minv, xi):  # pragma: no cover - compiled
    """``G_a = grad N_a + N_a [xi_a - xibar_p - D_p y_a]``, ``D_p = (sum_a N_a xi_a (x) y_a) M_p^-1``.

    Parallel over points; returns (nnz, d).
    """
    out = np.empty_like(grads)
    d = nodes.shape[1]
    for p in prange(offsets.shape[0] - 1):
        o0, o1 = offsets[p], offsets[p + 1]
        xbar = np.zeros(d)
        S = np.zeros((d, d))
        for e in range(o0, o1):
            a = nbr[e]
            for i in range(d):
                xbar[i] += values[e] * xi[a, i]
                for j in range(d):
                    S[i, j] += values[e] * xi[a, i] * (nodes[a, j] - xp[p, j])
        D = np.zeros((d, d))
        for i in range(d):
            for j in range(d):
                for k in range(d):
                    D[i, j] += S[i, k] * minv[p, k, j]
        for e in range(o0, o1):
            a = nbr[e]
            for i in range(d):
                dy = 0.0
                for j in range(d):
                    dy += D[i, j] * (nodes[a, j] - xp[p, j])
                out[e, i] = grads[e, i] + values[e] * (xi[a, i] - xbar[i] - dy)
    return out


def consistency_system(
    sf: ShapeFunctions, nodes: np.ndarray, points: np.ndarray, weight: np.ndarray,
) -> tuple[sp.csr_matrix, np.ndarray]:
    """The nodal matrix ``L`` (n, n) of the symmetric correction and ``M_p^-1`` (m, d, d).

    ``L_ab = sum_p w_p [N_a d_ab - N_a N_b (1 + y_a . M_p^-1 y_b)]`` (m^d), assembled
    row-parallel as a scalar form with the operators ``[N_a, N_a y_a]``.

    Parameters
    ----------
    sf : shape functions at the m material points
    nodes : (n, d) node positions, metres
    points : (m, d) material points, metres
    weight : (m,) material-point weights
    """
    n = sf.n_nodes
    nodes = np.ascontiguousarray(nodes, dtype=float)
    points = np.ascontiguousarray(points, dtype=float)
    weight = np.ascontiguousarray(weight, dtype=float)
    if use_numba(sf.indices.size):
        moments, adjacency, assemble = _moments, graph.node_adjacency, _assemble_system
    else:  # small: the numpy twins (no numba start-up)
        moments, adjacency = correction_numpy.moments, numpy_kernels.node_adjacency
        assemble = correction_numpy.assemble_system
    trial, test, minv = moments(sf.offsets, sf.indices, sf.values, nodes, points, weight)
    node_ptr, node_points, node_entries = adjacency(sf.offsets, sf.indices, n)
    indptr, indices, data = assemble(sf.offsets, sf.indices, sf.values, weight, trial, test, node_ptr,
                                     node_points, node_entries, n)
    return sp.csr_matrix((data, indices, indptr), shape=(n, n)), minv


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
    nodes = np.ascontiguousarray(nodes, dtype=float)
    points = np.ascontiguousarray(points, dtype=float)
    defect = integration_defect(sf, sf.grads, weight, boundary, boundary_weight, boundary_normal, hoop_radius)
    L, minv = consistency_system(sf, nodes, points, weight)
    xi = _solve_consistency(L, defect, nodes)
    apply = _apply_correction if use_numba(sf.indices.size) else correction_numpy.apply_correction
    return apply(sf.offsets, sf.indices, sf.values, sf.grads, nodes, points, minv, np.ascontiguousarray(xi))


def _solve_consistency(L: sp.csr_matrix, defect: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """``xi`` (n, d) with ``L xi = defect`` in range(L) (shifted LU, iterative refinement)."""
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
    return xi
