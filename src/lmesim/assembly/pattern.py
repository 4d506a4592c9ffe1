"""Sparse assembly over material points into a sparsity pattern computed once.

Degrees of freedom follow a :class:`~lmesim.assembly.dofs.DofMap`: node-major, dof
``a * stride + offset + i``. The pattern couples every dof of every pair of nodes that
share a material point; it is built once (:mod:`lmesim.assembly.graph`, numba) and each
assembly fills its ``data`` array with a row-parallel kernel of
:mod:`lmesim.assembly.scatter` (each thread owns whole rows: no write races) that finds
an entry's position in O(1) through a per-block column map. Below
:data:`lmesim.core.jit.SMALL_PAIRS` point-node pairs the pattern uses the numpy twins of
these kernels instead (:mod:`lmesim.assembly.numpy_kernels`: same results to round-off,
no numba start-up). Four forms:

* scalar x scalar: ``sum_p test_op[a] . coef[p] trial_op[b]`` (anisotropic conduction,
  capacity), and its isotropic case ``sum_p c_p test_op[a] . trial_op[b]``;
* vector x vector: the tangent of a displacement-gradient energy (elasticity, ``dP/dF``);
* vector x scalar: the u-T blocks ``d2W/dF dT`` of the coupled solver, written together
  with their transpose so that the monolithic tangent stays symmetric.

The serial reference kernels (a binary search per entry) are in
:mod:`lmesim.assembly.reference` and re-exported here. The pattern depends on the shape
functions only through their CSR arrays (offsets, indices, n_nodes), so the basis layer
can build its own nodal systems with it.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from lmesim.assembly import graph, numpy_kernels, scatter
from lmesim.assembly.dofs import DofMap
from lmesim.assembly.reference import assemble_mixed_form, assemble_scalar_form, assemble_vector_form
from lmesim.core.jit import use_numba

__all__ = ["SparsityPattern", "assemble_mixed_form", "assemble_scalar_form", "assemble_vector_form"]


class SparsityPattern:
    """CSR pattern of a ``size x size`` matrix coupling the dofs of neighbouring nodes.

    Parameters
    ----------
    sf : shape functions at the material points (anything with ``offsets``, ``indices``,
        ``n_nodes`` and ``n_points``: the CSR point -> node adjacency)
    ncomp : unknowns per node (1: temperature; d: displacement), or a :class:`DofMap`
    extra : optional ``(offsets, indices)`` CSR adjacency of further groups of nodes (e.g. the
        nodes of a patch of points that share one volume change) whose pairs the pattern must
        hold too; they widen the graph only (the kernels still run over the points of ``sf``)

    Attributes
    ----------
    indptr, indices : (size+1,), (nnz,) int64 CSR arrays, rows sorted; row ``a * s + r``
        holds the columns ``b * s + c`` of every node ``b`` of node ``a``'s graph row
    node_ptr, node_points, node_entries : the node -> (material point, CSR entry) adjacency
    compiled : whether the numba kernels build and fill it (else their numpy twins),
        chosen once by the number of point-node pairs (:func:`lmesim.core.jit.use_numba`)
    """

    def __init__(self, sf, ncomp: int | DofMap = 1, extra: tuple[np.ndarray, np.ndarray] | None = None):
        n = sf.n_nodes
        self.dofmap = ncomp if isinstance(ncomp, DofMap) else DofMap.single(n, int(ncomp))
        ncomp = self.dofmap.stride
        offsets = np.ascontiguousarray(sf.offsets, dtype=np.int64)
        nbr = np.ascontiguousarray(sf.indices, dtype=np.int64)
        self.compiled = use_numba(nbr.size)
        build = graph if self.compiled else numpy_kernels
        self._fill = scatter if self.compiled else numpy_kernels
        self.node_ptr, self.node_points, self.node_entries = build.node_adjacency(offsets, nbr, n)
        if extra is None:
            indptr, indices = build.node_graph(offsets, nbr, self.node_ptr, self.node_points, n)
        else:  # the graph of the points and the extra groups together
            g_off = np.concatenate([offsets, offsets[-1] + np.asarray(extra[0][1:], dtype=np.int64)])
            g_nbr = np.concatenate([nbr, np.asarray(extra[1], dtype=np.int64)])
            g_ptr, g_points, _ = build.node_adjacency(g_off, g_nbr, n)
            indptr, indices = build.node_graph(g_off, g_nbr, g_ptr, g_points, n)
        if ncomp > 1:
            indptr, indices = build.expand_graph(indptr, indices, ncomp)
        self.indptr = indptr
        self.indices = indices
        self.ncomp = ncomp
        self.size = n * ncomp

    @property
    def nnz(self) -> int:
        return self.indices.size

    def _offset(self, field: str | None, default: int = 0) -> int:
        return default if field is None else self.dofmap.offset(field)

    def _adjacency(self, sf) -> tuple:
        return (self.indptr, self.indices, sf.offsets, sf.indices, self.node_ptr, self.node_points,
                self.node_entries)

    def scalar_form(self, sf, test_op: np.ndarray, trial_op: np.ndarray, coef: np.ndarray,
                    field: str | None = None) -> sp.csr_matrix:
        """Assemble ``sum_p test_op[a] . coef[p] trial_op[b]`` into the dofs of one scalar ``field``.

        test_op, trial_op : (nnz, q) per CSR entry (q = d for gradients, 1 for values)
        coef : (m, q, q), weights included
        """
        return self.matrix(self.scalar_data(sf, test_op, trial_op, coef, field))

    def scalar_data(self, sf, test_op, trial_op, coef, field: str | None = None) -> np.ndarray:
        """Pattern data (nnz,) of :meth:`scalar_form` (add several forms before building the matrix)."""
        return self._fill.scatter_scalar(*self._adjacency(sf), _f2(test_op), _f2(trial_op),
                                         np.asarray(coef, dtype=float), self.dofmap.stride, self._offset(field))

    def isotropic_form(self, sf, test_op: np.ndarray, trial_op: np.ndarray, coef: np.ndarray,
                       field: str | None = None) -> sp.csr_matrix:
        """Assemble ``sum_p coef[p] test_op[a] . trial_op[b]``: :meth:`scalar_form` with ``coef[p] I``.

        test_op, trial_op : (nnz, q); coef : (m,), weights included (e.g. ``w_p k_p``, W/K m^-2 m^2)
        """
        return self.matrix(self.isotropic_data(sf, test_op, trial_op, coef, field))

    def isotropic_data(self, sf, test_op, trial_op, coef, field: str | None = None) -> np.ndarray:
        """Pattern data (nnz,) of :meth:`isotropic_form`."""
        coef = np.ascontiguousarray(np.broadcast_to(np.asarray(coef, dtype=float), (sf.n_points,)))
        return self._fill.scatter_isotropic(*self._adjacency(sf), _f2(test_op), _f2(trial_op), coef, self.dofmap.stride,
                                 self._offset(field))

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
        test_hoop = np.asarray(test_hoop, dtype=float)
        trial_hoop = np.asarray(trial_hoop, dtype=float)
        # planar bodies pass zero hoop operators: skip their terms (exactly zero) in the kernel
        hoop = bool(np.any(test_hoop) or np.any(trial_hoop))
        return self._fill.scatter_vector(*self._adjacency(sf), _f2(test_grad), _f2(trial_grad), test_hoop, trial_hoop,
                              np.asarray(tangent, dtype=float), hoop, self.dofmap.stride, self._offset(field))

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
        return self._fill.scatter_mixed(*self._adjacency(sf), _f2(grad), np.asarray(hoop, dtype=float), _f2(scalar_op),
                             np.asarray(coef, dtype=float), self.dofmap.stride, self.dofmap.offset(vector_field),
                             self.dofmap.offset(scalar_field))

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """A CSR matrix with this pattern and the given ``data`` (nnz,)."""
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))


def _f2(op: np.ndarray) -> np.ndarray:
    """A per-entry operator as a float (nnz, q) array (a (nnz,) one becomes (nnz, 1))."""
    op = np.asarray(op, dtype=float)
    return op[:, None] if op.ndim == 1 else op
