"""Reference LME kernel: the generic-dimension implementation before the lean kernels.

Kept unchanged (apart from its name) as the test reference of
:func:`lmesim.basis.kernels.lme_evaluate` (``tests/basis/test_lean_kernel.py``) and for
the "previous path" column of ``benchmarks/bench_basis.py``; it also serves points of
more than three dimensions. The equations are those of :mod:`lmesim.basis.kernels`.
It recomputes ``(x - x_a)/h`` twice per Newton iteration and allocates its small work
arrays per point, which is what the lean kernels avoid.
"""

from __future__ import annotations

import numpy as np

from lmesim.core.jit import njit, prange

#: Status codes returned per point (re-exported by :mod:`lmesim.basis.kernels`).
STATUS_OK = 0
STATUS_NOT_CONVERGED = 1
STATUS_SINGULAR = 2
STATUS_TOO_FEW = 3


@njit(cache=True, inline="always")
def _solve_small(a, b, d):  # pragma: no cover - compiled
    """Solve the SPD system ``a x = b`` (d <= 3) by Cholesky, in place.

    Returns False when ``a`` is not numerically positive definite.
    """
    # a: (d, d) overwritten by its Cholesky factor; b: (d,) overwritten by x.
    for j in range(d):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if s <= 1e-300:
            return False
        s = np.sqrt(s)
        a[j, j] = s
        for i in range(j + 1, d):
            t = a[i, j]
            for k in range(j):
                t -= a[i, k] * a[j, k]
            a[i, j] = t / s
    _cholesky_solve(a, b, d)
    return True


@njit(cache=True)
def _one_point(x, h, gamma, nodes, nbr, lam, tol, max_iter, values, grads):  # pragma: no cover
    """LME values and gradients at one point; returns (status, iterations).

    x: (d,); nodes: (n, d); nbr: (k,) neighbour node indices; lam: (d,) in/out;
    values: (k,) out; grads: (k, d) out.
    """
    d = x.shape[0]
    k = nbr.shape[0]
    if k < d + 1:
        return STATUS_TOO_FEW, 0
    inv_h = 1.0 / h
    r = np.zeros(d)
    jac = np.zeros((d, d))
    work = np.zeros((d, d))
    step = np.zeros(d)
    iters = 0
    converged = False
    prev_rnorm = 1e300
    for it in range(max_iter + 1):
        # Shape function values at the current multiplier (shifted exponentials).
        fmax = -1e300
        for a in range(k):
            f = 0.0
            dist2 = 0.0
            for i in range(d):
                y = (x[i] - nodes[nbr[a], i]) * inv_h
                dist2 += y * y
                f += lam[i] * y
            f -= gamma * dist2
            values[a] = f
            if f > fmax:
                fmax = f
        z = 0.0
        for a in range(k):
            e = np.exp(values[a] - fmax)
            values[a] = e
            z += e
        for a in range(k):
            values[a] /= z
        # Residual r = d log Z / d lam and Hessian J (section 3.2).
        for i in range(d):
            r[i] = 0.0
            for j in range(d):
                jac[i, j] = 0.0
        for a in range(k):
            pa = values[a]
            for i in range(d):
                yi = (x[i] - nodes[nbr[a], i]) * inv_h
                r[i] += pa * yi
                for j in range(i + 1):
                    yj = (x[j] - nodes[nbr[a], j]) * inv_h
                    jac[i, j] += pa * yi * yj
        rnorm = 0.0
        for i in range(d):
            rnorm += r[i] * r[i]
        rnorm = np.sqrt(rnorm)
        for i in range(d):
            for j in range(i + 1):
                jac[i, j] -= r[i] * r[j]
                jac[j, i] = jac[i, j]
        iters = it
        # Converged, or stalled at round-off just above the tolerance.
        if rnorm < tol or (rnorm < 1e3 * tol and rnorm > 0.5 * prev_rnorm):
            converged = True
            break
        prev_rnorm = rnorm
        if it == max_iter:
            break
        # Polyak-regularised Newton step (eq. 3.21).
        for i in range(d):
            for j in range(d):
                work[i, j] = jac[i, j]
            work[i, i] += rnorm
            step[i] = -r[i]
        if not _solve_small(work, step, d):
            return STATUS_SINGULAR, iters
        for i in range(d):
            lam[i] += step[i]
            if not np.isfinite(lam[i]):
                return STATUS_NOT_CONVERGED, iters
    if not converged:
        return STATUS_NOT_CONVERGED, iters
    # Gradients: grad p_a = -p_a J^{-1} y_a / h.
    for i in range(d):
        for j in range(d):
            work[i, j] = jac[i, j]
    # Factor once, then back-substitute per neighbour.
    for a in range(k):
        for i in range(d):
            step[i] = (x[i] - nodes[nbr[a], i]) * inv_h
        if a == 0:
            for i in range(d):
                for j in range(d):
                    work[i, j] = jac[i, j]
            if not _solve_small(work, step, d):
                return STATUS_SINGULAR, iters
        else:
            _cholesky_solve(work, step, d)
        for i in range(d):
            grads[a, i] = -values[a] * step[i] * inv_h
    return STATUS_OK, iters


@njit(cache=True, inline="always")
def _cholesky_solve(l, b, d):  # pragma: no cover - compiled
    """Solve with a Cholesky factor already stored in the lower triangle of ``l``."""
    for i in range(d):
        t = b[i]
        for k in range(i):
            t -= l[i, k] * b[k]
        b[i] = t / l[i, i]
    for i in range(d - 1, -1, -1):
        t = b[i]
        for k in range(i + 1, d):
            t -= l[k, i] * b[k]
        b[i] = t / l[i, i]


@njit(cache=True, parallel=True)
def lme_evaluate_reference(points, h, gamma, nodes, offsets, indices, lam, tol, max_iter):  # pragma: no cover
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
        st, it = _one_point(
            points[q], h[q], gamma[q], nodes, indices[o0:o1], lam[q], tol, max_iter,
            values[o0:o1], grads[o0:o1],
        )
        status[q] = st
        iterations[q] = it
    return values, grads, status, iterations
