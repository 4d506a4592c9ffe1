"""Numpy twins of the numba kernels of the symmetric gradient correction, for small problems.

Twins of ``_moments``, ``_assemble_system`` and ``_apply_correction`` of
:mod:`lmesim.basis.correction` (here :func:`moments`, :func:`assemble_system` and
:func:`apply_correction`): the same arguments and the same return values (structure arrays
equal, values equal to round-off), written with numpy and scipy.sparse only. They are meant
for small problems, where importing numba and initialising its kernels (about 0.5 s per
process) costs more than the work; ``tests/basis/test_correction_numpy.py`` compares them
with the numba kernels.

This module must import neither numba nor any lmesim module (those import numba).

The correction (see :mod:`lmesim.basis.correction`) gives every node a constant vector
``xi_a`` from the nodal system ``L xi = r`` with

    L_ab = sum_p w_p [N_a d_ab - N_a N_b (1 + y_a . M_p^-1 y_b)],   y_a = x_a - x_p,
    M_p = sum_a N_a y_a (x) y_a,

and corrects the gradients as ``G_a = grad N_a + N_a [xi_a - xibar_p - D_p y_a]``. The
per-point sums are bincounts over the CSR entries (in entry order, as the kernels sum), the
sum over points of ``L`` a block-sparse product.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["apply_correction", "assemble_system", "moments"]


def _relative_positions(offsets: np.ndarray, nbr: np.ndarray, nodes: np.ndarray, xp: np.ndarray) -> list[np.ndarray]:
    """The components ``y_j = x_a,j - x_p,j`` (nnz,) of every CSR entry, metres.

    Kept as one contiguous array per component: the per-entry arithmetic below is then on
    whole vectors, about twice as fast as on strided (nnz, d) columns.
    """
    counts = np.diff(offsets)
    return [nodes[:, j][nbr] - np.repeat(xp[:, j], counts) for j in range(nodes.shape[1])]


def moments(offsets: np.ndarray, nbr: np.ndarray, values: np.ndarray, nodes: np.ndarray, xp: np.ndarray,
            weight: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-entry operators of the nodal system and the per-point ``M_p^-1``.

    Parameters
    ----------
    offsets : (m+1,) int64 CSR offsets of the point -> node adjacency (no empty point:
        ``M_p`` would be singular)
    nbr : (nnz,) int64 node of each entry
    values : (nnz,) shape function values ``N_a(x_p)``
    nodes : (n, d) node positions, metres
    xp : (m, d) material points, metres
    weight : (m,) material-point weights, m^d (axisymmetric: full-turn volumes, m^3)

    Returns
    -------
    trial : (nnz, d+1) ``[N_a, N_a y_a]`` with ``y_a = x_a - x_p`` (1, m)
    test : (nnz, d+1) ``w_p [N_a, N_a M_p^-1 y_a]``, so that ``w_p trial_a . diag(1, M_p^-1)
        trial_b = test_a . trial_b``
    minv : (m, d, d) ``M_p^-1`` with ``M_p = sum_a N_a y_a (x) y_a`` (1/m^2)

    Raises
    ------
    numpy.linalg.LinAlgError
        when some ``M_p`` is singular (an empty or collinear neighbourhood), where the
        numba kernel returns undefined values without an error.
    """
    offsets, nbr = np.asarray(offsets, dtype=np.int64), np.asarray(nbr, dtype=np.int64)
    m, d = offsets.shape[0] - 1, nodes.shape[1]
    counts = np.diff(offsets)
    point = np.repeat(np.arange(m, dtype=np.int64), counts)
    y = _relative_positions(offsets, nbr, nodes, xp)
    trial = np.empty((nbr.shape[0], d + 1))
    trial[:, 0] = values
    ny = [values * yj for yj in y]
    moment = np.empty((m, d, d))
    for i in range(d):
        trial[:, 1 + i] = ny[i]
        for j in range(d):
            moment[:, i, j] = np.bincount(point, weights=ny[i] * y[j], minlength=m)
    minv = np.linalg.inv(moment)
    w = np.repeat(weight, counts)
    test = np.empty_like(trial)
    test[:, 0] = w * values
    for i in range(d):
        s = np.repeat(minv[:, i, 0], counts) * ny[0]
        for j in range(1, d):
            s += np.repeat(minv[:, i, j], counts) * ny[j]
        test[:, 1 + i] = w * s
    return trial, test, minv


