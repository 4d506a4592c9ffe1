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
from numba import njit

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

    @property
    def nnz(self) -> int:
        return self.indices.size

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


@njit(cache=True)
def assemble_scalar_form(indptr, indices, offsets, nbr, test_op, trial_op, coef):  # pragma: no cover
    """``K_ab = sum_p sum_kl test_op[a,k] coef[p,k,l] trial_op[b,l]`` into pattern data.

    test_op, trial_op: (nnz, q) per CSR entry (q = d for gradients, 1 for values);
    coef: (m, q, q) including the material-point weight. Returns data (pattern nnz,).
    """
    data = np.zeros(indices.shape[0])
    m = offsets.shape[0] - 1
    q = test_op.shape[1]
    for p in range(m):
        o0 = offsets[p]
        o1 = offsets[p + 1]
        for ea in range(o0, o1):
            row = nbr[ea]
            for eb in range(o0, o1):
                s = 0.0
                for k in range(q):
                    t = test_op[ea, k]
                    if t == 0.0:
                        continue
                    for l in range(q):
                        s += t * coef[p, k, l] * trial_op[eb, l]
                pos = _position(indptr, indices, row, nbr[eb])
                data[pos] += s
    return data


@njit(cache=True)
def assemble_vector_form(indptr, indices, offsets, nbr, test_grad, trial_grad, test_hoop,
                         trial_hoop, tangent):  # pragma: no cover - compiled
    """Tangent of a displacement-gradient energy into pattern data (ncomp = d).

    ``K_(a i)(b j) = sum_p dF_mn/du_ai A_p[m,n,r,s] dF_rs/du_bj`` with
    ``dF_iK/du_ai = G_aK`` (i, K < d) and, axisymmetric, ``dF_22/du_a0 = N_a / r``.

    test_grad, trial_grad: (nnz, d); test_hoop, trial_hoop: (nnz,) N_a/r or 0;
    tangent: (m, 3, 3, 3, 3) weighted by the material-point weight.
    """
    data = np.zeros(indices.shape[0])
    m = offsets.shape[0] - 1
    d = test_grad.shape[1]
    for p in range(m):
        o0 = offsets[p]
        o1 = offsets[p + 1]
        for ea in range(o0, o1):
            a = nbr[ea]
            for i in range(d):
                row = a * d + i
                for eb in range(o0, o1):
                    b = nbr[eb]
                    for j in range(d):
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
                        pos = _position(indptr, indices, row, b * d + j)
                        data[pos] += s
    return data
