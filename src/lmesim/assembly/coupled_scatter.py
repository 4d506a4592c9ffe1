"""The whole 2D coupled (u, T) tangent block in one row-parallel pass (numba).

The coupled tangent of a 2D body (planar or axisymmetric, stride 3: ``u_0, u_1, T``) is the
sum of three forms of :mod:`lmesim.assembly.scatter`: the vector form (u-u, with hoop terms),
the mixed form (u-T and its transpose) and the scalar form (T-T on ``[N, G]``). Called one
after the other they walk the same node -> (point, entry) adjacency three times and write
three full data arrays that are then summed (35 + 24 + 15 ms at 1e4 unknowns). Here each
(node, point, test entry) contracts the three coefficients once and writes the 3 x 3 block
of every trial node in one sweep, with the same arithmetic per entry as the three kernels
(so the sum agrees with theirs to round-off). The row-parallel scheme, the column map and
its O(1) positions are those of :mod:`lmesim.assembly.scatter`.
"""

from __future__ import annotations

import numpy as np

from lmesim.assembly.scatter import _BLOCKS, _fill_map
from lmesim.core.jit import njit, prange


@njit(cache=True, parallel=True)
def scatter_coupled_2d(indptr, indices, offsets, nbr, node_ptr, node_points, node_entries, grad, hoop, values,
                       uu, ut, tt, has_hoop):  # pragma: no cover - compiled
    """The coupled 2D tangent data (nnz,) of ``K = [[uu, ut], [ut^T, tt]]`` (stride 3, u at 0, T at 2).

    grad : (nnz, 2) G_a; hoop : (nnz,) N_a / r (axisymmetric) or zeros; values : (nnz,) N_a;
    uu : (m, 3, 3, 3, 3) ``w dP/dF``; ut : (m, 3, 3) ``w dP/dT``; tt : (m, 3, 3) the T-T
    coefficient on ``[N, G_0, G_1]`` (weights included); has_hoop : axisymmetric terms on.
    """
    n = node_ptr.shape[0] - 1
    h = 1 if has_hoop else 0
    data = np.zeros(indices.shape[0])
    nblocks = max(1, min(n, _BLOCKS))
    for blk in prange(nblocks):
        colmap = np.empty(indptr.shape[0] // 3 + 1, dtype=np.int32)
        C = np.zeros((2, 2, 3))
        for a in range(blk * n // nblocks, (blk + 1) * n // nblocks):
            _fill_map(colmap, indptr, indices, a * 3, 3)
            s0 = indptr[a * 3]
            s1 = indptr[a * 3 + 1]
            sT = indptr[a * 3 + 2]
            for t in range(node_ptr[a], node_ptr[a + 1]):
                p = node_points[t]
                ea = node_entries[t]
                ga0 = grad[ea, 0]
                ga1 = grad[ea, 1]
                ha = hoop[ea]
                na = values[ea]
                # u-u: C[i, j, l] = sum_k G_a,k uu[p, i, k, j, l] (+ hoop), l = 2: the trial hoop
                for i in range(2):
                    for j in range(2):
                        for l in range(2):
                            s = ga0 * uu[p, i, 0, j, l] + ga1 * uu[p, i, 1, j, l]
                            if h == 1 and i == 0:
                                s += ha * uu[p, 2, 2, j, l]
                            C[i, j, l] = s
                    if h == 1:
                        s = ga0 * uu[p, i, 0, 2, 2] + ga1 * uu[p, i, 1, 2, 2]
                        if i == 0:
                            s += ha * uu[p, 2, 2, 2, 2]
                        C[i, 0, 2] = s
                # u-T row: V_i = sum_k G_a,k ut[p, i, k] (+ hoop); T-u row: E[j, k] = ut[p, j, k] N_a
                v0 = ga0 * ut[p, 0, 0] + ga1 * ut[p, 0, 1] + ha * ut[p, 2, 2]
                v1 = ga0 * ut[p, 1, 0] + ga1 * ut[p, 1, 1]
                e00 = ut[p, 0, 0] * na
                e01 = ut[p, 0, 1] * na
                e0h = ut[p, 2, 2] * na
                e10 = ut[p, 1, 0] * na
                e11 = ut[p, 1, 1] * na
                # T-T: c_l = sum_k [N_a, G_a]_k tt[p, k, l]
                c0 = na * tt[p, 0, 0] + ga0 * tt[p, 1, 0] + ga1 * tt[p, 2, 0]
                c1 = na * tt[p, 0, 1] + ga0 * tt[p, 1, 1] + ga1 * tt[p, 2, 1]
                c2 = na * tt[p, 0, 2] + ga0 * tt[p, 1, 2] + ga1 * tt[p, 2, 2]
                c000, c001, c002 = C[0, 0, 0], C[0, 0, 1], C[0, 0, 2]
                c010, c011 = C[0, 1, 0], C[0, 1, 1]
                c100, c101, c102 = C[1, 0, 0], C[1, 0, 1], C[1, 0, 2]
                c110, c111 = C[1, 1, 0], C[1, 1, 1]
                for eb in range(offsets[p], offsets[p + 1]):
                    col = 3 * colmap[nbr[eb]]
                    g0 = grad[eb, 0]
                    g1 = grad[eb, 1]
                    hb = hoop[eb]
                    nb = values[eb]
                    k00 = c000 * g0 + c001 * g1
                    k10 = c100 * g0 + c101 * g1
                    if h == 1:
                        k00 += c002 * hb
                        k10 += c102 * hb
                    data[s0 + col] += k00
                    data[s0 + col + 1] += c010 * g0 + c011 * g1
                    data[s0 + col + 2] += v0 * nb
                    data[s1 + col] += k10
                    data[s1 + col + 1] += c110 * g0 + c111 * g1
                    data[s1 + col + 2] += v1 * nb
                    data[sT + col] += g0 * e00 + g1 * e01 + hb * e0h
                    data[sT + col + 1] += g0 * e10 + g1 * e11
                    data[sT + col + 2] += c0 * nb + c1 * g0 + c2 * g1
    return data
