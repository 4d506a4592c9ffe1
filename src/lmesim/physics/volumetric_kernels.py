"""Numba kernels of the patch-projected volumetric energy (:mod:`lmesim.physics.volumetric`).

One pass per quantity over the points or the shape-function entries, in place on the
constitutive result: the numpy version of the same algebra (temporaries of (m, 3, 3, 3, 3)
and ``np.add.at``) cost 3.5 times the body's own evaluation on the 500-point Taylor bar.
The reductions into patches are serial (a point adds to its patch: no races); the per-point
work is parallel.
"""

from __future__ import annotations

import math

import numpy as np

from lmesim.core.jit import njit, prange
from lmesim.materials.update import volumetric_energy


@njit(cache=True, inline="always")
def _det_inv_t(F, out):  # pragma: no cover - compiled
    """det F, and F^-T into ``out`` (3, 3)."""
    c00 = F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1]
    c01 = F[1, 2] * F[2, 0] - F[1, 0] * F[2, 2]
    c02 = F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0]
    det = F[0, 0] * c00 + F[0, 1] * c01 + F[0, 2] * c02
    inv = 1.0 / det
    # cofactor matrix / det = F^-T
    out[0, 0] = c00 * inv
    out[0, 1] = c01 * inv
    out[0, 2] = c02 * inv
    out[1, 0] = (F[0, 2] * F[2, 1] - F[0, 1] * F[2, 2]) * inv
    out[1, 1] = (F[0, 0] * F[2, 2] - F[0, 2] * F[2, 0]) * inv
    out[1, 2] = (F[0, 1] * F[2, 0] - F[0, 0] * F[2, 1]) * inv
    out[2, 0] = (F[0, 1] * F[1, 2] - F[0, 2] * F[1, 1]) * inv
    out[2, 1] = (F[0, 2] * F[1, 0] - F[0, 0] * F[1, 2]) * inv
    out[2, 2] = (F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]) * inv
    return det


@njit(cache=True, parallel=True)
def patch_point_terms(F, T, elastic, phi, psi, M_inv, patch, weights, kappa_s, value, free_energy, dWdT, rho_eta,
                      P):  # pragma: no cover - compiled
    """The patch projection at the points, applied in place to the constitutive result.

    F : (m, 3, 3); T : (m,) K; phi, psi : (m, r) the patch polynomials and their duals; patch : (m,);
    M_inv : (P, r, r) the patches' inverse moment matrices; weights : (m,) m^3; kappa_s : the stabilisation
    modulus, Pa. Adds ``U(thetabar) - U(theta) + kappa_s/2 delta^2`` (``delta = theta - thetabar``) to
    ``value`` and ``free_energy``, the T-derivative of the first part to ``dWdT`` (and minus it to
    ``rho_eta``), ``(pressure - U_theta(theta) + kappa_s delta) F^-T`` to ``P``. The projection is
    W-orthogonal, so the gradient of the stabilisation in theta is pointwise, ``w kappa_s delta``, and its
    Hessian ``kappa_s (W - W Pi)``: the patch part ``-kappa_s M_inv`` goes into H.

    Returns (FiT (m, 3, 3), U0 (6, m), U1 (6, m), pressure (m,), H (P, r, r), delta (m,)).
    """
    m = F.shape[0]
    r = phi.shape[1]
    n_patches = M_inv.shape[0]
    FiT = np.empty((m, 3, 3))
    theta = np.empty(m)
    for q in prange(m):
        theta[q] = math.log(_det_inv_t(F[q], FiT[q]))
    coef = np.zeros((n_patches, r))
    for q in range(m):
        for k in range(r):
            coef[patch[q], k] += weights[q] * psi[q, k] * theta[q]
    U0 = np.empty((6, m))
    U1 = np.empty((6, m))
    delta = np.empty(m)
    for q in prange(m):
        bar = 0.0
        for k in range(r):
            bar += phi[q, k] * coef[patch[q], k]
        a = volumetric_energy(theta[q], T[q], elastic)
        b = volumetric_energy(bar, T[q], elastic)
        for j in range(6):
            U0[j, q] = a[j]
            U1[j, q] = b[j]
        dq = theta[q] - bar
        delta[q] = dq
        stab = 0.5 * kappa_s * dq * dq
        value[q] += b[0] - a[0] + stab
        free_energy[q] += b[0] - a[0] + stab
        dWdT[q] += b[3] - a[3]
        rho_eta[q] -= b[3] - a[3]
    g = np.zeros((n_patches, r))
    H = np.zeros((n_patches, r, r))
    for q in range(m):
        c = patch[q]
        for k in range(r):
            g[c, k] += weights[q] * U1[1, q] * psi[q, k]
            for l in range(r):
                H[c, k, l] += weights[q] * U1[2, q] * psi[q, k] * psi[q, l]
    for c in range(n_patches):
        for k in range(r):
            for l in range(r):
                H[c, k, l] -= kappa_s * M_inv[c, k, l]
    pressure = np.empty(m)
    for q in prange(m):
        pr = 0.0
        for k in range(r):
            pr += phi[q, k] * g[patch[q], k]
        pressure[q] = pr
        s = pr - U0[1, q] + kappa_s * delta[q]
        for i in range(3):
            for j in range(3):
                P[q, i, j] += s * FiT[q, i, j]
    return FiT, U0, U1, pressure, H, delta


