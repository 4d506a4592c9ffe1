"""Sparse assembly over material points into a sparsity pattern computed once.

Degrees of freedom are numbered node-major: dof ``a * ncomp + i`` is component
``i`` of node ``a``. The pattern couples every pair of nodes that share a
material point; it is built once (scipy) and each assembly fills its ``data``
array through a binary search in the (sorted) row, so no per-pair index map is
stored (it would cost ``m k^2`` integers).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit, prange

from lmesim.basis.lme import ShapeFunctions


class SparsityPattern:
    """CSR pattern of an ``(n ncomp) x (n ncomp)`` matrix coupling neighbours.

    Parameters
    ----------
    sf : shape functions at the material points
    ncomp : unknowns per node (1: temperature; d: displacement)
    """

    def __init__(self, sf: ShapeFunctions, ncomp: int = 1):
        n = sf.n_nodes
        ones = sp.csr_matrix((np.ones(sf.indices.size), sf.indices, sf.offsets),
                             shape=(sf.n_points, n))
        node_graph = (ones.T @ ones).tocsr()
        if ncomp > 1:
            node_graph = sp.kron(node_graph, np.ones((ncomp, ncomp)), format="csr")
        node_graph.sort_indices()
        self.indptr = node_graph.indptr.astype(np.int64)
        self.indices = node_graph.indices.astype(np.int64)
        self.ncomp = ncomp
        self.size = n * ncomp
        # node -> (material point, entry) adjacency, for the race-free row-parallel kernels
        order = np.argsort(sf.indices, kind="stable")
        self.node_ptr = np.concatenate([[0], np.cumsum(np.bincount(sf.indices, minlength=n))]).astype(np.int64)
        self.node_entries = order.astype(np.int64)
        self.node_points = np.repeat(np.arange(sf.n_points, dtype=np.int64), np.diff(sf.offsets))[order]

    @property
    def nnz(self) -> int:
        return self.indices.size

    def scalar_form(self, sf: ShapeFunctions, test_op: np.ndarray, trial_op: np.ndarray,
                    coef: np.ndarray) -> sp.csr_matrix:
        """Assemble ``sum_p test_op[a] . coef[p] trial_op[b]`` (row-parallel kernel)."""
        return self.matrix(assemble_scalar_rows(self.indptr, self.indices, sf.offsets, sf.indices, self.node_ptr,
                                                self.node_points, self.node_entries, test_op, trial_op, coef))

    def vector_form(self, sf: ShapeFunctions, test_grad: np.ndarray, trial_grad: np.ndarray,
                    test_hoop: np.ndarray, trial_hoop: np.ndarray, tangent: np.ndarray) -> sp.csr_matrix:
        """Assemble the tangent of a displacement-gradient energy (row-parallel kernel)."""
        return self.matrix(assemble_vector_rows(self.indptr, self.indices, sf.offsets, sf.indices, self.node_ptr,
                                                self.node_points, self.node_entries, test_grad, trial_grad,
                                                test_hoop, trial_hoop, tangent))

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """A CSR matrix with this pattern and the given ``data`` (nnz,)."""
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))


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
def _scalar_row(data, indptr, indices, offsets, nbr, test_op, trial_op, coef, p, ea):  # pragma: no cover
    """Add point p's contributions to the row of node nbr[ea]."""
    row = nbr[ea]
    for eb in range(offsets[p], offsets[p + 1]):
        data[_position(indptr, indices, row, nbr[eb])] += _scalar_pair(test_op, trial_op, coef, p, ea, eb)


@njit(cache=True, inline="always")
def _vector_rows(data, indptr, indices, offsets, nbr, test_grad, trial_grad, test_hoop, trial_hoop, tangent, p,
                 ea):  # pragma: no cover - compiled
    """Add point p's contributions to the d rows of node nbr[ea]."""
    d = test_grad.shape[1]
    a = nbr[ea]
    for i in range(d):
        for eb in range(offsets[p], offsets[p + 1]):
            # the d columns of node b are contiguous in the sorted (Kronecker) row
            pos = _position(indptr, indices, a * d + i, nbr[eb] * d)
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
            _scalar_row(data, indptr, indices, offsets, nbr, test_op, trial_op, coef, p, ea)
    return data


@njit(cache=True, parallel=True)
def assemble_scalar_rows(indptr, indices, offsets, nbr, node_ptr, node_points, node_entries, test_op, trial_op,
                         coef):  # pragma: no cover - compiled
    """:func:`assemble_scalar_form`, parallel over rows: each thread owns whole rows (no races)."""
    data = np.zeros(indices.shape[0])
    for a in prange(node_ptr.shape[0] - 1):
        for t in range(node_ptr[a], node_ptr[a + 1]):
            _scalar_row(data, indptr, indices, offsets, nbr, test_op, trial_op, coef, node_points[t],
                        node_entries[t])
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
                         p, ea)
    return data


@njit(cache=True, parallel=True)
def assemble_vector_rows(indptr, indices, offsets, nbr, node_ptr, node_points, node_entries, test_grad,
                         trial_grad, test_hoop, trial_hoop, tangent):  # pragma: no cover - compiled
    """:func:`assemble_vector_form`, parallel over nodes: each thread owns the d rows of its nodes."""
    data = np.zeros(indices.shape[0])
    for a in prange(node_ptr.shape[0] - 1):
        for t in range(node_ptr[a], node_ptr[a + 1]):
            _vector_rows(data, indptr, indices, offsets, nbr, test_grad, trial_grad, test_hoop, trial_hoop, tangent,
                         node_points[t], node_entries[t])
    return data
