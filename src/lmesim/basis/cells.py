"""Cell-list (bucketed) neighbour search for the LME support-radius rule.

The nodes are bucketed once per query into a uniform grid of cubic cells (counting sort,
cells numbered with the first coordinate fastest), their coordinates copied in cell
order. A point with support radius ``r`` scans the cells overlapping the box
``x +- r``: for each row of cells along the first axis the nodes of the whole row are
contiguous, so a point costs (2r/c + 1)^(d-1) contiguous scans, not one per cell.
Neighbours are the nodes with ``|x - x_a|^2 < r^2``; the required nodes (host-simplex
vertices) are appended when the scan did not find them. Two passes, parallel over
points: count, then fill at the prefix-summed offsets (no write races; one candidate
buffer per chunk of points, no per-point allocation). Both passes are branch-free in
the distance test (about half the candidates are neighbours: a branch there is
mispredicted half of the time). Within a row the neighbours are in scan (cell) order.

Lengths are metres; the coordinates are padded to three so that one kernel serves
1D, 2D and 3D.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lmesim.core.jit import njit, prange

#: Cell edge as a fraction of the median support radius: finer cells test fewer
#: candidates (about 50 % of them are neighbours in 2D, 30 % in 3D) at the price of
#: more row scans; measured best between 0.5 and 0.7 (benchmarks/bench_basis.py).
CELL_FRACTION = 0.6
#: At most this many cells per node (plus a constant), so that a few large radii over
#: a small, sparse node set cannot make the grid huge.
MAX_CELLS_PER_NODE = 4
#: Points per candidate buffer in :func:`cell_neighbours`.
_CHUNK = 256


@dataclass(frozen=True)
class CellGrid:
    """Nodes bucketed into a uniform grid of cubic cells.

    Attributes
    ----------
    lo : (3,) float64, lower corner of the grid, metres (padded with zeros)
    inv_cell : float, 1 / cell edge, 1/m
    shape : (3,) int64, cells per axis (1 on padded axes)
    start : (ncells + 1,) int64, offsets of each cell's nodes in ``order``
    order : (n,) int64, node indices in cell order
    xs : (3, n) float64, node coordinates in cell order, one row per axis (contiguous
        scans vectorise), metres (padded with zeros)
    nodes3 : (n, 3) float64, node coordinates in node order, padded
    """

    lo: np.ndarray
    inv_cell: float
    shape: np.ndarray
    start: np.ndarray
    order: np.ndarray
    xs: np.ndarray
    nodes3: np.ndarray


def pad3(x: np.ndarray) -> np.ndarray:
    """(m, d) -> (m, 3) C-contiguous float64, padded with zero coordinates (d <= 3)."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] > 3:
        raise ValueError(f"the cell list takes (m, d) coordinates with d <= 3, got shape {x.shape}")
    out = np.zeros((x.shape[0], 3))
    out[:, : x.shape[1]] = x
    return out


def build_cells(nodes: np.ndarray, cell: float) -> CellGrid:
    """Bucket ``nodes`` (n, d), d <= 3, into cubic cells of edge ``cell`` (metres, > 0).

    The edge is enlarged (by factors 1.25) until there are at most
    ``MAX_CELLS_PER_NODE * n + 64`` cells.
    """
    nodes3 = pad3(nodes)
    n = nodes3.shape[0]
    lo = nodes3.min(axis=0) if n else np.zeros(3)
    extent = (nodes3.max(axis=0) - lo) if n else np.zeros(3)
    cell = float(cell) if np.isfinite(cell) and cell > 0 else max(float(extent.max()), 1.0)
    limit = MAX_CELLS_PER_NODE * n + 64
    while True:
        shape = np.floor(extent / cell).astype(np.int64) + 1
        if np.prod(shape.astype(float)) <= limit:
            break
        cell *= 1.25
    inv_cell = 1.0 / cell
    start, order = _bucket(nodes3, lo, inv_cell, shape)
    return CellGrid(lo, inv_cell, shape, start, order, np.ascontiguousarray(nodes3[order].T), nodes3)


