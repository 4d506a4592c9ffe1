"""Numpy twins of the numba pattern and scatter kernels, for small problems.

Twins of :func:`lmesim.assembly.graph.node_adjacency`, :func:`~lmesim.assembly.graph.node_graph`,
:func:`~lmesim.assembly.graph.expand_graph` and of :func:`lmesim.assembly.scatter.scatter_scalar`,
:func:`~lmesim.assembly.scatter.scatter_isotropic`, :func:`~lmesim.assembly.scatter.scatter_vector`
and :func:`~lmesim.assembly.scatter.scatter_mixed`: the same arguments and the same return
values (int64 structure arrays equal to the kernels', data equal to round-off), written with
numpy and scipy.sparse only. They are meant for small problems, where importing numba and
initialising its kernels (about 0.5 s per process) costs more than the work;
``tests/assembly/test_numpy_kernels.py`` compares them with the numba kernels.

This module must import neither numba nor any lmesim module (those import numba).

The sums over material points are block-sparse products done by scipy (C++, a dense
accumulator per row): ``K = L @ R`` with ``L`` holding, per (node a, point p), the test
side already contracted with the coefficient (as the kernels do once per (point, test
entry)) and ``R``, per (point p, node b), the trial side. The product's blocks are the
node pairs of the node graph; each is placed in the given pattern by the rank of ``b`` in
node ``a``'s row, the kernels' column map, found here by a binary search on the sorted
node keys ``a * n + b``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["expand_graph", "node_adjacency", "node_graph", "scatter_isotropic", "scatter_mixed", "scatter_scalar",
           "scatter_vector"]


def _i64(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=np.int64)


def node_adjacency(offsets: np.ndarray, nbr: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Node -> (material point, CSR entry) adjacency, entries in CSR order.

    Parameters
    ----------
    offsets : (m+1,) int64 CSR offsets of the point -> node adjacency
    nbr : (nnz,) int64 node of each CSR entry
    n : number of nodes

    Returns
    -------
    node_ptr : (n+1,) int64; node_points, node_entries : (nnz,) int64, the points and
        CSR entries of node ``a`` in ``node_ptr[a]:node_ptr[a+1]`` (increasing entries)
    """
    offsets, nbr = _i64(offsets), _i64(nbr)
    m = offsets.shape[0] - 1
    # scipy's CSR -> CSC conversion is the same stable counting sort as the kernel's
    entries = np.arange(nbr.shape[0], dtype=np.int64)
    adj = sp.csr_matrix((entries, nbr, offsets), shape=(m, n)).tocsc()
    return _i64(adj.indptr), _i64(adj.indices), _i64(adj.data)


