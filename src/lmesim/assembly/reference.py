"""Serial reference kernels of the assembly: each entry found by a binary search in its sorted row.

They were the assembly before the O(1) scatter of :mod:`lmesim.assembly.scatter` and are
kept, independent of it (no column map, no adjacency, no contraction), as the reference
of the tests. Same forms as the kernels of :mod:`lmesim.assembly.scatter`, with single-field
arguments for the scalar and vector ones (stride = ncomp, offset 0).
"""

from __future__ import annotations

import numpy as np

from lmesim.core.jit import njit


@njit(cache=True, inline="always")
def _position(indptr, indices, row, col):  # pragma: no cover - compiled
    lo = indptr[row]
    hi = indptr[row + 1] - 1
    while lo <= hi:
        mid = (lo + hi) // 2
        v = indices[mid]
        if v < col:
            lo = mid + 1
        elif v > col:
            hi = mid - 1
        else:
            return mid
    return -1


@njit(cache=True, inline="always")
def _scalar_pair(test_op, trial_op, coef, p, ea, eb):  # pragma: no cover - compiled
    s = 0.0
    for k in range(test_op.shape[1]):
        t = test_op[ea, k]
        if t == 0.0:
            continue
        for l in range(test_op.shape[1]):
            s += t * coef[p, k, l] * trial_op[eb, l]
    return s


@njit(cache=True, inline="always")
def _vector_pair(test_grad, trial_grad, test_hoop, trial_hoop, tangent, p, ea, eb, i, j):  # pragma: no cover
    d = test_grad.shape[1]
    s = 0.0
    for kk in range(d):
        ga = test_grad[ea, kk]
        for ll in range(d):
            s += ga * tangent[p, i, kk, j, ll] * trial_grad[eb, ll]
        if j == 0:
            s += ga * tangent[p, i, kk, 2, 2] * trial_hoop[eb]
    if i == 0:
        for ll in range(d):
            s += test_hoop[ea] * tangent[p, 2, 2, j, ll] * trial_grad[eb, ll]
        if j == 0:
            s += test_hoop[ea] * tangent[p, 2, 2, 2, 2] * trial_hoop[eb]
    return s


@njit(cache=True, inline="always")
def _scalar_row(data, indptr, indices, offsets, nbr, test_op, trial_op, coef, p, ea, stride,
                off):  # pragma: no cover - compiled
    """Add point p's contributions to the row of node nbr[ea] (dof nbr[ea] * stride + off)."""
    row = nbr[ea] * stride + off
    for eb in range(offsets[p], offsets[p + 1]):
        data[_position(indptr, indices, row, nbr[eb] * stride + off)] += _scalar_pair(test_op, trial_op, coef, p,
                                                                                      ea, eb)


@njit(cache=True, inline="always")
def _vector_rows(data, indptr, indices, offsets, nbr, test_grad, trial_grad, test_hoop, trial_hoop, tangent, p,
                 ea, stride, off):  # pragma: no cover - compiled
    """Add point p's contributions to the d rows of node nbr[ea] (dofs nbr[ea] * stride + off + i)."""
    d = test_grad.shape[1]
    a = nbr[ea]
    for i in range(d):
        for eb in range(offsets[p], offsets[p + 1]):
            # the d columns of node b are contiguous in the sorted (Kronecker) row
            pos = _position(indptr, indices, a * stride + off + i, nbr[eb] * stride + off)
            for j in range(d):
                data[pos + j] += _vector_pair(test_grad, trial_grad, test_hoop, trial_hoop, tangent, p, ea, eb, i, j)


@njit(cache=True)
def assemble_scalar_form(indptr, indices, offsets, nbr, test_op, trial_op, coef):  # pragma: no cover
    """``K_ab = sum_p sum_kl test_op[a,k] coef[p,k,l] trial_op[b,l]`` into pattern data (serial).

    test_op, trial_op: (nnz, q) per CSR entry (q = d for gradients, 1 for values);
    coef: (m, q, q) including the material-point weight. Returns data (pattern nnz,).
    """
    data = np.zeros(indices.shape[0])
    for p in range(offsets.shape[0] - 1):
        for ea in range(offsets[p], offsets[p + 1]):
            _scalar_row(data, indptr, indices, offsets, nbr, test_op, trial_op, coef, p, ea, 1, 0)
    return data


@njit(cache=True)
def assemble_vector_form(indptr, indices, offsets, nbr, test_grad, trial_grad, test_hoop,
                         trial_hoop, tangent):  # pragma: no cover - compiled
    """Tangent of a displacement-gradient energy into pattern data (ncomp = d), serial.

    ``K_(a i)(b j) = sum_p dF_mn/du_ai A_p[m,n,r,s] dF_rs/du_bj`` with
    ``dF_iK/du_ai = G_aK`` (i, K < d) and, axisymmetric, ``dF_22/du_a0 = N_a / r``.

    test_grad, trial_grad: (nnz, d); test_hoop, trial_hoop: (nnz,) N_a/r or 0;
    tangent: (m, 3, 3, 3, 3) weighted by the material-point weight.
    """
    data = np.zeros(indices.shape[0])
    for p in range(offsets.shape[0] - 1):
        for ea in range(offsets[p], offsets[p + 1]):
            _vector_rows(data, indptr, indices, offsets, nbr, test_grad, trial_grad, test_hoop, trial_hoop, tangent,
                         p, ea, test_grad.shape[1], 0)
    return data


@njit(cache=True, inline="always")
def _mixed_value(grad, hoop, scalar_op, coef, p, ev, es, i):  # pragma: no cover - compiled
    """``sum_l [sum_k G[ev,k] coef[p,i,k,l] + [i = 0] hoop[ev] coef[p,2,2,l]] scalar_op[es,l]``."""
    d = grad.shape[1]
    s = 0.0
    for ll in range(scalar_op.shape[1]):
        c = 0.0
        for k in range(d):
            c += grad[ev, k] * coef[p, i, k, ll]
        if i == 0:
            c += hoop[ev] * coef[p, 2, 2, ll]
        s += c * scalar_op[es, ll]
    return s


@njit(cache=True, inline="always")
def _mixed_rows(data, indptr, indices, offsets, nbr, grad, hoop, scalar_op, coef, p, ea, stride, off_v,
                off_s):  # pragma: no cover - compiled
    """Point p's entries in the rows of node nbr[ea]: its d vector rows (u-T) and its scalar row (T-u)."""
    d = grad.shape[1]
    a = nbr[ea]
    for eb in range(offsets[p], offsets[p + 1]):
        b = nbr[eb]
        for i in range(d):
            data[_position(indptr, indices, a * stride + off_v + i, b * stride + off_s)] += _mixed_value(
                grad, hoop, scalar_op, coef, p, ea, eb, i)
        pos = _position(indptr, indices, a * stride + off_s, b * stride + off_v)
        for j in range(d):
            data[pos + j] += _mixed_value(grad, hoop, scalar_op, coef, p, eb, ea, j)


@njit(cache=True)
def assemble_mixed_form(indptr, indices, offsets, nbr, grad, hoop, scalar_op, coef, stride, off_v,
                        off_s):  # pragma: no cover - compiled
    """The vector x scalar block and its transpose into pattern data (serial reference)."""
    data = np.zeros(indices.shape[0])
    for p in range(offsets.shape[0] - 1):
        for ea in range(offsets[p], offsets[p + 1]):
            _mixed_rows(data, indptr, indices, offsets, nbr, grad, hoop, scalar_op, coef, p, ea, stride, off_v, off_s)
    return data
