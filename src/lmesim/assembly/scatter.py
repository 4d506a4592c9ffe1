"""Row-parallel assembly kernels with an O(1) scatter (numba).

Each kernel runs over blocks of nodes in parallel; a node's rows are written only by the
thread that owns the node, through the node -> (material point, CSR entry) adjacency, so
there are no write races. The position of an entry is found in O(1) through a column
map, one per block of rows: for the current node ``a`` it holds, for every node ``b`` of
row ``a`` of the node graph, ``b``'s rank in that row. Every dof row of node ``a`` has
the same node columns (the pattern is the node graph expanded by the stride), so the
entry of dof row ``R`` and dof column ``b * s + c`` is ``indptr[R] + s * rank(b) + c``.
The map is only read for nodes of the current row, which it has just written, so it
needs no clearing between rows. It costs n int32 per block (transient); precomputed positions
per (point, pair) would cost ``sum_p k_p^2`` integers (1.6e8 bytes at 1e5 points, about
20 times the pattern; docs/performance.md compares the two).

The operators are contracted with the coefficient once per (point, test entry), so the
inner loop over trial entries is a short dot product: ``q`` multiplications for a scalar
form, ``d^2 (d + h)`` for a vector one (``h = 1`` with hoop terms, else 0).
"""

from __future__ import annotations

import numpy as np

from lmesim.core.jit import njit, prange

_BLOCKS = 64


