"""Construction of the sparsity pattern: node adjacency, node graph and its dof expansion (numba).

The node graph couples two nodes when they share a material point. It was built as the
scipy product ``N^T N`` of the point -> node incidence followed, for several dofs per
node, by a Kronecker product with a ``stride x stride`` block of ones and a sort:
0.27 s (thermal) and 0.39 s (elastic) at 1e5 points, about the assembly time the issue
asks for. Here it is built row-parallel in two passes (count, then fill and sort each
row, with a marker array per block of rows) and expanded to the dofs directly; the
result is the same CSR structure (sorted rows, node-major dofs ``a * stride + c``).
"""

from __future__ import annotations

import numpy as np

from lmesim.core.jit import njit, prange

# Rows are handed to the threads in blocks, each with its own marker array of n entries
# (np.empty, so a block costs no O(n) initialisation beyond the marker fill).
_BLOCKS = 64


@njit(cache=True)
def node_adjacency(offsets, nbr, n):  # pragma: no cover - compiled
    """Node -> (material point, CSR entry) adjacency, entries in CSR order (stable counting sort).

    Parameters
    ----------
    offsets : (m+1,) int64 CSR offsets of the point -> node adjacency
    nbr : (nnz,) int64 node of each CSR entry
    n : number of nodes

    Returns
    -------
    node_ptr : (n+1,) int64; node_points, node_entries : (nnz,) int64, the points and
        CSR entries of node ``a`` in ``node_ptr[a]:node_ptr[a+1]``
    """
    m = offsets.shape[0] - 1
    node_ptr = np.zeros(n + 1, dtype=np.int64)
    for e in range(nbr.shape[0]):
        node_ptr[nbr[e] + 1] += 1
    for a in range(n):
        node_ptr[a + 1] += node_ptr[a]
    fill = node_ptr[:-1].copy()
    node_points = np.empty(nbr.shape[0], dtype=np.int64)
    node_entries = np.empty(nbr.shape[0], dtype=np.int64)
    for p in range(m):
        for e in range(offsets[p], offsets[p + 1]):
            t = fill[nbr[e]]
            node_points[t] = p
            node_entries[t] = e
            fill[nbr[e]] = t + 1
    return node_ptr, node_points, node_entries


@njit(cache=True, inline="always")
def _row(a, offsets, nbr, node_ptr, node_points, mark, out, c, end):  # pragma: no cover - compiled
    """Write the distinct nodes of row ``a`` from ``out[c]`` on (while below ``end``); returns the count."""
    c0 = c
    for t in range(node_ptr[a], node_ptr[a + 1]):
        p = node_points[t]
        for e in range(offsets[p], offsets[p + 1]):
            b = nbr[e]
            if mark[b] != a:
                mark[b] = a
                if c < end:
                    out[c] = b
                c += 1
    return c - c0


@njit(cache=True, parallel=True)
def node_graph(offsets, nbr, node_ptr, node_points, n):  # pragma: no cover - compiled
    """CSR ``(indptr, indices)`` (n+1,), (nnz_nodes,) of the node graph, rows sorted.

    Node ``b`` is in row ``a`` when a material point has both in its neighbourhood (the
    diagonal included). Parallel over blocks of rows, each with its own marker array.
    Finding a row's distinct nodes is the whole cost (each node meets every node of its
    ~k points, about 27 times each in 2D), so it is done once: each block writes its rows
    into its own slice of a buffer sized from the mean row length of a sample of rows
    (1.3 times, plus a margin), and the slices are then packed. A block that overflows
    its slice (a much denser part of the node set) has its rows redone into the result.
    """
    nblocks = max(1, min(n, _BLOCKS))
    mark = np.full(n, -1, dtype=np.int64)
    sampled = 0
    total = 0
    for a in range(0, n, 16):
        total += _row(a, offsets, nbr, node_ptr, node_points, mark, mark, 0, 0)
        sampled += 1
    mean = total / max(sampled, 1)
    cap = np.zeros(nblocks + 1, dtype=np.int64)
    for blk in range(nblocks):
        rows = (blk + 1) * n // nblocks - blk * n // nblocks
        cap[blk + 1] = cap[blk] + int(1.3 * mean * rows) + 64
    buf = np.empty(cap[nblocks], dtype=np.int64)
    counts = np.zeros(n + 1, dtype=np.int64)
    overflow = np.zeros(nblocks, dtype=np.bool_)
    for blk in prange(nblocks):
        mark = np.full(n, -1, dtype=np.int64)
        c = cap[blk]
        end = cap[blk + 1]
        for a in range(blk * n // nblocks, (blk + 1) * n // nblocks):
            k = _row(a, offsets, nbr, node_ptr, node_points, mark, buf, c, end)
            counts[a + 1] = k
            if c + k <= end:
                buf[c:c + k].sort()
            c += k
        overflow[blk] = c > end
    indptr = np.cumsum(counts)
    indices = np.empty(indptr[n], dtype=np.int64)
    for blk in prange(nblocks):
        a0, a1 = blk * n // nblocks, (blk + 1) * n // nblocks
        if overflow[blk]:
            mark = np.full(n, -1, dtype=np.int64)
            for a in range(a0, a1):
                _row(a, offsets, nbr, node_ptr, node_points, mark, indices, indptr[a], indptr[a + 1])
                indices[indptr[a]:indptr[a + 1]].sort()
        else:
            indices[indptr[a0]:indptr[a1]] = buf[cap[blk]:cap[blk] + indptr[a1] - indptr[a0]]
    return indptr, indices


@njit(cache=True, parallel=True)
def expand_graph(indptr, indices, stride):  # pragma: no cover - compiled
    """The dof pattern of a node graph with ``stride`` dofs per node (``kron(G, ones(s, s))``).

    Row ``a * s + r`` holds the columns ``b * s + c`` (b in row a of the node graph, c < s),
    in increasing order, so it starts at ``s * s * indptr[a] + r * s * len(a)``.
    """
    n = indptr.shape[0] - 1
    s = stride
    out_ptr = np.empty(n * s + 1, dtype=np.int64)
    out_ptr[0] = 0
    out = np.empty(indices.shape[0] * s * s, dtype=np.int64)
    for a in prange(n):
        length = indptr[a + 1] - indptr[a]
        for r in range(s):
            start = s * s * indptr[a] + r * s * length
            out_ptr[a * s + r + 1] = start + s * length
            for j in range(length):
                b = indices[indptr[a] + j]
                for c in range(s):
                    out[start + s * j + c] = b * s + c
    return out_ptr, out
