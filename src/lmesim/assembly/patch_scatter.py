"""Row-parallel assembly of the low-rank patch blocks of the patch-projected volumetric energy (numba).

A patch ``c`` of material points shares one projected volume change, a polynomial of r
coefficients; its energy depends on the displacement through r moments ``B_c u`` only, so its
Hessian holds the block ``B_c^T H_c B_c`` (``B_c``: r rows over the u dofs of the patch's nodes)
and, with temperatures, the u-T blocks ``B_c^T T_c`` and ``T_c^T B_c`` (:mod:`lmesim.physics.volumetric`).
The pattern must hold every pair of the patch's nodes
(:class:`~lmesim.assembly.pattern.SparsityPattern` with ``extra``). As in
:mod:`lmesim.assembly.scatter`, each thread owns whole node rows (no write races) and finds
an entry through a column map of the row's node ranks: the entry of dof row ``R`` and dof
column ``b * s + c`` is ``indptr[R] + s * rank(b) + c``.
"""

from __future__ import annotations

import numpy as np

from lmesim.core.jit import njit, prange

_BLOCKS = 64


@njit(cache=True, parallel=True)
def scatter_patch_blocks(indptr, indices, patch_offsets, patch_nodes, node_ptr, node_patches, node_entries,
                         bvec, tvec, H, stride, u_off, T_off, with_T, data):  # pragma: no cover - compiled
    """Add ``sum_c B_c^T H_c B_c`` (u-u) and ``B_c^T T_c + T_c^T B_c`` (u-T, T-u) to ``data`` (nnz,)
    in place (the body's point blocks, already there: no second array and no sum of the two).

    Parameters
    ----------
    indptr, indices : the pattern's CSR arrays (node-major dofs, stride ``stride``)
    patch_offsets, patch_nodes : (P+1,), (E,) the patch -> node adjacency
    node_ptr, node_patches, node_entries : (n+1,), (E,), (E,) its transpose (node -> patch, entry)
    bvec : (E, r, d) the r moment rows of each patch entry's node (``B_c`` by node and component)
    tvec : (E, r) the u-T coefficients of each patch entry's node (unused unless ``with_T``)
    H : (P, r, r) the patch curvature in its moments
    u_off, T_off : offsets of the displacement and temperature fields in a node's dofs
    data : (nnz,) the pattern's values, added to
    """
    n = node_ptr.shape[0] - 1
    r = bvec.shape[1]
    d = bvec.shape[2]
    nblocks = max(1, min(n, _BLOCKS))
    for blk in prange(nblocks):
        colmap = np.empty(indptr.shape[0] // stride + 1, dtype=np.int32)
        hb = np.empty(r)
        for a in range(blk * n // nblocks, (blk + 1) * n // nblocks):
            start = indptr[a * stride]
            for j in range((indptr[a * stride + 1] - start) // stride):
                colmap[indices[start + stride * j] // stride] = j
            for t in range(node_ptr[a], node_ptr[a + 1]):
                c = node_patches[t]
                ea = node_entries[t]
                for i in range(d):
                    for k in range(r):
                        acc = 0.0
                        for m in range(r):
                            acc += H[c, k, m] * bvec[ea, m, i]
                        hb[k] = acc
                    base = indptr[a * stride + u_off + i]
                    for eb in range(patch_offsets[c], patch_offsets[c + 1]):
                        pos = base + stride * colmap[patch_nodes[eb]]
                        for jj in range(d):
                            acc = 0.0
                            for k in range(r):
                                acc += hb[k] * bvec[eb, k, jj]
                            data[pos + u_off + jj] += acc
                        if with_T:
                            acc = 0.0
                            for k in range(r):
                                acc += bvec[ea, k, i] * tvec[eb, k]
                            data[pos + T_off] += acc
                if with_T:
                    base = indptr[a * stride + T_off]
                    for eb in range(patch_offsets[c], patch_offsets[c + 1]):
                        pos = base + stride * colmap[patch_nodes[eb]]
                        for jj in range(d):
                            acc = 0.0
                            for k in range(r):
                                acc += tvec[ea, k] * bvec[eb, k, jj]
                            data[pos + u_off + jj] += acc