@njit(cache=True)
def patch_entry_terms(FiT, weights, phi, psi, U1, offsets, grads, hoop, values, slot, n_slots, dim, thermal,
                      axisymmetric):  # pragma: no cover - compiled
    """The patch moments by entry node: bvec (E, r, d) ``sum_q w_q phi_k F_q^-T : dF_q/du_a`` and
    tvec (E, r) ``sum_q w_q U_thetaT psi_k N_a(x_q)`` (zeros unless ``thermal``)."""
    m = FiT.shape[0]
    r = phi.shape[1]
    bvec = np.zeros((n_slots, r, dim))
    tvec = np.zeros((n_slots, r))
    for q in range(m):
        w = weights[q]
        ct = w * U1[4, q]
        for e in range(offsets[q], offsets[q + 1]):
            s = slot[e]
            for i in range(dim):
                acc = 0.0
                for K in range(dim):
                    acc += FiT[q, i, K] * grads[e, K]
                if i == 0 and axisymmetric:
                    acc += FiT[q, 2, 2] * hoop[e]
                acc *= w
                for k in range(r):
                    bvec[s, k, i] += acc * phi[q, k]
            if thermal:
                for k in range(r):
                    tvec[s, k] += ct * psi[q, k] * values[e]
    return bvec, tvec


@njit(cache=True, parallel=True)
def patch_point_tangent(FiT, U0, U1, pressure, delta, kappa_s, A, dPdT, d2WdT2):  # pragma: no cover - compiled
    """In place: ``A += (kappa_s - U0_thth) F^-T (x) F^-T + (pressure - U0_th + kappa_s delta) d(F^-T)/dF``,
    ``dPdT -= U0_thT F^-T``, ``d2WdT2 += U1_TT - U0_TT`` (with ``d(F^-T)_iJ/dF_kL = -FiT_kJ FiT_iL``)."""
    m = FiT.shape[0]
    for q in prange(m):
        a = U0[2, q] - kappa_s
        b = pressure[q] - U0[1, q] + kappa_s * delta[q]
        for i in range(3):
            for J in range(3):
                fij = FiT[q, i, J]
                for k in range(3):
                    for L in range(3):
                        A[q, i, J, k, L] += -a * fij * FiT[q, k, L] - b * FiT[q, k, J] * FiT[q, i, L]
                dPdT[q, i, J] -= U0[4, q] * fij
        d2WdT2[q] += U1[5, q] - U0[5, q]
