"""numpy twin of the LME kernel, for small problems.

A small run (a few thousand material points) spends more time importing numba and
initialising it (about 0.5 s, :mod:`lmesim.core.jit`) than in all of its kernels. These
functions compute the same results with vectorised numpy, all points at once.
:func:`lme_evaluate` runs the same Newton iteration with the Polyak regularisation as
:mod:`lmesim.basis.kernels` (eqs 3.19-3.21; same stopping rule, iteration count, pivot
tests and failure statuses) on every point still iterating, with the neighbourhoods
padded to the longest one. (The small-problem neighbour search is scipy's KD-tree:
:func:`lmesim.basis.neighbours.find_neighbours_kdtree`.)

The results agree with the numba kernel to round-off (numpy's ``exp`` and summation
order against numba's; ``tests/basis/test_lean_kernel.py`` compares both with the
reference kernel). Lengths in metres.
"""

from __future__ import annotations

import numpy as np

from lmesim.basis.kernels_reference import STATUS_NOT_CONVERGED, STATUS_OK, STATUS_SINGULAR, STATUS_TOO_FEW

#: Smallest Cholesky pivot accepted (as in the numba kernels).
_PIVOT_MIN = 1e-300


def _cholesky(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched Cholesky factors of ``a`` (b, d, d) and whether each is positive definite (b,)."""
    b, d, _ = a.shape
    factor = np.zeros_like(a)
    ok = np.ones(b, dtype=bool)
    for j in range(d):
        s = a[:, j, j] - np.einsum("bk,bk->b", factor[:, j, :j], factor[:, j, :j])
        ok &= s > _PIVOT_MIN
        root = np.sqrt(np.where(ok, s, 1.0))
        factor[:, j, j] = root
        for i in range(j + 1, d):
            t = a[:, i, j] - np.einsum("bk,bk->b", factor[:, i, :j], factor[:, j, :j])
            factor[:, i, j] = t / root
    return factor, ok


def _cholesky_solve(factor: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve ``L L^T x = rhs`` for factors (b, d, d) and right-hand sides (b, ..., d)."""
    d = factor.shape[1]
    x = np.array(rhs, dtype=float, copy=True)
    extra = (slice(None),) + (None,) * (rhs.ndim - 2)
    for i in range(d):
        for k in range(i):
            x[..., i] -= factor[:, i, k][extra] * x[..., k]
        x[..., i] /= factor[:, i, i][extra]
    for i in range(d - 1, -1, -1):
        for k in range(i + 1, d):
            x[..., i] -= factor[:, k, i][extra] * x[..., k]
        x[..., i] /= factor[:, i, i][extra]
    return x


def lme_evaluate(points: np.ndarray, h: np.ndarray, gamma: np.ndarray, nodes: np.ndarray, offsets: np.ndarray,
                 indices: np.ndarray, lam: np.ndarray, tol: float,
                 max_iter: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """LME values and gradients at many points: the numpy twin of :func:`lmesim.basis.kernels.lme_evaluate`.

    Parameters
    ----------
    points : (m, d) evaluation points, metres
    h : (m,) characteristic length per point, metres
    gamma : (m,) dimensionless locality parameter (eq. 3.18)
    nodes : (n, d) node positions, metres
    offsets : (m + 1,) int64 CSR offsets into ``indices``
    indices : (nnz,) int64 neighbour node indices
    lam : (m, d) scaled multipliers: warm start in, solution out (as the kernel leaves them)
    tol : tolerance on the dimensionless residual |r| (relative to h)
    max_iter : Newton iterations before a point is not converged

    Returns
    -------
    values : (nnz,), grads : (nnz, d), status : (m,) int64, iterations : (m,) int64
    """
    m, d = points.shape
    nnz = indices.shape[0]
    counts = np.diff(offsets)
    width = int(counts.max()) if m else 0
    values = np.zeros(nnz)
    grads = np.zeros((nnz, d))
    status = np.full(m, STATUS_OK, dtype=np.int64)
    iterations = np.zeros(m, dtype=np.int64)
    status[counts < d + 1] = STATUS_TOO_FEW
    # padded (m, width) layout of the CSR rows: slot j of row q is entry offsets[q] + j
    slot = np.arange(width)
    valid = slot[None, :] < counts[:, None]
    entry = np.where(valid, offsets[:-1, None] + slot[None, :], 0)
    y = np.where(valid[..., None], (points[:, None, :] - nodes[indices[entry]]) / h[:, None, None], 0.0)
    quad = gamma[:, None] * np.sum(y * y, axis=2)  # gamma |y_a|^2, (m, width)
    active = np.flatnonzero(status == STATUS_OK)
    prev_rnorm = np.full(m, 1e300)
    eye = np.eye(d)
    for it in range(max_iter + 1):
        if active.size == 0:
            break
        ya, va = y[active], valid[active]
        f = np.where(va, np.einsum("qad,qd->qa", ya, lam[active]) - quad[active], -np.inf)
        e = np.exp(f - f.max(axis=1, keepdims=True))
        p = e / e.sum(axis=1, keepdims=True)  # (a, width), zero on the padding
        r = np.einsum("qa,qad->qd", p, ya)
        jac = np.einsum("qa,qai,qaj->qij", p, ya, ya) - r[:, :, None] * r[:, None, :]
        rnorm = np.sqrt(np.sum(r * r, axis=1))
        iterations[active] = it
        stop = (rnorm < tol) | ((rnorm < 1e3 * tol) & (rnorm > 0.5 * prev_rnorm[active]))
        done = active[stop]
        if done.size:
            factor, ok = _cholesky(jac[stop])
            status[done[~ok]] = STATUS_SINGULAR
            good = done[ok]
            pg = p[stop][ok]
            # grad p_a = -p_a J^{-1} y_a / h (Arroyo & Ortiz 2006)
            solved = _cholesky_solve(factor[ok], y[good])
            g = -(pg[..., None] * solved) / h[good, None, None]
            take = valid[good]
            values[entry[good][take]] = pg[take]
            grads[entry[good][take]] = g[take]
        going = ~stop
        if it == max_iter:
            status[active[going]] = STATUS_NOT_CONVERGED
            break
        active, r, jac, rnorm = active[going], r[going], jac[going], rnorm[going]
        prev_rnorm[active] = rnorm
        # Polyak-regularised Newton step (eq. 3.21): (J + |r| I) dlam = -r
        factor, ok = _cholesky(jac + rnorm[:, None, None] * eye)
        status[active[~ok]] = STATUS_SINGULAR
        step = _cholesky_solve(factor[ok], -r[ok])
        active = active[ok]
        lam[active] += step
        finite = np.all(np.isfinite(lam[active]), axis=1)
        status[active[~finite]] = STATUS_NOT_CONVERGED
        active = active[finite]
    return values, grads, status, iterations
