"""Neighbourhoods of evaluation points: nodes within the LME support radius.

The support radius follows formulation notes §1 (the corrected eq. 3.22): a node
``x_a`` is a neighbour of a point with characteristic length ``h`` when
``|x - x_a| < h sqrt(-ln(TOL) / gamma)``, i.e. where ``p_a`` can exceed ``TOL``.

:func:`find_neighbours` is the search in use: a numba cell list
(:func:`find_neighbours_cells`, :mod:`lmesim.basis.cells`), parallel over points, or for
fewer than :data:`SMALL_POINTS` points the scipy KD-tree search
(:func:`find_neighbours_kdtree`), which needs no numba (:func:`lmesim.core.jit.use_numba`;
scipy.spatial is loaded anyway to triangulate generated node sets). The KD-tree search,
which the cell list replaced, is also the independent reference of the tests (same sets
per point) and of ``benchmarks/bench_basis.py``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lmesim.basis.cells import CELL_FRACTION, CellGrid, build_cells, cell_neighbours, pad3
from lmesim.core.jit import use_numba

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

#: Points below which the KD-tree search runs instead of the numba cell list (``auto``
#: kernels): about SMALL_PAIRS / 20, the size below which the basis skips numba.
SMALL_POINTS = 7_500


def support_radius(h: np.ndarray, gamma: np.ndarray | float, tol: float) -> np.ndarray:
    """Support radius ``h sqrt(-ln tol / gamma)`` (metres), per point.

    Parameters
    ----------
    h : (m,) characteristic lengths, metres
    gamma : scalar or (m,) locality parameters (dimensionless, > 0)
    tol : truncation tolerance on the shape function value, 0 < tol < 1
    """
    return np.asarray(h, dtype=float) * np.sqrt(-np.log(tol) / np.asarray(gamma, dtype=float))


def find_neighbours(
    nodes: np.ndarray | CellGrid,
    points: np.ndarray,
    radius: np.ndarray,
    required: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Nodes within ``radius`` of each point, and the required nodes, as CSR ``(offsets, indices)``.

    Parameters
    ----------
    nodes : (n, d) node positions, metres, d <= 3, or a :class:`CellGrid` of them built
        by :func:`build_cells` (the cell edge is then the grid's)
    points : (m, d) evaluation points, metres
    radius : (m,) or scalar support radii, metres
    required : (m, r) int node indices that must be included (host simplex
        vertices, so that each point lies in its neighbourhood's hull); -1 = none.

    Returns
    -------
    offsets : (m + 1,) int64; indices : (nnz,) int64 (within a row in cell-scan order,
        then the required nodes the radius missed; sorted by distance on the KD-tree path)
    """
    if not isinstance(nodes, CellGrid) and not use_numba(np.atleast_2d(points).shape[0], SMALL_POINTS):
        return find_neighbours_kdtree(np.asarray(nodes, dtype=float), points, radius, required)
    return find_neighbours_cells(nodes, points, radius, required)


def find_neighbours_cells(
    nodes: np.ndarray | CellGrid,
    points: np.ndarray,
    radius: np.ndarray,
    required: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`find_neighbours` by the numba cell list, whatever the size (same arguments)."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    m = points.shape[0]
    radius = np.ascontiguousarray(np.broadcast_to(np.asarray(radius, dtype=float), (m,)))
    grid = nodes if isinstance(nodes, CellGrid) else build_cells(nodes, cell_size(radius))
    req = (np.zeros((m, 0), dtype=np.int64) if required is None
           else np.ascontiguousarray(np.asarray(required, dtype=np.int64).reshape(m, -1)))
    return cell_neighbours(pad3(points), radius, grid.lo, grid.inv_cell, grid.shape, grid.start, grid.order,
                           grid.xs, grid.nodes3, req)


def cell_size(radius: np.ndarray) -> float:
    """Cell edge (metres) for support radii ``radius`` (m,): a fraction of their median."""
    return CELL_FRACTION * float(np.median(radius)) if np.size(radius) else 1.0


def find_neighbours_kdtree(
    tree: cKDTree | np.ndarray,
    points: np.ndarray,
    radius: np.ndarray,
    required: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Reference search (scipy KD-tree, adaptive k): same sets as :func:`find_neighbours`.

    Parameters
    ----------
    tree : KD-tree over the nodes, or the nodes (n, d)
    points : (m, d) evaluation points, metres
    radius : (m,) support radii, metres
    required : (m, r) int node indices that must be included (host simplex
        vertices, so that each point lies in its neighbourhood's hull); -1 = none.

    Returns
    -------
    offsets : (m + 1,) int64; indices : (nnz,) int64 (within a row, sorted by distance)
    """
    from scipy.spatial import cKDTree

    if not isinstance(tree, cKDTree):
        tree = cKDTree(np.asarray(tree, dtype=float))
    points = np.atleast_2d(np.asarray(points, dtype=float))
    m = points.shape[0]
    n = tree.n
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (m,))
    # Guess k, then grow it only for the rows whose k-th neighbour is still inside.
    k = min(n, 32)
    pending = np.arange(m)
    row_parts: list[np.ndarray] = []
    node_parts: list[np.ndarray] = []
    while pending.size:
        dk, ik = tree.query(points[pending], k=k, distance_upper_bound=float(radius[pending].max()))
        dk = np.asarray(dk).reshape(pending.size, -1)
        ik = np.asarray(ik).reshape(pending.size, -1)
        inside = dk < radius[pending, None]
        full = inside[:, -1] & (k < n)
        keep = inside & ~full[:, None]
        row_parts.append(np.broadcast_to(pending[:, None], keep.shape)[keep])
        node_parts.append(ik[keep])
        pending = pending[full]
        k = min(n, 2 * k)
    row_of = np.concatenate(row_parts) if row_parts else np.zeros(0, dtype=np.int64)
    nodes_of = np.concatenate(node_parts) if node_parts else np.zeros(0, dtype=np.int64)
    order = np.argsort(row_of, kind="stable")
    indices = nodes_of[order].astype(np.int64)
    counts = np.bincount(row_of, minlength=m)
    offsets = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    if required is not None:
        offsets, indices = merge_required(offsets, indices, np.asarray(required, dtype=np.int64).reshape(m, -1))
    return offsets, indices


def merge_required(offsets: np.ndarray, indices: np.ndarray, required: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Append to each row the ``required`` nodes it lacks (each once, in column order; -1 = none).

    offsets : (m + 1,), indices : (nnz,), required : (m, r) int64. Returns the new
    ``(offsets, indices)``; the cell list does the same inside its scan.
    """
    m = offsets.shape[0] - 1
    rows = np.repeat(np.arange(m), np.diff(offsets))
    q, j = np.nonzero(required >= 0)  # row by row, then column by column
    v = required[q, j]
    span = int(max(indices.max(initial=-1), v.max(initial=-1))) + 1
    keys = q * span + v
    keep = np.zeros(keys.size, dtype=bool)
    keep[np.unique(keys, return_index=True)[1]] = True  # a repeated required node: its first place
    keep &= ~np.isin(keys, rows * span + indices)
    all_rows = np.concatenate([rows, q[keep]])
    order = np.argsort(all_rows, kind="stable")  # a row's own nodes, then its additions
    new_offsets = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(np.bincount(all_rows, minlength=m), out=new_offsets[1:])
    return new_offsets, np.concatenate([indices, v[keep]]).astype(np.int64)[order]