def assemble_system(offsets: np.ndarray, nbr: np.ndarray, values: np.ndarray, weight: np.ndarray,
                    trial: np.ndarray, test: np.ndarray, node_ptr: np.ndarray, node_points: np.ndarray,
                    node_entries: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR ``(indptr, indices, data)`` of ``L`` (n, n) with sorted rows.

    ``L_ab = delta_ab sum_p w_p N_a - sum_p test_a . trial_b`` over the points p that have
    both a and b (m^d). Row a holds every node that shares a material point with a (the
    diagonal included; a node in no neighbourhood has an empty row).

    Parameters
    ----------
    offsets, nbr : (m+1,), (nnz,) int64 the point -> node adjacency
    values : (nnz,) shape function values
    weight : (m,) material-point weights
    trial, test : (nnz, q) the operators of :func:`moments`
    node_ptr, node_points, node_entries : (n+1,), (nnz,), (nnz,) the node -> (point, entry)
        adjacency (``lmesim.assembly.graph.node_adjacency``)
    n : number of nodes

    Returns
    -------
    indptr : (n+1,) int64; indices : (nnz_L,) int64; data : (nnz_L,) float
    """
    offsets, nbr = np.asarray(offsets, dtype=np.int64), np.asarray(nbr, dtype=np.int64)
    node_ptr, node_points = np.asarray(node_ptr, dtype=np.int64), np.asarray(node_points, dtype=np.int64)
    m, q = offsets.shape[0] - 1, trial.shape[1]
    # blocks (1 x q) @ (q x 1): scipy keeps every node pair (no pruning of exact zeros, which
    # its 1 x 1 x 1 CSR product would do), so the structure is the kernel's
    left = sp.bsr_matrix((test[np.asarray(node_entries, dtype=np.int64)][:, None, :], node_points, node_ptr),
                         shape=(n, q * m))
    right = sp.bsr_matrix((trial[:, :, None], nbr, offsets), shape=(q * m, n))
    k = left @ right
    k.sort_indices()
    indptr, indices = k.indptr.astype(np.int64), k.indices.astype(np.int64)
    data = -k.data.ravel()
    mass = np.bincount(nbr, weights=np.repeat(weight, np.diff(offsets)) * values, minlength=n)
    has = np.flatnonzero(np.diff(indptr) > 0)
    # rows sorted: the keys row * n + col increase along the data
    keys = np.repeat(np.arange(n, dtype=np.int64) * n, np.diff(indptr)) + indices
    data[np.searchsorted(keys, has * n + has)] += mass[has]
    return indptr, indices, data


def apply_correction(offsets: np.ndarray, nbr: np.ndarray, values: np.ndarray, grads: np.ndarray, nodes: np.ndarray,
                     xp: np.ndarray, minv: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """``G_a = grad N_a + N_a [xi_a - xibar_p - D_p y_a]``, ``D_p = (sum_a N_a xi_a (x) y_a) M_p^-1``.

    Parameters
    ----------
    offsets, nbr : (m+1,), (nnz,) int64 the point -> node adjacency
    values : (nnz,) shape function values
    grads : (nnz, d) plain gradients, 1/m
    nodes : (n, d) node positions; xp : (m, d) material points, metres
    minv : (m, d, d) ``M_p^-1`` of :func:`moments`, 1/m^2
    xi : (n, d) the nodal correction vectors, 1/m

    Returns
    -------
    (nnz, d) the corrected gradients, 1/m, with ``xibar_p = sum_a N_a xi_a``: subtracting
    ``xibar_p + D_p y_a`` keeps them linearly consistent
    """
    offsets, nbr = np.asarray(offsets, dtype=np.int64), np.asarray(nbr, dtype=np.int64)
    m, d = offsets.shape[0] - 1, nodes.shape[1]
    counts = np.diff(offsets)
    point = np.repeat(np.arange(m, dtype=np.int64), counts)
    y = _relative_positions(offsets, nbr, nodes, xp)
    xi_e = [xi[:, i][nbr] for i in range(d)]
    nxi = [values * x for x in xi_e]
    xi_y = np.empty((m, d, d))
    for i in range(d):
        for j in range(d):
            xi_y[:, i, j] = np.bincount(point, weights=nxi[i] * y[j], minlength=m)
    dmat = xi_y @ minv
    out = np.empty((nbr.shape[0], d))
    for i in range(d):
        xbar = np.bincount(point, weights=nxi[i], minlength=m)
        dy = np.repeat(dmat[:, i, 0], counts) * y[0]
        for j in range(1, d):
            dy += np.repeat(dmat[:, i, j], counts) * y[j]
        out[:, i] = grads[:, i] + values * (xi_e[i] - np.repeat(xbar, counts) - dy)
    return out