def node_graph(offsets: np.ndarray, nbr: np.ndarray, node_ptr: np.ndarray, node_points: np.ndarray,
               n: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR ``(indptr, indices)`` (n+1,), (nnz_nodes,) int64 of the node graph, rows sorted.

    Node ``b`` is in row ``a`` when a material point has both in its neighbourhood (the
    diagonal included; a node in no neighbourhood has an empty row): the structure of the
    product (node -> point incidence) @ (point -> node incidence).
    """
    offsets, nbr, node_ptr, node_points = _i64(offsets), _i64(nbr), _i64(node_ptr), _i64(node_points)
    m = offsets.shape[0] - 1
    # boolean data: the product's sums are ORs, never an exact zero that the product would drop
    ones = np.ones(nbr.shape[0], dtype=bool)
    graph = sp.csr_matrix((ones, node_points, node_ptr), shape=(n, m)) @ sp.csr_matrix((ones, nbr, offsets),
                                                                                       shape=(m, n))
    graph.sort_indices()
    return _i64(graph.indptr), _i64(graph.indices)


def expand_graph(indptr: np.ndarray, indices: np.ndarray, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """The dof pattern (n*s+1,), (nnz*s*s,) int64 of a node graph with ``s = stride`` dofs per node.

    Row ``a * s + r`` holds the columns ``b * s + c`` (b in row a of the node graph, c < s),
    in increasing order: ``kron(G, ones(s, s))``.
    """
    indptr, indices = _i64(indptr), _i64(indices)
    s = int(stride)
    n = indptr.shape[0] - 1
    length = np.diff(indptr)
    out_ptr = np.zeros(n * s + 1, dtype=np.int64)
    out_ptr[1:] = (s * s * indptr[:-1, None] + np.arange(1, s + 1) * (s * length)[:, None]).ravel()
    # the s dof rows of node a are s copies of its expanded node row
    cols = (indices[:, None] * s + np.arange(s)).ravel()
    shift = np.repeat(np.repeat(s * indptr[:-1], s) - out_ptr[:-1], np.repeat(s * length, s))
    return out_ptr, cols[np.arange(out_ptr[-1], dtype=np.int64) + shift]


# --- scatter kernels ----------------------------------------------------------------------


def _product(left: np.ndarray, node_ptr: np.ndarray, node_points: np.ndarray, right: np.ndarray,
             offsets: np.ndarray, nbr: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The node-pair blocks ``K_ab = sum_p left[t_ap] @ right[e_pb]``.

    left : (nnz, R, N) per node-adjacency entry t (node a, point p); right : (nnz, N, C)
    per CSR entry e (point p, node b). Returns the node pairs ``a, b`` (int64) and their
    blocks (pairs, R, C), one per pair that shares a point (scipy multiplies 1 x 1 blocks
    as CSR, which leaves out the pairs that sum to exactly zero: they stay zero in the data).
    """
    n, m = node_ptr.shape[0] - 1, offsets.shape[0] - 1
    (r, q), c = left.shape[1:], right.shape[2]
    k = (sp.bsr_matrix((left, node_points, node_ptr), shape=(n * r, m * q))
         @ sp.bsr_matrix((right, nbr, offsets), shape=(m * q, n * c)))
    a = np.repeat(np.arange(n, dtype=np.int64), np.diff(k.indptr))
    return a, _i64(k.indices), k.data


class _ColumnMap:
    """The rank of node ``b`` among the node columns of dof row ``a * stride + off``: the kernels' column map."""

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, stride: int, off: int):
        n = (indptr.shape[0] - 1) // stride
        rows = np.arange(n, dtype=np.int64) * stride + off
        start = indptr[rows]
        length = (indptr[rows + 1] - start) // stride
        self.n = n
        self.ptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(length, out=self.ptr[1:])
        # node columns: every stride-th column of the row, from its start; rows sorted, so
        # the keys a * n + b increase
        src = stride * np.arange(self.ptr[-1], dtype=np.int64) + np.repeat(start - stride * self.ptr[:-1], length)
        self.keys = np.repeat(np.arange(n, dtype=np.int64) * n, length) + indices[src] // stride

    def rank(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.searchsorted(self.keys, a * self.n + b) - self.ptr[a]


def _scalar(indptr: np.ndarray, indices: np.ndarray, offsets: np.ndarray, nbr: np.ndarray, node_ptr: np.ndarray,
            node_points: np.ndarray, c: np.ndarray, trial_op: np.ndarray, stride: int, off: int) -> np.ndarray:
    """``K_ab = sum_p c[t_ap] . trial_op[e_pb]`` into the dofs ``a * stride + off`` (c (nnz, q) in node order)."""
    indptr, indices = _i64(indptr), _i64(indices)
    a, b, blocks = _product(c[:, None, :], _i64(node_ptr), node_points, trial_op[:, :, None], _i64(offsets),
                            _i64(nbr))
    data = np.zeros(indices.shape[0])
    rank = _ColumnMap(indptr, indices, stride, off).rank(a, b)
    data[indptr[a * stride + off] + off + stride * rank] = blocks[:, 0, 0]
    return data


def scatter_scalar(indptr: np.ndarray, indices: np.ndarray, offsets: np.ndarray, nbr: np.ndarray,
                   node_ptr: np.ndarray, node_points: np.ndarray, node_entries: np.ndarray, test_op: np.ndarray,
                   trial_op: np.ndarray, coef: np.ndarray, stride: int, off: int) -> np.ndarray:
    """``K_ab = sum_p sum_kl test_op[a,k] coef[p,k,l] trial_op[b,l]`` into the dofs ``a * stride + off``.

    Parameters
    ----------
    indptr, indices : (size+1,), (nnz_pattern,) the pattern (rows sorted)
    offsets, nbr : (m+1,), (nnz,) the point -> node adjacency
    node_ptr, node_points, node_entries : its node -> (point, entry) adjacency
    test_op, trial_op : (nnz, q) per-entry operators (values, gradients in 1/m, or both)
    coef : (m, q, q) the coefficient, weights included (conduction: ``w_p k_p``, W/(m K) times m^d)
    stride, off : dofs per node and the field's offset

    Returns
    -------
    data : (nnz_pattern,) aligned with ``indices``; zero outside the field's block
    """
    node_points, node_entries = _i64(node_points), _i64(node_entries)
    # the test side contracted with the coefficient once per (point, test entry), as the kernel does;
    # in CSR order, where the coefficient is repeated (contiguous) rather than gathered
    per_entry = np.repeat(coef, np.diff(offsets), axis=0)
    c = np.einsum("ek,ekl->el", test_op, per_entry)[node_entries]
    return _scalar(indptr, indices, offsets, nbr, node_ptr, node_points, c, trial_op, stride, off)


def scatter_isotropic(indptr: np.ndarray, indices: np.ndarray, offsets: np.ndarray, nbr: np.ndarray,
                      node_ptr: np.ndarray, node_points: np.ndarray, node_entries: np.ndarray, test_op: np.ndarray,
                      trial_op: np.ndarray, coef: np.ndarray, stride: int, off: int) -> np.ndarray:
    """``K_ab = sum_p coef[p] test_op[a] . trial_op[b]``: :func:`scatter_scalar` with ``coef[p] I``.

    coef : (m,) scalar coefficient, weights included (conduction: ``w_p k_p``); the other
    arguments and the result as in :func:`scatter_scalar`.
    """
    node_points, node_entries = _i64(node_points), _i64(node_entries)
    c = coef[node_points, None] * test_op[node_entries]
    return _scalar(indptr, indices, offsets, nbr, node_ptr, node_points, c, trial_op, stride, off)


def _test_side(node_ptr: np.ndarray, node_points: np.ndarray, grad: np.ndarray, hoop: np.ndarray | None,
               coef: np.ndarray) -> np.ndarray:
    """``V[t, i, :] = sum_phi dF_phi/du_ai coef[p_t, phi, :]`` (nnz, d, g) per node-adjacency entry t.

    The f components ``phi`` of F are ``i * d + k`` (``dF_ik/du_ai = G_a,k``) and, with a
    hoop term, ``d * d`` (``dF_22/du_a0 = N_a / r``); coef (m, f, g). ``grad`` and ``hoop``
    are in node order. A block product with the per-point coefficient blocks, so that the
    coefficient is not gathered per entry.
    """
    n, m, d = node_ptr.shape[0] - 1, coef.shape[0], grad.shape[1]
    f, g = coef.shape[1:]
    dfdu = np.zeros((grad.shape[0], d, f))
    for i in range(d):
        dfdu[:, i, i * d:(i + 1) * d] = grad
    if hoop is not None:
        dfdu[:, 0, d * d] = hoop
    per_point = sp.bsr_matrix((coef, np.arange(m), np.arange(m + 1)), shape=(m * f, m * g))
    v = sp.bsr_matrix((dfdu, node_points, node_ptr), shape=(n * d, m * f)) @ per_point
    # one block per (node, point), i.e. per adjacency entry: sorted by point, they are in the
    # adjacency's order (a node's entries have increasing points)
    v.sort_indices()
    return v.data


def _components(d: int, hoop: bool) -> list[int]:
    """Flat ``3 * m + n`` indices of the F components ``F_mn`` the operators touch (the hoop ``F_22`` last)."""
    return [3 * i + k for i in range(d) for k in range(d)] + ([8] if hoop else [])


def scatter_vector(indptr: np.ndarray, indices: np.ndarray, offsets: np.ndarray, nbr: np.ndarray,
                   node_ptr: np.ndarray, node_points: np.ndarray, node_entries: np.ndarray, test_grad: np.ndarray,
                   trial_grad: np.ndarray, test_hoop: np.ndarray, trial_hoop: np.ndarray, tangent: np.ndarray,
                   hoop: bool, stride: int, off: int) -> np.ndarray:
    """The tangent of a displacement-gradient energy into the d dofs ``a * stride + off + i``.

    ``K_(a i)(b j) = sum_p dF_mn/du_ai A_p[m,n,r,s] dF_rs/du_bj`` with ``dF_iK/du_ai = G_aK``
    and, when ``hoop``, ``dF_22/du_a0 = N_a / r``.

    Parameters
    ----------
    indptr, indices, offsets, nbr, node_ptr, node_points, node_entries : as in :func:`scatter_scalar`
    test_grad, trial_grad : (nnz, d) gradients, 1/m
    test_hoop, trial_hoop : (nnz,) ``N_a / r``, 1/m (read only when ``hoop``)
    tangent : (m, 3, 3, 3, 3) ``d2W/dF dF`` weighted by the material-point weights (Pa m^d;
        axisymmetric: full-turn volumes, Pa m^3)
    hoop : whether to add the hoop terms
    stride, off : dofs per node and the displacement's offset

    Returns
    -------
    data : (nnz_pattern,) aligned with ``indices``
    """
    indptr, indices, node_ptr = _i64(indptr), _i64(indices), _i64(node_ptr)
    node_points, node_entries = _i64(node_points), _i64(node_entries)
    m, nnz, d = offsets.shape[0] - 1, nbr.shape[0], test_grad.shape[1]
    h = 1 if hoop else 0
    phi = _components(d, hoop)
    tangent = tangent.reshape(m, 9, 9)[:, phi][:, :, phi]
    v = _test_side(node_ptr, node_points, test_grad[node_entries], test_hoop[node_entries] if hoop else None, tangent)
    # C[t, i, j, l] of the kernel: trial gradient l of component j, and the trial hoop (l = d) for j = 0
    c = np.zeros((nnz, d, d, d + h))
    c[..., :d] = v[:, :, :d * d].reshape(nnz, d, d, d)
    if hoop:
        c[:, :, 0, d] = v[:, :, d * d]
    trial = np.column_stack([trial_grad, trial_hoop]) if hoop else trial_grad
    a, b, blocks = _product(c.reshape(nnz, d * d, d + h), node_ptr, node_points, trial[:, :, None], _i64(offsets),
                            _i64(nbr))
    rank = _ColumnMap(indptr, indices, stride, off).rank(a, b)
    # row a * s + off + i, column b * s + off + j
    pos = indptr[(a * stride + off)[:, None] + np.arange(d)] + off + stride * rank[:, None]
    data = np.zeros(indices.shape[0])
    data[(pos[:, :, None] + np.arange(d)).ravel()] = blocks.ravel()
    return data


def scatter_mixed(indptr: np.ndarray, indices: np.ndarray, offsets: np.ndarray, nbr: np.ndarray,
                  node_ptr: np.ndarray, node_points: np.ndarray, node_entries: np.ndarray, grad: np.ndarray,
                  hoop: np.ndarray, scalar_op: np.ndarray, coef: np.ndarray, stride: int, off_v: int,
                  off_s: int) -> np.ndarray:
    """The vector x scalar block ``K_(a i)(b)`` and its transpose ``K_(a)(b j)``.

    ``K_(a i)(b) = sum_p sum_l [sum_k G_a,k coef[p,i,k,l] + [i = 0] hoop_a coef[p,2,2,l]] S_b,l``
    in the rows ``a * stride + off_v + i`` and the columns ``b * stride + off_s``, and the
    same values at the transposed positions.

    Parameters
    ----------
    indptr, indices, offsets, nbr, node_ptr, node_points, node_entries : as in :func:`scatter_scalar`
    grad : (nnz, d) gradients, 1/m
    hoop : (nnz,) ``N_a / r`` (zeros in planar bodies), 1/m
    scalar_op : (nnz, q) the scalar side (values, gradients, or both)
    coef : (m, 3, 3, q) ``d2W/dF d(T, grad T)``, weighted
    stride, off_v, off_s : dofs per node, offsets of the vector and of the scalar field

    Returns
    -------
    data : (nnz_pattern,) aligned with ``indices``
    """
    indptr, indices, node_ptr = _i64(indptr), _i64(indices), _i64(node_ptr)
    node_points, node_entries = _i64(node_points), _i64(node_entries)
    m, d = offsets.shape[0] - 1, grad.shape[1]
    q = scalar_op.shape[1]
    # the kernel always adds the hoop term (zero operators in planar bodies)
    coef = coef.reshape(m, 9, q)[:, _components(d, True)]
    v = _test_side(node_ptr, node_points, grad[node_entries], hoop[node_entries], coef)
    a, b, blocks = _product(v, node_ptr, node_points, scalar_op[:, :, None], _i64(offsets), _i64(nbr))
    data = np.zeros(indices.shape[0])
    comp = np.arange(d)
    colmap = _ColumnMap(indptr, indices, stride, off_v)
    # u-T: row a * s + off_v + i, column b * s + off_s
    rank = colmap.rank(a, b)
    data[(indptr[(a * stride + off_v)[:, None] + comp] + off_s + stride * rank[:, None]).ravel()] = blocks.ravel()
    # T-u: the same values at row b * s + off_s, column a * s + off_v + i
    rank = colmap.rank(b, a)
    data[((indptr[b * stride + off_s] + off_v + stride * rank)[:, None] + comp).ravel()] = blocks.ravel()
    return data
