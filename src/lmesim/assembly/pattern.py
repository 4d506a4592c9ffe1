"""Sparse assembly over material points into a sparsity pattern computed once.

Degrees of freedom follow a :class:`~lmesim.assembly.dofs.DofMap`: node-major, dof
``a * stride + offset + i``. The pattern couples every dof of every pair of nodes that
share a material point; it is built once (scipy) and each assembly fills its ``data``
array through a binary search in the (sorted) row, so no per-pair index map is stored
(it would cost ``m k^2`` integers). Three forms, each a row-parallel numba kernel (each
thread owns whole rows: no write races) with a serial reference:

* scalar x scalar: ``sum_p test_op[a] . coef[p] trial_op[b]`` (conduction, capacity);
* vector x vector: the tangent of a displacement-gradient energy (elasticity, ``dP/dF``);
* vector x scalar: the u-T blocks ``d2W/dF dT`` of the coupled solver, written together
  with their transpose so that the monolithic tangent stays symmetric.

The pattern depends on the shape functions only through their CSR arrays (offsets,
indices, n_nodes), so the basis layer can build its own nodal systems with it.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit, prange

from lmesim.assembly.dofs import DofMap


class SparsityPattern:
    """CSR pattern of a ``size x size`` matrix coupling the dofs of neighbouring nodes.

    Parameters
    ----------
    sf : shape functions at the material points (anything with ``offsets``, ``indices``,
        ``n_nodes`` and ``n_points``: the CSR point -> node adjacency)
    ncomp : unknowns per node (1: temperature; d: displacement), or a :class:`DofMap`
    """

    def __init__(self, sf, ncomp: int | DofMap = 1):
        n = sf.n_nodes
        self.dofmap = ncomp if isinstance(ncomp, DofMap) else DofMap.single(n, int(ncomp))
        ncomp = self.dofmap.stride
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

    def _offset(self, field: str | None, default: int = 0) -> int:
        return default if field is None else self.dofmap.offset(field)

    def scalar_form(self, sf, test_op: np.ndarray, trial_op: np.ndarray, coef: np.ndarray,
                    field: str | None = None) -> sp.csr_matrix:
        """Assemble ``sum_p test_op[a] . coef[p] trial_op[b]`` into the dofs of one scalar ``field``.

        test_op, trial_op : (nnz, q) per CSR entry (q = d for gradients, 1 for values)
        coef : (m, q, q), weights included
        """
        return self.matrix(self.scalar_data(sf, test_op, trial_op, coef, field))

    def scalar_data(self, sf, test_op, trial_op, coef, field: str | None = None) -> np.ndarray:
        """Pattern data (nnz,) of :meth:`scalar_form` (add several forms before building the matrix)."""
        off = self._offset(field)
        return assemble_scalar_rows(self.indptr, self.indices, sf.offsets, sf.indices, self.node_ptr,
                                    self.node_points, self.node_entries, test_op, trial_op, coef,
                                    self.dofmap.stride, off)

    def vector_form(self, sf, test_grad: np.ndarray, trial_grad: np.ndarray, test_hoop: np.ndarray,
                    trial_hoop: np.ndarray, tangent: np.ndarray, field: str | None = None) -> sp.csr_matrix:
        """Assemble the tangent of a displacement-gradient energy into the d dofs of ``field``.

        test_grad, trial_grad : (nnz, d); test_hoop, trial_hoop : (nnz,) N_a/r or zeros;
        tangent : (m, 3, 3, 3, 3) ``d2W/dF dF`` weighted by the material-point weights
        """
        return self.matrix(self.vector_data(sf, test_grad, trial_grad, test_hoop, trial_hoop, tangent, field))

    def vector_data(self, sf, test_grad, trial_grad, test_hoop, trial_hoop, tangent,
                    field: str | None = None) -> np.ndarray:
        """Pattern data (nnz,) of :meth:`vector_form`."""
        return assemble_vector_rows(self.indptr, self.indices, sf.offsets, sf.indices, self.node_ptr,
                                    self.node_points, self.node_entries, test_grad, trial_grad, test_hoop,
                                    trial_hoop, tangent, self.dofmap.stride, self._offset(field))

    def mixed_form(self, sf, grad: np.ndarray, hoop: np.ndarray, scalar_op: np.ndarray, coef: np.ndarray,
                   vector_field: str, scalar_field: str) -> sp.csr_matrix:
        """The vector x scalar block and its transpose (the u-T coupling of the coupled tangent).

        ``K_(a i)(b) = sum_p [sum_k G_a,k coef[p,i,k,l] + [i = 0] (N_a/r) coef[p,2,2,l]] scalar_op[b,l]``
        (sum over l), in the rows of ``vector_field`` and the columns of ``scalar_field``,
        and the same values at the transposed positions. The vector side uses the same
        gradients as the vector form (symmetric correction: one gradient on both sides).

        grad : (nnz, d); hoop : (nnz,) N_a/r or zeros; scalar_op : (nnz, q) (values: q = 1,
        gradients: q = d, or both); coef : (m, 3, 3, q) ``d2W/dF d(T, grad T)``, weighted
        """
        return self.matrix(self.mixed_data(sf, grad, hoop, scalar_op, coef, vector_field, scalar_field))

    def mixed_data(self, sf, grad, hoop, scalar_op, coef, vector_field: str, scalar_field: str) -> np.ndarray:
        """Pattern data (nnz,) of :meth:`mixed_form`."""
        if self.dofmap.components(scalar_field) != 1:
            raise ValueError(f"mixed_form needs a scalar field, {scalar_field!r} has several components")
        return assemble_mixed_rows(self.indptr, self.indices, sf.offsets, sf.indices, self.node_ptr,
                                   self.node_points, self.node_entries, grad, hoop, scalar_op, coef,
                                   self.dofmap.stride, self.dofmap.offset(vector_field),
                                   self.dofmap.offset(scalar_field))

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


@njit(cache=True, parallel=True)
def assemble_scalar_rows(indptr, indices, offsets, nbr, node_ptr, node_points, node_entries, test_op, trial_op,
                         coef, stride=1, off=0):  # pragma: no cover - compiled
    """:func:`assemble_scalar_form`, parallel over rows: each thread owns whole rows (no races)."""
    data = np.zeros(indices.shape[0])
    for a in prange(node_ptr.shape[0] - 1):
        for t in range(node_ptr[a], node_ptr[a + 1]):
            _scalar_row(data, indptr, indices, offsets, nbr, test_op, trial_op, coef, node_points[t],
                        node_entries[t], stride, off)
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


@njit(cache=True, parallel=True)
def assemble_vector_rows(indptr, indices, offsets, nbr, node_ptr, node_points, node_entries, test_grad,
                         trial_grad, test_hoop, trial_hoop, tangent, stride, off):  # pragma: no cover - compiled
    """:func:`assemble_vector_form`, parallel over nodes: each thread owns the d rows of its nodes."""
    data = np.zeros(indices.shape[0])
    for a in prange(node_ptr.shape[0] - 1):
        for t in range(node_ptr[a], node_ptr[a + 1]):
            _vector_rows(data, indptr, indices, offsets, nbr, test_grad, trial_grad, test_hoop, trial_hoop, tangent,
                         node_points[t], node_entries[t], stride, off)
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


@njit(cache=True, parallel=True)
def assemble_mixed_rows(indptr, indices, offsets, nbr, node_ptr, node_points, node_entries, grad, hoop, scalar_op,
                        coef, stride, off_v, off_s):  # pragma: no cover - compiled
    """:func:`assemble_mixed_form`, parallel over nodes (each thread owns the rows of its nodes)."""
    data = np.zeros(indices.shape[0])
    for a in prange(node_ptr.shape[0] - 1):
        for t in range(node_ptr[a], node_ptr[a + 1]):
            _mixed_rows(data, indptr, indices, offsets, nbr, grad, hoop, scalar_op, coef, node_points[t],
                        node_entries[t], stride, off_v, off_s)
    return data