@njit(cache=True, inline="always")
def _fill_map(colmap, indptr, indices, row, stride):  # pragma: no cover - compiled
    """Ranks of the node columns of dof row ``row`` in ``colmap``; returns the row's start."""
    start = indptr[row]
    for j in range((indptr[row + 1] - start) // stride):
        colmap[indices[start + stride * j] // stride] = j
    return start


@njit(cache=True, parallel=True)
def scatter_scalar(indptr, indices, offsets, nbr, node_ptr, node_points, node_entries, test_op, trial_op, coef,
                   stride, off):  # pragma: no cover - compiled
    """``K_ab = sum_p sum_kl test_op[a,k] coef[p,k,l] trial_op[b,l]`` into the dofs ``a * stride + off``.

    test_op, trial_op : (nnz, q); coef : (m, q, q) weights included. Returns data (pattern nnz,).
    """
    n = node_ptr.shape[0] - 1
    q = test_op.shape[1]
    data = np.zeros(indices.shape[0])
    nblocks = max(1, min(n, _BLOCKS))
    for blk in prange(nblocks):
        colmap = np.empty(indptr.shape[0] // stride + 1, dtype=np.int32)
        c = np.empty(q)
        for a in range(blk * n // nblocks, (blk + 1) * n // nblocks):
            row = a * stride + off
            start = _fill_map(colmap, indptr, indices, row, stride)
            for t in range(node_ptr[a], node_ptr[a + 1]):
                p = node_points[t]
                ea = node_entries[t]
                for l in range(q):
                    s = 0.0
                    for k in range(q):
                        s += test_op[ea, k] * coef[p, k, l]
                    c[l] = s
                _dot_row(data, c, trial_op, colmap, nbr, start + off, stride, offsets[p], offsets[p + 1])
    return data


@njit(cache=True, inline="always")
def _dot_row(data, c, trial_op, colmap, nbr, base, stride, e0, e1):  # pragma: no cover - compiled
    """``data[base + stride rank(b)] += c . trial_op[eb]`` over the trial entries ``e0:e1``.

    Unrolled for q = 1 (values), 2 (2D gradients) and 3 ([N, grad N] in 2D, 3D gradients):
    the generic loop over a runtime q costs about 1.3-2x as much.
    """
    q = c.shape[0]
    if q == 1:
        c0 = c[0]
        for eb in range(e0, e1):
            data[base + stride * colmap[nbr[eb]]] += c0 * trial_op[eb, 0]
    elif q == 2:
        c0, c1 = c[0], c[1]
        for eb in range(e0, e1):
            data[base + stride * colmap[nbr[eb]]] += c0 * trial_op[eb, 0] + c1 * trial_op[eb, 1]
    elif q == 3:
        c0, c1, c2 = c[0], c[1], c[2]
        for eb in range(e0, e1):
            data[base + stride * colmap[nbr[eb]]] += c0 * trial_op[eb, 0] + c1 * trial_op[eb, 1] + c2 * trial_op[eb, 2]
    else:
        for eb in range(e0, e1):
            s = 0.0
            for l in range(q):
                s += c[l] * trial_op[eb, l]
            data[base + stride * colmap[nbr[eb]]] += s


@njit(cache=True, parallel=True)
def scatter_isotropic(indptr, indices, offsets, nbr, node_ptr, node_points, node_entries, test_op, trial_op, coef,
                      stride, off):  # pragma: no cover - compiled
    """``K_ab = sum_p coef[p] test_op[a] . trial_op[b]`` (a scalar coefficient (m,): isotropic conduction)."""
    n = node_ptr.shape[0] - 1
    q = test_op.shape[1]
    data = np.zeros(indices.shape[0])
    nblocks = max(1, min(n, _BLOCKS))
    for blk in prange(nblocks):
        colmap = np.empty(indptr.shape[0] // stride + 1, dtype=np.int32)
        c = np.empty(q)
        for a in range(blk * n // nblocks, (blk + 1) * n // nblocks):
            row = a * stride + off
            start = _fill_map(colmap, indptr, indices, row, stride)
            for t in range(node_ptr[a], node_ptr[a + 1]):
                p = node_points[t]
                ea = node_entries[t]
                for k in range(q):
                    c[k] = coef[p] * test_op[ea, k]
                _dot_row(data, c, trial_op, colmap, nbr, start + off, stride, offsets[p], offsets[p + 1])
    return data


@njit(cache=True, parallel=True)
def scatter_vector(indptr, indices, offsets, nbr, node_ptr, node_points, node_entries, test_grad, trial_grad,
                   test_hoop, trial_hoop, tangent, hoop, stride, off):  # pragma: no cover - compiled
    """The tangent of a displacement-gradient energy into the d dofs ``a * stride + off + i``.

    ``K_(a i)(b j) = sum_p dF_mn/du_ai A_p[m,n,r,s] dF_rs/du_bj`` with ``dF_iK/du_ai = G_aK``
    and, when ``hoop``, ``dF_22/du_a0 = N_a / r``. Per (point, test entry) the tangent is
    contracted with the test side into ``C[i, j, l]`` (l < d: trial gradient, l = d: trial hoop).
    """
    n = node_ptr.shape[0] - 1
    d = test_grad.shape[1]
    h = 1 if hoop else 0
    data = np.zeros(indices.shape[0])
    nblocks = max(1, min(n, _BLOCKS))
    for blk in prange(nblocks):
        colmap = np.empty(indptr.shape[0] // stride + 1, dtype=np.int32)
        C = np.zeros((d, d, d + 1))
        starts = np.empty(d, dtype=np.int64)
        for a in range(blk * n // nblocks, (blk + 1) * n // nblocks):
            _fill_map(colmap, indptr, indices, a * stride + off, stride)
            for i in range(d):
                starts[i] = indptr[a * stride + off + i] + off
            for t in range(node_ptr[a], node_ptr[a + 1]):
                p = node_points[t]
                ea = node_entries[t]
                for i in range(d):
                    for j in range(d):
                        for l in range(d):
                            s = 0.0
                            for k in range(d):
                                s += test_grad[ea, k] * tangent[p, i, k, j, l]
                            if h == 1 and i == 0:
                                s += test_hoop[ea] * tangent[p, 2, 2, j, l]
                            C[i, j, l] = s
                    if h == 1:
                        s = 0.0
                        for k in range(d):
                            s += test_grad[ea, k] * tangent[p, i, k, 2, 2]
                        if i == 0:
                            s += test_hoop[ea] * tangent[p, 2, 2, 2, 2]
                        C[i, 0, d] = s
                if d == 2:
                    _vector_pairs_2d(data, C, starts[0], starts[1], colmap, nbr, trial_grad, trial_hoop, h, stride,
                                     offsets[p], offsets[p + 1])
                    continue
                for eb in range(offsets[p], offsets[p + 1]):
                    col = stride * colmap[nbr[eb]]
                    for i in range(d):
                        for j in range(d):
                            s = 0.0
                            for l in range(d):
                                s += C[i, j, l] * trial_grad[eb, l]
                            if h == 1 and j == 0:
                                s += C[i, 0, d] * trial_hoop[eb]
                            data[starts[i] + col + j] += s
    return data


@njit(cache=True, inline="always")
def _vector_pairs_2d(data, C, s0, s1, colmap, nbr, trial_grad, trial_hoop, h, stride, e0,
                     e1):  # pragma: no cover - compiled
    """The 2 x 2 blocks of one (point, test entry) over the trial entries ``e0:e1``, unrolled.

    With ``C`` in scalars the loop is a few multiply-adds per block: the generic loops over
    runtime d cost about twice as much (docs/performance.md).
    """
    c000, c001, c002 = C[0, 0, 0], C[0, 0, 1], C[0, 0, 2]
    c010, c011 = C[0, 1, 0], C[0, 1, 1]
    c100, c101, c102 = C[1, 0, 0], C[1, 0, 1], C[1, 0, 2]
    c110, c111 = C[1, 1, 0], C[1, 1, 1]
    for eb in range(e0, e1):
        col = stride * colmap[nbr[eb]]
        g0 = trial_grad[eb, 0]
        g1 = trial_grad[eb, 1]
        k00 = c000 * g0 + c001 * g1
        k10 = c100 * g0 + c101 * g1
        if h == 1:
            k00 += c002 * trial_hoop[eb]
            k10 += c102 * trial_hoop[eb]
        data[s0 + col] += k00
        data[s0 + col + 1] += c010 * g0 + c011 * g1
        data[s1 + col] += k10
        data[s1 + col + 1] += c110 * g0 + c111 * g1


@njit(cache=True, parallel=True)
def scatter_mixed(indptr, indices, offsets, nbr, node_ptr, node_points, node_entries, grad, hoop, scalar_op, coef,
                  stride, off_v, off_s):  # pragma: no cover - compiled
    """The vector x scalar block ``K_(a i)(b)`` and its transpose ``K_(a)(b j)`` in node a's rows.

    ``K_(a i)(b) = sum_p sum_l [sum_k G_a,k coef[p,i,k,l] + [i = 0] hoop_a coef[p,2,2,l]] S_b,l``.
    Per (point, entry ea) two contractions: ``V[i, l]`` (vector test side, for the u-T row)
    and ``E[j, k]`` (scalar side, for the T-u row: ``K_(a)(b j) = sum_k G_b,k E[j, k] +
    [j = 0] hoop_b E[0, d]``).
    """
    n = node_ptr.shape[0] - 1
    d = grad.shape[1]
    q = scalar_op.shape[1]
    data = np.zeros(indices.shape[0])
    nblocks = max(1, min(n, _BLOCKS))
    for blk in prange(nblocks):
        colmap = np.empty(indptr.shape[0] // stride + 1, dtype=np.int32)
        V = np.empty((d, q))
        E = np.empty((d, d + 1))
        starts = np.empty(d, dtype=np.int64)
        for a in range(blk * n // nblocks, (blk + 1) * n // nblocks):
            _fill_map(colmap, indptr, indices, a * stride + off_v, stride)
            for i in range(d):
                starts[i] = indptr[a * stride + off_v + i] + off_s
            start_s = indptr[a * stride + off_s] + off_v
            for t in range(node_ptr[a], node_ptr[a + 1]):
                p = node_points[t]
                ea = node_entries[t]
                for i in range(d):
                    for l in range(q):
                        s = 0.0
                        for k in range(d):
                            s += grad[ea, k] * coef[p, i, k, l]
                        if i == 0:
                            s += hoop[ea] * coef[p, 2, 2, l]
                        V[i, l] = s
                    for k in range(d):
                        s = 0.0
                        for l in range(q):
                            s += coef[p, i, k, l] * scalar_op[ea, l]
                        E[i, k] = s
                s = 0.0
                for l in range(q):
                    s += coef[p, 2, 2, l] * scalar_op[ea, l]
                E[0, d] = s
                if d == 2 and q == 1:
                    _mixed_pairs_2d(data, V, E, starts[0], starts[1], start_s, colmap, nbr, grad, hoop, scalar_op,
                                    stride, offsets[p], offsets[p + 1])
                    continue
                for eb in range(offsets[p], offsets[p + 1]):
                    col = stride * colmap[nbr[eb]]
                    for i in range(d):
                        s = 0.0
                        for l in range(q):
                            s += V[i, l] * scalar_op[eb, l]
                        data[starts[i] + col] += s
                    for j in range(d):
                        s = 0.0
                        for k in range(d):
                            s += grad[eb, k] * E[j, k]
                        if j == 0:
                            s += hoop[eb] * E[0, d]
                        data[start_s + col + j] += s
    return data


@njit(cache=True, inline="always")
def _mixed_pairs_2d(data, V, E, s0, s1, start_s, colmap, nbr, grad, hoop, scalar_op, stride, e0,
                    e1):  # pragma: no cover - compiled
    """The 2D u-T and T-u entries of one (point, entry) with a value-only scalar side (q = 1), unrolled."""
    v0, v1 = V[0, 0], V[1, 0]
    e00, e01, e0h = E[0, 0], E[0, 1], E[0, 2]
    e10, e11 = E[1, 0], E[1, 1]
    for eb in range(e0, e1):
        col = stride * colmap[nbr[eb]]
        sv = scalar_op[eb, 0]
        data[s0 + col] += v0 * sv
        data[s1 + col] += v1 * sv
        g0 = grad[eb, 0]
        g1 = grad[eb, 1]
        data[start_s + col] += g0 * e00 + g1 * e01 + hoop[eb] * e0h
        data[start_s + col + 1] += g0 * e10 + g1 * e11


@njit(cache=True)
def scatter_point_stress(offsets, indices, test_grads, hoop, P, weight, n_nodes, d,
                         axisymmetric):  # pragma: no cover - compiled
    """Nodal forces (n_nodes, d) ``sum_p w_p [P_iK G_aK + (axisymmetric, i = 0) P_33 N_a / R]``
    from the point stresses P (m, 3, 3) through the points' CSR entries (offsets (m + 1,),
    indices (nnz,)), test gradients (nnz, d) and hoop factors (nnz,): eq. 2.69a. Serial: one
    pass over the entries, a few flops each (the numpy twin builds (nnz, d) temporaries)."""
    out = np.zeros((n_nodes, d))
    for p in range(offsets.size - 1):
        w = weight[p]
        for e in range(offsets[p], offsets[p + 1]):
            a = indices[e]
            for i in range(d):
                s = 0.0
                for k in range(d):
                    s += P[p, i, k] * test_grads[e, k]
                out[a, i] += w * s
            if axisymmetric:
                out[a, 0] += w * P[p, 2, 2] * hoop[e]
    return out
