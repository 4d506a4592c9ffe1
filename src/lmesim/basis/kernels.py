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

Implementation (the "lean" kernels): specialised for 1D, 2D and 3D, ``r``, ``J``, the
Newton step (explicit inverse) and the Cholesky factor of ``J`` for the gradients live
in scalars. Each thread takes a chunk of points and allocates
one scratch block for it (no per-point allocation), into which ``y_a`` and
``gamma |y_a|^2`` are written once per point, one contiguous row per component. Per
Newton iteration: the exponents ``lam . y_a - gamma |y_a|^2`` (a vectorised loop) and
their maximum, a vectorised ``exp`` of the shifted exponents
(:mod:`lmesim.basis.fastexp`), then ``Z``, ``r`` and ``J`` accumulated from the
unnormalised weights (a vectorised reduction) and divided by ``Z`` once; the values are
normalised only at the converged multiplier. The Newton iteration, its stopping rule
and its failure statuses are those of the generic kernel they replaced
(:mod:`lmesim.basis.kernels_reference`, kept as the test reference and used for
d > 3); the results agree with it to round-off (``tests/basis/test_lean_kernel.py``).
"""

from __future__ import annotations

import numpy as np

from lmesim.basis.fastexp import exp_nonpositive
from lmesim.basis.kernels_reference import (
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    STATUS_SINGULAR,
    STATUS_TOO_FEW,
)
from lmesim.basis.kernels_reference import _one_point as _one_point_generic
from lmesim.core.jit import njit, prange

__all__ = ["STATUS_NOT_CONVERGED", "STATUS_OK", "STATUS_SINGULAR", "STATUS_TOO_FEW", "lme_evaluate"]

#: Smallest pivot accepted by the Cholesky factorisations (as in the reference kernel).
_PIVOT_MIN = 1e-300
#: Points per scratch allocation of :func:`lme_evaluate`.
_CHUNK = 256
#: Reassociation lets LLVM vectorise the moment sums, contraction fuses multiply-adds
#: (in the exp polynomial too: 10 % of the kernel); round-off changes only, ~1e-16.
_SUM_MATH = {"reassoc", "contract"}


@njit(cache=True, inline="always")
def _stop(rnorm, prev_rnorm, tol):  # pragma: no cover - compiled
    """Converged, or stalled at round-off just above the tolerance."""
    return rnorm < tol or (rnorm < 1e3 * tol and rnorm > 0.5 * prev_rnorm)


@njit(cache=True, fastmath={"contract"})
def _shifted_weights(values, k):  # pragma: no cover - compiled
    """values[a] <- exp(values[a] - max values) (all <= 1: no overflow, Z >= 1)."""
    # four partial maxima: no serial dependence of one compare on the previous one
    m0 = m1 = m2 = m3 = -1e300
    n4 = k - k % 4
    for a in range(0, n4, 4):
        m0 = max(m0, values[a])
        m1 = max(m1, values[a + 1])
        m2 = max(m2, values[a + 2])
        m3 = max(m3, values[a + 3])
    for a in range(n4, k):
        m0 = max(m0, values[a])
    fmax = max(max(m0, m1), max(m2, m3))
    for a in range(k):  # vectorises (branch-free exp)
        values[a] = exp_nonpositive(values[a] - fmax)


@njit(cache=True)
def _normalise(values, k, z):  # pragma: no cover - compiled
    """values[a] <- values[a] / z: the shape function values, once, at the converged multiplier."""
    inv_z = 1.0 / z
    for a in range(k):
        values[a] *= inv_z


@njit(cache=True, fastmath=_SUM_MATH)
def _moments1(e, y0, k):  # pragma: no cover - compiled
    """Z = sum e_a, and sum e_a y_a, sum e_a y_a^2 (1D)."""
    z = s0 = s00 = 0.0
    for a in range(k):
        ey0 = e[a] * y0[a]
        z += e[a]
        s0 += ey0
        s00 += ey0 * y0[a]
    return z, s0, s00


@njit(cache=True, fastmath=_SUM_MATH)
def _moments2(e, y0, y1, k):  # pragma: no cover - compiled
    """Z and the first and second moments of the weights e (2D, lower triangle)."""
    z = s0 = s1 = s00 = s10 = s11 = 0.0
    for a in range(k):
        ea = e[a]
        a0 = y0[a]
        a1 = y1[a]
        ey0 = ea * a0
        ey1 = ea * a1
        z += ea
        s0 += ey0
        s1 += ey1
        s00 += ey0 * a0
        s10 += ey1 * a0
        s11 += ey1 * a1
    return z, s0, s1, s00, s10, s11


@njit(cache=True, fastmath=_SUM_MATH)
def _moments3(e, y0, y1, y2, k):  # pragma: no cover - compiled
    """Z and the first and second moments of the weights e (3D, lower triangle)."""
    z = s0 = s1 = s2 = s00 = s10 = s11 = s20 = s21 = s22 = 0.0
    for a in range(k):
        ea = e[a]
        a0 = y0[a]
        a1 = y1[a]
        a2 = y2[a]
        ey0 = ea * a0
        ey1 = ea * a1
        ey2 = ea * a2
        z += ea
        s0 += ey0
        s1 += ey1
        s2 += ey2
        s00 += ey0 * a0
        s10 += ey1 * a0
        s11 += ey1 * a1
        s20 += ey2 * a0
        s21 += ey2 * a1
        s22 += ey2 * a2
    return z, s0, s1, s2, s00, s10, s11, s20, s21, s22


# ---------------------------------------------------------------------------- 1D


@njit(cache=True)
def _point_1d(x, h, gamma, nodes, nbr, lam, tol, max_iter, values, grads, s):  # pragma: no cover
    """One 1D point. values (k,), grads (k, 1) out; s (>= 2, >= k) scratch."""
    k = nbr.shape[0]
    if k < 2:
        return STATUS_TOO_FEW, 0
    inv_h = 1.0 / h
    y0, g = s[0], s[1]
    for a in range(k):
        v = (x[0] - nodes[nbr[a], 0]) * inv_h
        y0[a] = v
        g[a] = gamma * (v * v)
    l0 = lam[0]
    j00 = z = 0.0
    iters = 0
    converged = False
    prev_rnorm = 1e300
    for it in range(max_iter + 1):
        for a in range(k):
            values[a] = l0 * y0[a] - g[a]
        _shifted_weights(values, k)
        z, r0, j00 = _moments1(values, y0, k)
        inv_z = 1.0 / z
        r0 *= inv_z
        rnorm = abs(r0)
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
        l0 -= r0 / w00
        if not np.isfinite(l0):
            lam[0] = l0
            return STATUS_NOT_CONVERGED, iters
    lam[0] = l0
    if not converged:
        return STATUS_NOT_CONVERGED, iters
    _normalise(values, k, z)
    if j00 <= _PIVOT_MIN:
        return STATUS_SINGULAR, iters
    c = inv_h / j00
    for a in range(k):
        grads[a, 0] = -values[a] * y0[a] * c
    return STATUS_OK, iters


# ---------------------------------------------------------------------------- 2D


@njit(cache=True, inline="always")
def _chol2(w00, w10, w11):  # pragma: no cover - compiled
    """Cholesky factor of a 2x2 SPD matrix, diagonal stored inverted; ok is False if not SPD."""
    if w00 <= _PIVOT_MIN:
        return False, 1.0, 0.0, 1.0
    l00 = np.sqrt(w00)
    l10 = w10 / l00
    t = w11 - l10 * l10
    if t <= _PIVOT_MIN:
        return False, 1.0, 0.0, 1.0
    return True, 1.0 / l00, l10, 1.0 / np.sqrt(t)


@njit(cache=True, inline="always")
def _csolve2(d00, l10, d11, b0, b1):  # pragma: no cover - compiled
    """Solve L L^T x = b with the factor of :func:`_chol2` (d = inverted diagonal)."""
    b0 = b0 * d00
    b1 = (b1 - l10 * b0) * d11
    b1 = b1 * d11
    b0 = (b0 - l10 * b1) * d00
    return b0, b1


@njit(cache=True)
def _point_2d(x, h, gamma, nodes, nbr, lam, tol, max_iter, values, grads, s):  # pragma: no cover
    """One 2D point. values (k,), grads (k, 2) out; s (>= 3, >= k) scratch."""
    k = nbr.shape[0]
    if k < 3:
        return STATUS_TOO_FEW, 0
    inv_h = 1.0 / h
    y0, y1, g = s[0], s[1], s[2]
    for a in range(k):
        n = nbr[a]
        v0 = (x[0] - nodes[n, 0]) * inv_h
        v1 = (x[1] - nodes[n, 1]) * inv_h
        y0[a] = v0
        y1[a] = v1
        g[a] = gamma * (v0 * v0 + v1 * v1)
    l0 = lam[0]
    l1 = lam[1]
    j00 = j10 = j11 = z = 0.0
    iters = 0
    converged = False
    prev_rnorm = 1e300
    for it in range(max_iter + 1):
        for a in range(k):
            values[a] = (l0 * y0[a] + l1 * y1[a]) - g[a]
        _shifted_weights(values, k)
        z, r0, r1, j00, j10, j11 = _moments2(values, y0, y1, k)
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
        # the step by the explicit inverse: one division instead of a chain of square
        # roots and divisions (13 % of the kernel); the pivot test is Cholesky's
        w00 = j00 + rnorm
        w11 = j11 + rnorm
        det = w00 * w11 - j10 * j10
        if not (w00 > _PIVOT_MIN and det > _PIVOT_MIN * w00):
            lam[0] = l0
            lam[1] = l1
            return STATUS_SINGULAR, iters
        inv_det = 1.0 / det
        s0 = (j10 * r1 - w11 * r0) * inv_det
        s1 = (j10 * r0 - w00 * r1) * inv_det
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
    ok, d00, l10, d11 = _chol2(j00, j10, j11)
    if not ok:
        return STATUS_SINGULAR, iters
    for a in range(k):
        s0, s1 = _csolve2(d00, l10, d11, y0[a], y1[a])
        c = -values[a] * inv_h
        grads[a, 0] = c * s0
        grads[a, 1] = c * s1
    return STATUS_OK, iters


# ---------------------------------------------------------------------------- 3D


@njit(cache=True, inline="always")
def _chol3(w00, w10, w11, w20, w21, w22):  # pragma: no cover - compiled
    """Cholesky factor of a 3x3 SPD matrix, diagonal stored inverted; ok is False if not SPD."""
    bad = (False, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0)
    if w00 <= _PIVOT_MIN:
        return bad
    l00 = np.sqrt(w00)
    l10 = w10 / l00
    l20 = w20 / l00
    t = w11 - l10 * l10
    if t <= _PIVOT_MIN:
        return bad
    l11 = np.sqrt(t)
    l21 = (w21 - l20 * l10) / l11
    t = w22 - l20 * l20 - l21 * l21
    if t <= _PIVOT_MIN:
        return bad
    return True, 1.0 / l00, l10, 1.0 / l11, l20, l21, 1.0 / np.sqrt(t)


@njit(cache=True, inline="always")
def _csolve3(d00, l10, d11, l20, l21, d22, b0, b1, b2):  # pragma: no cover - compiled
    """Solve L L^T x = b with the factor of :func:`_chol3` (d = inverted diagonal)."""
    b0 = b0 * d00
    b1 = (b1 - l10 * b0) * d11
    b2 = (b2 - l20 * b0 - l21 * b1) * d22
    b2 = b2 * d22
    b1 = (b1 - l21 * b2) * d11
    b0 = (b0 - l10 * b1 - l20 * b2) * d00
    return b0, b1, b2


@njit(cache=True)
def _point_3d(x, h, gamma, nodes, nbr, lam, tol, max_iter, values, grads, s):  # pragma: no cover
    """One 3D point. values (k,), grads (k, 3) out; s (>= 4, >= k) scratch."""
    k = nbr.shape[0]
    if k < 4:
        return STATUS_TOO_FEW, 0
    inv_h = 1.0 / h
    y0, y1, y2, g = s[0], s[1], s[2], s[3]
    for a in range(k):
        n = nbr[a]
        v0 = (x[0] - nodes[n, 0]) * inv_h
        v1 = (x[1] - nodes[n, 1]) * inv_h
        v2 = (x[2] - nodes[n, 2]) * inv_h
        y0[a] = v0
        y1[a] = v1
        y2[a] = v2
        g[a] = gamma * (v0 * v0 + v1 * v1 + v2 * v2)
    l0 = lam[0]
    l1 = lam[1]
    l2 = lam[2]
    j00 = j10 = j11 = j20 = j21 = j22 = z = 0.0
    iters = 0
    converged = False
    prev_rnorm = 1e300
    for it in range(max_iter + 1):
        for a in range(k):
            values[a] = (l0 * y0[a] + l1 * y1[a] + l2 * y2[a]) - g[a]
        _shifted_weights(values, k)
        z, r0, r1, r2, j00, j10, j11, j20, j21, j22 = _moments3(values, y0, y1, y2, k)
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
        # the step by the adjugate (one division); the pivot tests are Cholesky's:
        # w00, minor2 / w00 and det / minor2 are its squared pivots
        w00 = j00 + rnorm
        w11 = j11 + rnorm
        w22 = j22 + rnorm
        c00 = w11 * w22 - j21 * j21
        c10 = j20 * j21 - j10 * w22
        c20 = j10 * j21 - w11 * j20
        c11 = w00 * w22 - j20 * j20
        c21 = j10 * j20 - w00 * j21
        minor2 = w00 * w11 - j10 * j10
        det = w00 * c00 + j10 * c10 + j20 * c20
        if not (w00 > _PIVOT_MIN and minor2 > _PIVOT_MIN * w00 and det > _PIVOT_MIN * minor2):
            lam[0] = l0
            lam[1] = l1
            lam[2] = l2
            return STATUS_SINGULAR, iters
        inv_det = -1.0 / det
        s0 = (c00 * r0 + c10 * r1 + c20 * r2) * inv_det
        s1 = (c10 * r0 + c11 * r1 + c21 * r2) * inv_det
        s2 = (c20 * r0 + c21 * r1 + minor2 * r2) * inv_det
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
    ok, d00, l10, d11, l20, l21, d22 = _chol3(j00, j10, j11, j20, j21, j22)
    if not ok:
        return STATUS_SINGULAR, iters
    for a in range(k):
        s0, s1, s2 = _csolve3(d00, l10, d11, l20, l21, d22, y0[a], y1[a], y2[a])
        c = -values[a] * inv_h
        grads[a, 0] = c * s0
        grads[a, 1] = c * s1
        grads[a, 2] = c * s2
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
    # chunks of points (many per thread: balance), one scratch block per chunk
    nchunks = (m + _CHUNK - 1) // _CHUNK
    for c in prange(nchunks):
        q0 = c * _CHUNK
        q1 = min(m, q0 + _CHUNK)
        kmax = 1
        for q in range(q0, q1):
            kmax = max(kmax, offsets[q + 1] - offsets[q])
        s = np.empty((4, kmax))
        for q in range(q0, q1):
            o0 = offsets[q]
            o1 = offsets[q + 1]
            if d == 2:
                st, it = _point_2d(points[q], h[q], gamma[q], nodes, indices[o0:o1], lam[q], tol, max_iter,
                                   values[o0:o1], grads[o0:o1], s)
            elif d == 3:
                st, it = _point_3d(points[q], h[q], gamma[q], nodes, indices[o0:o1], lam[q], tol, max_iter,
                                   values[o0:o1], grads[o0:o1], s)
            elif d == 1:
                st, it = _point_1d(points[q], h[q], gamma[q], nodes, indices[o0:o1], lam[q], tol, max_iter,
                                   values[o0:o1], grads[o0:o1], s)
            else:
                st, it = _one_point_generic(points[q], h[q], gamma[q], nodes, indices[o0:o1], lam[q], tol,
                                            max_iter, values[o0:o1], grads[o0:o1])
            status[q] = st
            iterations[q] = it
    return values, grads, status, iterations