@njit(cache=True)
def _bucket(nodes3, lo, inv_cell, shape):  # pragma: no cover - compiled
    """Counting sort of the nodes by cell; returns (start (ncells+1,), order (n,))."""
    n = nodes3.shape[0]
    ncells = shape[0] * shape[1] * shape[2]
    cell_of = np.empty(n, dtype=np.int64)
    start = np.zeros(ncells + 1, dtype=np.int64)
    for a in range(n):
        c = 0
        for i in range(2, -1, -1):
            j = int((nodes3[a, i] - lo[i]) * inv_cell)
            j = min(max(j, 0), shape[i] - 1)
            c = c * shape[i] + j
        cell_of[a] = c
        start[c + 1] += 1
    for c in range(ncells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for a in range(n):  # stable: nodes keep their order within a cell
        c = cell_of[a]
        order[fill[c]] = a
        fill[c] += 1
    return start, order


@njit(cache=True, inline="always")
def _dist2(p, x3, t):  # pragma: no cover - compiled
    """Squared distance of point ``p`` (3,) to row ``t`` of ``x3`` (n, 3) (the required nodes)."""
    d0 = x3[t, 0] - p[0]
    d1 = x3[t, 1] - p[1]
    d2 = x3[t, 2] - p[2]
    return d0 * d0 + d1 * d1 + d2 * d2


@njit(cache=True, inline="always")
def _dist2_sorted(p, xs, t):  # pragma: no cover - compiled
    """Squared distance to column ``t`` of ``xs`` (3, n): bit for bit the formula of :func:`_dist2`."""
    d0 = xs[0, t] - p[0]
    d1 = xs[1, t] - p[1]
    d2 = xs[2, t] - p[2]
    return d0 * d0 + d1 * d1 + d2 * d2


@njit(cache=True, inline="always")
def _axis_range(p, r, lo, inv_cell, n):  # pragma: no cover - compiled
    """First and last cell index along one axis overlapping ``[p - r, p + r]`` (clamped)."""
    a = (p - r - lo) * inv_cell
    b = (p + r - lo) * inv_cell
    # clamp in floating point first: a far-away point must not overflow the integer cast
    a = min(max(a, 0.0), n - 1.0)
    b = min(max(b, 0.0), n - 1.0)
    return int(a), int(b)


@njit(cache=True, inline="always")
def _ranges(p, r, lo, inv_cell, shape):  # pragma: no cover - compiled
    """Cell index ranges (a0, b0, a1, b1, a2, b2) overlapping the box ``p +- r``."""
    a0, b0 = _axis_range(p[0], r, lo[0], inv_cell, shape[0])
    a1, b1 = _axis_range(p[1], r, lo[1], inv_cell, shape[1])
    a2, b2 = _axis_range(p[2], r, lo[2], inv_cell, shape[2])
    return a0, b0, a1, b1, a2, b2


@njit(cache=True)
def _required_extra(q, p, r2, nodes3, required, out):  # pragma: no cover - compiled
    """The required nodes of point ``q`` that the radius missed, each once; written to ``out`` if not empty.

    Returns their number.
    """
    cnt = 0
    for j in range(required.shape[1]):
        v = required[q, j]
        if v < 0 or _dist2(p, nodes3, v) < r2:
            continue
        dup = False
        for jj in range(j):
            dup = dup or required[q, jj] == v
        if not dup:
            if out.shape[0] > 0:
                out[cnt] = v
            cnt += 1
    return cnt


@njit(cache=True)
def _scan_count(p, r2, a0, b0, a1, b1, a2, b2, shape, start, xs):  # pragma: no cover - compiled
    """Numbers of nodes within the radius and of candidates in the cell box."""
    cnt = 0
    cand = 0
    for i2 in range(a2, b2 + 1):
        for i1 in range(a1, b1 + 1):
            row = (i2 * shape[1] + i1) * shape[0]
            t0 = start[row + a0]
            t1 = start[row + b0 + 1]
            cand += t1 - t0
            for t in range(t0, t1):  # branch-free: a neighbour test is a coin flip
                cnt += _dist2_sorted(p, xs, t) < r2
    return cnt, cand


@njit(cache=True)
def _scan_fill(p, r2, a0, b0, a1, b1, a2, b2, shape, start, order, xs, buf):  # pragma: no cover - compiled
    """Nodes within the radius into ``buf[:cnt]`` (``buf`` holds all candidates); returns cnt."""
    cnt = 0
    for i2 in range(a2, b2 + 1):
        for i1 in range(a1, b1 + 1):
            row = (i2 * shape[1] + i1) * shape[0]
            for t in range(start[row + a0], start[row + b0 + 1]):
                # write every candidate, advance only past neighbours (no branch to mispredict)
                buf[cnt] = order[t]
                cnt += _dist2_sorted(p, xs, t) < r2
    return cnt


@njit(cache=True, parallel=True)
def cell_neighbours(points3, radius, lo, inv_cell, shape, start, order, xs, nodes3,
                    required):  # pragma: no cover - compiled
    """CSR neighbour lists of ``points3`` (m, 3) with radii ``radius`` (m,), metres.

    ``required`` (m, r) int64 node indices always kept (-1 = none; r may be 0).
    Returns ``(offsets (m+1,), indices (nnz,))``, int64.
    """
    m = points3.shape[0]
    counts = np.empty(m, dtype=np.int64)
    cands = np.empty(m, dtype=np.int64)
    none = np.empty(0, dtype=np.int64)
    for q in prange(m):
        p = points3[q]
        r = radius[q]
        r2 = r * r
        a0, b0, a1, b1, a2, b2 = _ranges(p, r, lo, inv_cell, shape)
        cnt, cands[q] = _scan_count(p, r2, a0, b0, a1, b1, a2, b2, shape, start, xs)
        counts[q] = cnt + _required_extra(q, p, r2, nodes3, required, none)
    offsets = np.empty(m + 1, dtype=np.int64)
    offsets[0] = 0
    for q in range(m):
        offsets[q + 1] = offsets[q] + counts[q]
    indices = np.empty(offsets[m], dtype=np.int64)
    nchunks = (m + _CHUNK - 1) // _CHUNK
    for c in prange(nchunks):  # one candidate buffer per chunk of points
        q0 = c * _CHUNK
        q1 = min(m, q0 + _CHUNK)
        size = 1
        for q in range(q0, q1):
            size = max(size, cands[q])
        buf = np.empty(size, dtype=np.int64)
        for q in range(q0, q1):
            p = points3[q]
            r = radius[q]
            r2 = r * r
            a0, b0, a1, b1, a2, b2 = _ranges(p, r, lo, inv_cell, shape)
            cnt = _scan_fill(p, r2, a0, b0, a1, b1, a2, b2, shape, start, order, xs, buf)
            o = offsets[q]
            for a in range(cnt):
                indices[o + a] = buf[a]
            if offsets[q + 1] > o + cnt:
                _required_extra(q, p, r2, nodes3, required, indices[o + cnt:offsets[q + 1]])
    return offsets, indices
