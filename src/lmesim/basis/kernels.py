"""Numba kernels for the Local Maximum Entropy (LME) shape functions.

The shape functions of eq. (3.19),

    p_a(x) = exp(-gamma |y_a|^2 + lam . y_a) / Z,   y_a = (x - x_a) / h,

are computed in the dimensionless variables ``y`` (distances divided by the
characteristic length ``h`` of the material point), so that ``lam`` is the
thesis's scaled multiplier ``lam*/h`` of eq. (3.20). The multiplier minimises
``log Z`` (eq. 3.16); it is found by Newton's method with the Polyak
regularisation of section 4.1 (eq. 3.21): ``(J + |r| I) dlam = -r``.

Gradients follow Arroyo & Ortiz (2006): ``grad p_a = -p_a J^{-1} y_a / h`` at
the converged multiplier, with ``J = sum p_b y_b y_b^T - r r^T``.

All lengths are metres; ``lam`` and the residual ``r`` are dimensionless, so the
Newton tolerance is relative to ``h`` (required for consistency on fine sets).

The kernels are specialised for 1D, 2D and 3D: ``r``, ``J`` and its Cholesky factor
live in scalars (no per-point allocation), and ``y_a`` is computed once per point
into the point's slice of the gradient output, which is overwritten by the gradients
at the end. Per Newton iteration: the exponents ``lam . y_a - gamma |y_a|^2`` and their
maximum, a vectorised ``exp`` of the shifted exponents (:mod:`lmesim.basis.fastexp`),
then ``Z``, ``r`` and ``J`` accumulated from the unnormalised weights and divided by
``Z`` once (the values are normalised only at the converged multiplier). The Newton
iteration, its stopping rule and its failure statuses are those of the generic kernel
they replaced (:mod:`lmesim.basis.kernels_reference`, kept as the test reference and
used for d > 3); the results agree with it to round-off (1e-14,
``tests/basis/test_lean_kernel.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from lmesim.basis.fastexp import exp_nonpositive
from lmesim.basis.kernels_reference import (
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    STATUS_SINGULAR,
    STATUS_TOO_FEW,
)
from lmesim.basis.kernels_reference import _one_point as _one_point_generic

__all__ = ["STATUS_NOT_CONVERGED", "STATUS_OK", "STATUS_SINGULAR", "STATUS_TOO_FEW", "lme_evaluate"]

#: Smallest pivot accepted by the Cholesky factorisations (as in the reference kernel).
_PIVOT_MIN = 1e-300


@njit(cache=True, inline="always")
def _stop(rnorm, prev_rnorm, tol):  # pragma: no cover - compiled
    """Converged, or stalled at round-off just above the tolerance."""
    return rnorm < tol or (rnorm < 1e3 * tol and rnorm > 0.5 * prev_rnorm)


@njit(cache=True, inline="always")
def _exp_shifted(values, k, fmax):  # pragma: no cover - compiled
    """values[a] <- exp(values[a] - fmax) (<= 1: no overflow); a loop that vectorises."""
    for a in range(k):
        values[a] = exp_nonpositive(values[a] - fmax)


@njit(cache=True, inline="always")
def _normalise(values, k, z):  # pragma: no cover - compiled
    """values[a] <- values[a] / z: the shape function values, once, at the converged multiplier."""
    inv_z = 1.0 / z
    for a in range(k):
        values[a] *= inv_z


# ---------------------------------------------------------------------------- 1D


@njit(cache=True)
def _point_1d(x, h, gamma, nodes, nbr, lam, tol, max_iter, values, y):  # pragma: no cover - compiled
    """1D point; ``y`` is the (k, 1) gradient slice (holds y_a, then the gradients)."""
    k = nbr.shape[0]
    if k < 2:
        return STATUS_TOO_FEW, 0
    inv_h = 1.0 / h
    x0 = x[0]
    for a in range(k):
        y[a, 0] = (x0 - nodes[nbr[a], 0]) * inv_h
    l0 = lam[0]
    j00 = z = 0.0
    iters = 0
    converged = False
    prev_rnorm = 1e300
    for it in range(max_iter + 1):
        fmax = -1e300
        for a in range(k):
            y0 = y[a, 0]
            f = l0 * y0
            f -= gamma * (y0 * y0)
            values[a] = f
            if f > fmax:
                fmax = f
        _exp_shifted(values, k, fmax)
        # Z, r and J from the unnormalised weights, divided by Z once.
        z = r0 = j00 = 0.0
        for a in range(k):
            e = values[a]
            ey0 = e * y[a, 0]
            z += e
            r0 += ey0
            j00 += ey0 * y[a, 0]
        inv_z = 1.0 / z
        r0 *= inv_z
        rnorm = np.sqrt(r0 * r0)
        j00 = j00 * inv_z - r0 * r0
        iters = it
        if _stop(rnorm, prev_rnorm, tol):
            converged = True
            break
        prev_rnorm = rnorm
        if it == max_iter:
            break
        w00 = j00 + rnorm
        if w00 <= _PIVOT_MIN:
            lam[0] = l0
            return STATUS_SINGULAR, iters
        l00 = np.sqrt(w00)
        l0 += (-r0 / l00) / l00
        if not np.isfinite(l0):
            lam[0] = l0
            return STATUS_NOT_CONVERGED, iters
    lam[0] = l0
    if not converged:
        return STATUS_NOT_CONVERGED, iters
    _normalise(values, k, z)
    if j00 <= _PIVOT_MIN:
        return STATUS_SINGULAR, iters
    l00 = np.sqrt(j00)
    for a in range(k):
        y[a, 0] = -values[a] * ((y[a, 0] / l00) / l00) * inv_h
    return STATUS_OK, iters


# ---------------------------------------------------------------------------- 2D


@njit(cache=True, inline="always")
def _chol2(w00, w10, w11):  # pragma: no cover - compiled
    """Cholesky factor of a 2x2 SPD matrix (lower triangle); ok is False if not SPD."""
    if w00 <= _PIVOT_MIN:
        return False, 1.0, 0.0, 1.0
    l00 = np.sqrt(w00)
    l10 = w10 / l00
    s = w11 - l10 * l10
    if s <= _PIVOT_MIN:
        return False, 1.0, 0.0, 1.0
    return True, l00, l10, np.sqrt(s)


@njit(cache=True, inline="always")
def _csolve2(l00, l10, l11, b0, b1):  # pragma: no cover - compiled
    """Solve L L^T x = b with the factor of :func:`_chol2`."""
    b0 = b0 / l00
    b1 = (b1 - l10 * b0) / l11
    b1 = b1 / l11
    b0 = (b0 - l10 * b1) / l00
    return b0, b1


@njit(cache=True)
def _point_2d(x, h, gamma, nodes, nbr, lam, tol, max_iter, values, y):  # pragma: no cover - compiled
    """2D point; ``y`` is the (k, 2) gradient slice (holds y_a, then the gradients)."""
    k = nbr.shape[0]
    if k < 3:
        return STATUS_TOO_FEW, 0
    inv_h = 1.0 / h
    x0 = x[0]
    x1 = x[1]
    for a in range(k):
        n = nbr[a]
        y[a, 0] = (x0 - nodes[n, 0]) * inv_h
        y[a, 1] = (x1 - nodes[n, 1]) * inv_h
    l0 = lam[0]
    l1 = lam[1]
    j00 = j10 = j11 = z = 0.0
    iters = 0
    converged = False
    prev_rnorm = 1e300
    for it in range(max_iter + 1):
        fmax = -1e300
        for a in range(k):
            y0 = y[a, 0]
            y1 = y[a, 1]
            f = l0 * y0 + l1 * y1
            f -= gamma * (y0 * y0 + y1 * y1)
            values[a] = f
            if f > fmax:
                fmax = f
        _exp_shifted(values, k, fmax)
        # Z, r and J from the unnormalised weights, divided by Z once.
        z = r0 = r1 = 0.0
        j00 = j10 = j11 = 0.0
        for a in range(k):
            e = values[a]
            y0 = y[a, 0]
            y1 = y[a, 1]
            ey0 = e * y0
            ey1 = e * y1
            z += e
            r0 += ey0
            r1 += ey1
            j00 += ey0 * y0
            j10 += ey1 * y0
            j11 += ey1 * y1
        inv_z = 1.0 / z
        r0 *= inv_z
        r1 *= inv_z
        rnorm = np.sqrt(r0 * r0 + r1 * r1)
        j00 = j00 * inv_z - r0 * r0
        j10 = j10 * inv_z - r1 * r0
        j11 = j11 * inv_z - r1 * r1
        iters = it
        if _stop(rnorm, prev_rnorm, tol):
            converged = True
            break
        prev_rnorm = rnorm
        if it == max_iter:
            break
        ok, l00, l10, l11 = _chol2(j00 + rnorm, j10, j11 + rnorm)
        if not ok:
            lam[0] = l0
            lam[1] = l1
            return STATUS_SINGULAR, iters
        s0, s1 = _csolve2(l00, l10, l11, -r0, -r1)
        l0 += s0
        l1 += s1
        if not (np.isfinite(l0) and np.isfinite(l1)):
            lam[0] = l0
            lam[1] = l1
            return STATUS_NOT_CONVERGED, iters
    lam[0] = l0
    lam[1] = l1
    if not converged:
        return STATUS_NOT_CONVERGED, iters
    _normalise(values, k, z)
    ok, l00, l10, l11 = _chol2(j00, j10, j11)
    if not ok:
        return STATUS_SINGULAR, iters
    for a in range(k):
        s0, s1 = _csolve2(l00, l10, l11, y[a, 0], y[a, 1])
        pa = values[a]
        y[a, 0] = -pa * s0 * inv_h
        y[a, 1] = -pa * s1 * inv_h
    return STATUS_OK, iters


# ---------------------------------------------------------------------------- 3D


@njit(cache=True, inline="always")
def _chol3(w00, w10, w11, w20, w21, w22):  # pragma: no cover - compiled
    """Cholesky factor of a 3x3 SPD matrix (lower triangle); ok is False if not SPD."""
    bad = (False, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0)
    if w00 <= _PIVOT_MIN:
        return bad
    l00 = np.sqrt(w00)
    l10 = w10 / l00
    l20 = w20 / l00
    s = w11 - l10 * l10
    if s <= _PIVOT_MIN:
        return bad
    l11 = np.sqrt(s)
    l21 = (w21 - l20 * l10) / l11
    s = w22 - l20 * l20 - l21 * l21
    if s <= _PIVOT_MIN:
        return bad
    return True, l00, l10, l11, l20, l21, np.sqrt(s)


@njit(cache=True, inline="always")
def _csolve3(l00, l10, l11, l20, l21, l22, b0, b1, b2):  # pragma: no cover - compiled
    """Solve L L^T x = b with the factor of :func:`_chol3`."""
    b0 = b0 / l00
    b1 = (b1 - l10 * b0) / l11
    b2 = (b2 - l20 * b0 - l21 * b1) / l22
    b2 = b2 / l22
    b1 = (b1 - l21 * b2) / l11
    b0 = (b0 - l10 * b1 - l20 * b2) / l00
    return b0, b1, b2


@njit(cache=True)
def _point_3d(x, h, gamma, nodes, nbr, lam, tol, max_iter, values, y):  # pragma: no cover - compiled
    """3D point; ``y`` is the (k, 3) gradient slice (holds y_a, then the gradients)."""
    k = nbr.shape[0]
    if k < 4:
        return STATUS_TOO_FEW, 0
    inv_h = 1.0 / h
    x0 = x[0]
    x1 = x[1]
    x2 = x[2]
    for a in range(k):
        n = nbr[a]
        y[a, 0] = (x0 - nodes[n, 0]) * inv_h
        y[a, 1] = (x1 - nodes[n, 1]) * inv_h
        y[a, 2] = (x2 - nodes[n, 2]) * inv_h
    l0 = lam[0]
    l1 = lam[1]
    l2 = lam[2]
    j00 = j10 = j11 = j20 = j21 = j22 = z = 0.0
    iters = 0
    converged = False
    prev_rnorm = 1e300
    for it in range(max_iter + 1):
        fmax = -1e300
        for a in range(k):
            y0 = y[a, 0]
            y1 = y[a, 1]
            y2 = y[a, 2]
            f = l0 * y0 + l1 * y1 + l2 * y2
            f -= gamma * (y0 * y0 + y1 * y1 + y2 * y2)
            values[a] = f
            if f > fmax:
                fmax = f
        _exp_shifted(values, k, fmax)
        # Z, r and J from the unnormalised weights, divided by Z once.
        z = r0 = r1 = r2 = 0.0
        j00 = j10 = j11 = j20 = j21 = j22 = 0.0
        for a in range(k):
            e = values[a]
            y0 = y[a, 0]
            y1 = y[a, 1]
            y2 = y[a, 2]
            ey0 = e * y0
            ey1 = e * y1
            ey2 = e * y2
            z += e
            r0 += ey0
            r1 += ey1
            r2 += ey2
            j00 += ey0 * y0
            j10 += ey1 * y0
            j11 += ey1 * y1
            j20 += ey2 * y0
            j21 += ey2 * y1
            j22 += ey2 * y2
        inv_z = 1.0 / z
        r0 *= inv_z
        r1 *= inv_z
        r2 *= inv_z
        rnorm = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        j00 = j00 * inv_z - r0 * r0
        j10 = j10 * inv_z - r1 * r0
        j11 = j11 * inv_z - r1 * r1
        j20 = j20 * inv_z - r2 * r0
        j21 = j21 * inv_z - r2 * r1
        j22 = j22 * inv_z - r2 * r2
        iters = it
        if _stop(rnorm, prev_rnorm, tol):
            converged = True
            break
        prev_rnorm = rnorm
        if it == max_iter:
            break
        ok, l00, l10, l11, l20, l21, l22 = _chol3(j00 + rnorm, j10, j11 + rnorm, j20, j21, j22 + rnorm)
        if not ok:
            lam[0] = l0
            lam[1] = l1
            lam[2] = l2
            return STATUS_SINGULAR, iters
        s0, s1, s2 = _csolve3(l00, l10, l11, l20, l21, l22, -r0, -r1, -r2)
        l0 += s0
        l1 += s1
        l2 += s2
        if not (np.isfinite(l0) and np.isfinite(l1) and np.isfinite(l2)):
            lam[0] = l0
            lam[1] = l1
            lam[2] = l2
            return STATUS_NOT_CONVERGED, iters
    lam[0] = l0
    lam[1] = l1
    lam[2] = l2
    if not converged:
        return STATUS_NOT_CONVERGED, iters
    _normalise(values, k, z)
    ok, l00, l10, l11, l20, l21, l22 = _chol3(j00, j10, j11, j20, j21, j22)
    if not ok:
        return STATUS_SINGULAR, iters
    for a in range(k):
        s0, s1, s2 = _csolve3(l00, l10, l11, l20, l21, l22, y[a, 0], y[a, 1], y[a, 2])
        pa = values[a]
        y[a, 0] = -pa * s0 * inv_h
        y[a, 1] = -pa * s1 * inv_h
        y[a, 2] = -pa * s2 * inv_h
    return STATUS_OK, iters


# ---------------------------------------------------------------------------- driver


@njit(cache=True, parallel=True)
def lme_evaluate(points, h, gamma, nodes, offsets, indices, lam, tol, max_iter):  # pragma: no cover
    """LME values and gradients at many points.

    Parameters
    ----------
    points : (m, d) float64, metres
    h : (m,) float64, characteristic length per point, metres
    gamma : (m,) float64, dimensionless locality parameter (eq. 3.18)
    nodes : (n, d) float64, metres
    offsets : (m + 1,) int64, CSR offsets into ``indices``
    indices : (nnz,) int64, neighbour node indices
    lam : (m, d) float64, scaled multipliers; warm start in, solution out
    tol : float, dimensionless residual tolerance |r| (relative to h)
    max_iter : int

    Returns
    -------
    values : (nnz,), grads : (nnz, d), status : (m,) int64, iterations : (m,) int64
    """
    m, d = points.shape
    nnz = indices.shape[0]
    values = np.empty(nnz)
    grads = np.empty((nnz, d))
    status = np.empty(m, dtype=np.int64)
    iterations = np.empty(m, dtype=np.int64)
    for q in prange(m):
        o0 = offsets[q]
        o1 = offsets[q + 1]
        if d == 2:
            st, it = _point_2d(points[q], h[q], gamma[q], nodes, indices[o0:o1], lam[q], tol, max_iter,
                               values[o0:o1], grads[o0:o1])
        elif d == 3:
            st, it = _point_3d(points[q], h[q], gamma[q], nodes, indices[o0:o1], lam[q], tol, max_iter,
                               values[o0:o1], grads[o0:o1])
        elif d == 1:
            st, it = _point_1d(points[q], h[q], gamma[q], nodes, indices[o0:o1], lam[q], tol, max_iter,
                               values[o0:o1], grads[o0:o1])
        else:
            st, it = _one_point_generic(points[q], h[q], gamma[q], nodes, indices[o0:o1], lam[q], tol,
                                        max_iter, values[o0:o1], grads[o0:o1])
        status[q] = st
        iterations[q] = it
    return values, grads, status, iterations
