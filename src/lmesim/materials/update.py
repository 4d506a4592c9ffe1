"""Variational constitutive update of finite-strain J2 thermo-visco-plasticity.

One material point, one step ``n -> n+1`` (Ortiz & Stainier 1999; Yang, Stainier &
Ortiz 2006; thesis eqs 2.51-2.57, formulation notes section 2). Given ``F`` and ``T`` at
``n+1`` and the state at ``n``, the incremental energy density is

``W_n(F, T) = min over (F^p, p) of  W^e(F F^p^-1, T) + W^p(p, T) + W^T(T) - W_n
              + rho0 eta_n (T - T_n) + (T/T_n) [D(p) - D(p_n)] + dt psi*_v((T/T_n)(p - p_n)/dt)``

with the Hencky energy ``W^e = s(T) [mu |dev e|^2 + kappa/2 (tr e)^2] - 3 kappa alpha (T - T_sf) tr e``,
``e = 1/2 log(F^eT F^e)``, ``s(T) = 1 - c_E (T - T_r)`` (temperature-dependent moduli,
``c_E = 0`` by default; ``T_sf`` the stress-free temperature, ``T_r`` unless the
analysis sets it, e.g. to the initial temperature of a hot start), and the heat-capacity
energy ``W^T = rho0 c [(T - T_r) - T log(T/T_r)]``. Tabulated data (``Material.pack`` appends their
blocks): ``W^T`` integrated exactly for a tabulated ``c(T)`` (:func:`capacity_energy`), ``s(T) =
E(T) / E(T_r)`` for a tabulated E and the thermal strain ``int alpha dT`` for a tabulated alpha
(:func:`thermal_functions`), a flow-stress factor ``g(T)`` on every plastic energy (:func:`flow_factor`).
The flow-stress laws are true-stress laws: ``W^p``, ``D`` and ``psi*_v`` are per thermally
dilated volume and carry the factor ``J_th = exp(3 alpha (T - T_sf) / s)`` (at T for ``W^p``,
at T_n for the dissipated parts), so that they bound ``tau / J_th``.
The plastic flow ``F^p_{n+1} = exp(sqrt(3/2) dp N) F^p_n`` (exponential map) keeps
``det F^p = 1``; ``N`` is the unit deviatoric direction of the trial log strain, which is
optimal, so the minimisation reduces to one convex scalar problem in ``dp >= 0``.

Because the reduced energy is an isotropic function of the trial elastic right
Cauchy-Green tensor ``C^e_tr = F^p_n^-T F^T F F^p_n^-1``, all derivatives follow from
the spectral calculus of symmetric functions of its eigenvalues; the second derivatives
include the implicit dependence of ``dp`` on ``(F, T)``, so they are the exact
(consistent) Hessian of ``W_n`` and symmetric by construction.

With classic Taylor-Quinney heating (``elastic[HEATING] = 1``, ``Material.heating =
"taylor_quinney"``) the dissipated parts are not thermally scaled: ``T/T_n`` is replaced by
1, so ``D`` and ``psi*_v`` are evaluated at ``T_n`` and carry no ``T``-dependence. The
``T``-stationarity of ``W_n`` is then the entropy balance without a source,
``rho0 T_n (eta - eta_n) = 0``; the caller adds the heat source ``beta_TQ tau_Mises dp``
(:class:`lmesim.materials.state.UpdateResult`). The potential and its Hessian stay exact
and symmetric for what they contain.

Units: Pa (= J/m^3) for energies per reference volume, K, s.
"""

from __future__ import annotations

import math

import numpy as np

from lmesim.core.jit import njit, prange
from lmesim.materials.flow_stress import frozen_terms, law_terms
from lmesim.materials.tables import capacity_eval, cubic_eval

#: Indices into the packed elastic/thermal parameter vector (see Material.pack). HEATING is
#: 0 for the variational heating, 1 for the classic Taylor-Quinney form (see below).
#: CAP_TABLE, S_TABLE, ALPHA_TABLE and YIELD_TABLE hold the offsets (0: none) of the blocks
#: of the temperature tables appended after the first N_ELASTIC slots
#: (:mod:`lmesim.materials.tables`): rho0 c(T) (piecewise linear), s(T) = E(T) / E(T_r),
#: alpha(T) and the flow-stress factor g(T) (monotone cubics).
MU, KAPPA, ALPHA, C_E, T_REF, RHO_C, KAPPA0, HEATING, T_SF, CAP_TABLE, S_TABLE, ALPHA_TABLE, YIELD_TABLE = range(13)
#: length of the packed elastic/thermal vector before its table blocks
N_ELASTIC = 13
SQ32 = math.sqrt(1.5)

#: status codes of the update
OK, BAD_JACOBIAN, NOT_CONVERGED, MODULI_VANISH = 0, 1, 2, 3


@njit(cache=True)
def _eig_sym3(a: np.ndarray) -> tuple:
    """Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations.

    Returns (values (3,), vectors (3, 3) as columns).
    """
    m = a.copy()
    v = np.eye(3)
    for _sweep in range(50):
        off = m[0, 1] ** 2 + m[0, 2] ** 2 + m[1, 2] ** 2
        scale = m[0, 0] ** 2 + m[1, 1] ** 2 + m[2, 2] ** 2
        if off <= 1e-36 * scale or off == 0.0:
            break
        for p in range(2):
            for q in range(p + 1, 3):
                apq = m[p, q]
                if apq == 0.0:
                    continue
                theta = (m[q, q] - m[p, p]) / (2.0 * apq)
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(3):
                    mkp, mkq = m[k, p], m[k, q]
                    m[k, p] = c * mkp - s * mkq
                    m[k, q] = s * mkp + c * mkq
                for k in range(3):
                    mpk, mqk = m[p, k], m[q, k]
                    m[p, k] = c * mpk - s * mqk
                    m[q, k] = s * mpk + c * mqk
                for k in range(3):
                    vkp, vkq = v[k, p], v[k, q]
                    v[k, p] = c * vkp - s * vkq
                    v[k, q] = s * vkp + c * vkq
    return np.array([m[0, 0], m[1, 1], m[2, 2]]), v


@njit(cache=True)
def _inv3(a: np.ndarray) -> np.ndarray:
    out = np.empty((3, 3))
    out[0, 0] = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    out[0, 1] = a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]
    out[0, 2] = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    out[1, 0] = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    out[1, 1] = a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]
    out[1, 2] = a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]
    out[2, 0] = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    out[2, 1] = a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]
    out[2, 2] = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    det = a[0, 0] * out[0, 0] + a[0, 1] * out[1, 0] + a[0, 2] * out[2, 0]
    return out / det


@njit(cache=True, inline="always")
def _mm(a: np.ndarray, b: np.ndarray, out: np.ndarray, ta: bool = False) -> np.ndarray:
    """out = a @ b (or a^T @ b) for 3x3 arrays, without a BLAS call."""
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += (a[k, i] if ta else a[i, k]) * b[k, j]
            out[i, j] = acc
    return out


@njit(cache=True, inline="always")
def modulus_factor(T, elastic):
    """``s(T)`` scaling the moduli, with ``s'``, ``s''``: ``E(T) / E(T_r)`` of a tabulated E (monotone
    cubic), else ``1 - c_E (T - T_r)``."""
    o = int(elastic[S_TABLE])
    if o > 0:
        s, s1, s2, _ = cubic_eval(elastic, o, T)
        return s, s1, s2
    c_e = elastic[C_E]
    return 1.0 - c_e * (T - elastic[T_REF]), -c_e, 0.0


@njit(cache=True, inline="always")
def thermal_functions(T, elastic):
    """``(s, s', s'', m, m', m'')``: the modulus factor and the thermal-stress function ``m(T)`` of
    ``U = s kappa theta^2 / 2 - 3 kappa0 m theta``, with T-derivatives.

    ``m = eps_th(T)``, the free linear thermal strain ``int_{T_sf}^T alpha dT`` (``alpha (T - T_sf)``
    for a constant alpha, a tabulated alpha's monotone cubic integrated otherwise), times ``s(T)``
    when E is tabulated: then the stress is ``kappa(T) (theta - 3 eps_th)`` and the free dilatation
    ``3 eps_th``, whatever E does. Without an E table the thesis's form holds, ``m = alpha (T - T_sf)``
    unscaled, free dilatation ``3 alpha (T - T_sf) / s``.
    """
    s, s1, s2 = modulus_factor(T, elastic)
    o = int(elastic[ALPHA_TABLE])
    if o > 0:
        a, a1, _, integral = cubic_eval(elastic, o, T)
        eps = integral - cubic_eval(elastic, o, elastic[T_SF])[3]
        e1, e2 = a, a1
    else:
        alpha = elastic[ALPHA]
        eps, e1, e2 = alpha * (T - elastic[T_SF]), alpha, 0.0
    if int(elastic[S_TABLE]) > 0:
        return s, s1, s2, s * eps, s1 * eps + s * e1, s2 * eps + 2.0 * s1 * e1 + s * e2
    return s, s1, s2, eps, e1, e2


@njit(cache=True, inline="always")
def capacity_energy(T, elastic):
    """The heat-capacity energy ``W^T(T)`` with ``dW^T/dT``, ``d2W^T/dT2``, J/m^3 (T > 0).

    Constant ``rho0 c``: ``W^T = rho0 c [(T - T_r) - T log(T / T_r)]``. Tabulated ``rho0 c(T)``
    (piecewise linear): ``W^T = int_{T_r}^T rho0 c dT - T int_{T_r}^T rho0 c / T dT``, exact on
    the linear pieces, so that ``-T d2W^T/dT2 = rho0 c(T)``, the entropy ``-dW^T/dT`` is zero at
    ``T_r`` and the internal energy ``W^T - T dW^T/dT = int_{T_r}^T rho0 c dT``.
    """
    Tr = elastic[T_REF]
    o = int(elastic[CAP_TABLE])
    if o > 0:
        y, c0, c1 = capacity_eval(elastic, o, T)
        _, r0, r1 = capacity_eval(elastic, o, Tr)
        return (c0 - r0) - T * (c1 - r1), -(c1 - r1), -y / T
    rho_c = elastic[RHO_C]
    return rho_c * ((T - Tr) - T * math.log(T / Tr)), -rho_c * math.log(T / Tr), -rho_c / T


@njit(cache=True, inline="always")
def flow_factor(T, elastic):
    """The tabulated flow-stress factor ``g(T)`` with ``g'``, ``g''`` (1, 0, 0 without a table)."""
    o = int(elastic[YIELD_TABLE])
    if o > 0:
        g, g1, g2, _ = cubic_eval(elastic, o, T)
        return g, g1, g2
    return 1.0, 0.0, 0.0


@njit(cache=True, inline="always")
def volumetric_energy(theta, T, elastic):
    """The volumetric part ``U(theta, T)`` of the elastic energy and its derivatives, J/m^3.

    ``W^e = s(T) mu |dev e|^2 + U(tr e, T)`` with ``U = s(T) kappa theta^2 / 2 - 3 kappa0 m(T) theta``
    (:func:`thermal_functions`: ``m = alpha (T - T_sf)`` for constant data, the thesis's form) and
    ``theta = tr e = log J`` (the plastic flow is isochoric): everything in ``W_n`` that depends on ``J``
    (formulation notes section 2). With a tabulated E or alpha the square is completed,
    ``U = s kappa / 2 (theta - theta_th)^2``, ``theta_th = 3 kappa0 m / (s kappa)`` the free dilatation:
    ``+ 9 kappa0^2 m^2 / (2 s kappa)``, a function of T alone (no stress, no u-T coupling), so that a free
    body's energy is the heat-capacity energy alone and its heat capacity is the c table (the thesis's form
    adds ``-T d2/dT2 (-9 kappa0^2 m^2 / (2 s kappa))``: with the steep alpha and E of steel tables that
    made the heat capacity of the free body 33 % low at 600 C, and negative on 5 K steps of alpha).
    The locking-free body (:mod:`lmesim.physics.volumetric`) evaluates it at a patch-averaged ``J``;
    keep it the one place that defines the volumetric energy.

    Returns (U, dU/dtheta, d2U/dtheta2, dU/dT, d2U/dtheta dT, d2U/dT2).
    """
    kappa, kappa0 = elastic[KAPPA], elastic[KAPPA0]
    s, s_T, s_TT, m, m_T, m_TT = thermal_functions(T, elastic)
    thermal = 3.0 * kappa0 * m
    U = 0.5 * s * kappa * theta * theta - thermal * theta
    U_th = s * kappa * theta - thermal
    U_thth = s * kappa
    U_T = 0.5 * s_T * kappa * theta * theta - 3.0 * kappa0 * m_T * theta
    U_thT = s_T * kappa * theta - 3.0 * kappa0 * m_T
    U_TT = 0.5 * s_TT * kappa * theta * theta - 3.0 * kappa0 * m_TT * theta
    if int(elastic[S_TABLE]) > 0 or int(elastic[ALPHA_TABLE]) > 0:
        # g = c m^2 / s, c = 9 kappa0^2 / (2 kappa): the completed square
        c = 4.5 * kappa0 * kappa0 / kappa
        q = m / s
        q_T = (m_T - q * s_T) / s
        q_TT = (m_TT - 2.0 * q_T * s_T - q * s_TT) / s
        U += c * m * q
        U_T += c * (m_T * q + m * q_T)
        U_TT += c * (m_TT * q + 2.0 * m_T * q_T + m * q_TT)
    return U, U_th, U_thth, U_T, U_thT, U_TT


@njit(cache=True)
def _plastic_terms(dp, r, s, mu, T, Tn, dt, pn, kinds, params, frozen):
    """Objective derivative f = dE/d(dp) and curvature E_dd at dp, plus the pieces reused later.

    T is the temperature that scales the dissipation (T of the step, or T_n for the
    classic Taylor-Quinney heating, where the scaling is 1).
    """
    q = T * dp / (Tn * dt)
    Wp, D, V = law_terms(kinds, params, frozen, pn + dp, q)
    ratio = T / Tn
    f = -SQ32 * 2.0 * s * mu * (r - SQ32 * dp) + Wp[1] + ratio * (D[1] + V[1])
    fd = 3.0 * s * mu + Wp[2] + ratio * (D[2] + V[2] * T / (Tn * dt))
    return f, fd, Wp, D, V, q


@njit(cache=True)
def update_point(F, T, Fp_n, p_n, T_n, rho_eta_n, W_n, dt, elastic, kinds, params, trans, widths, w,
                 P, A4, dPdT, Fp_new, scalars):
    """Update one material point; writes P (3,3), A4 = dP/dF (3,3,3,3), dPdT (3,3), Fp_new (3,3).

    w : the point's flow-stress factor for this step, constant within it (1: the law itself; the
    in-plane yield left by a given torsional shear, :mod:`lmesim.physics.friction`): it multiplies
    every plastic energy, as ``g(T)`` does.

    scalars (10,) receives: [value W_n(F,T), dW_n/dT, d2W_n/dT2, p_new, rho_eta_new,
    W_new (free energy), dissipated energy of the step (J/m^3), Kirchhoff Mises stress (Pa),
    dp, status].
    """
    mu = elastic[MU]
    Ainv = _inv3(Fp_n)
    Fe = _mm(F, Ainv, np.empty((3, 3)))
    Ce = _mm(Fe, Fe, np.empty((3, 3)), True)
    detF = (F[0, 0] * (F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1]) - F[0, 1] * (F[1, 0] * F[2, 2] - F[1, 2] * F[2, 0])
            + F[0, 2] * (F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0]))
    if not (detF > 0.0) or not (T > 0.0):
        scalars[:] = np.nan
        scalars[9] = BAD_JACOBIAN
        return
    # s(T): E(T) / E(T_r) (a positive table stays positive) or the linear 1 - c_E (T - T_r), refused below 0.05
    s, s_T, s_TT, m, m_T, m_TT = thermal_functions(T, elastic)
    s_n, _, _, m_n, _, _ = thermal_functions(T_n, elastic)
    floor = 0.0 if int(elastic[S_TABLE]) > 0 else 0.05
    if not (min(s, s_n) > floor):
        scalars[:] = np.nan
        scalars[9] = MODULI_VANISH
        return
    lam, Q = _eig_sym3(Ce)
    eps = np.empty(3)
    for i in range(3):
        eps[i] = 0.5 * math.log(lam[i])
    theta = eps[0] + eps[1] + eps[2]
    dev = eps - theta / 3.0
    r = math.sqrt(dev[0] ** 2 + dev[1] ** 2 + dev[2] ** 2)
    N = dev / r if r > 0.0 else np.zeros(3)
    # classic Taylor-Quinney heating: the dissipation is not scaled by T / T_n (Tq = T_n)
    classic = elastic[HEATING] != 0.0
    Tq = T_n if classic else T

    # the laws give true (Cauchy-like) stresses: scale their energies from the thermally
    # dilated volume to the reference one, J_th = exp(v), v = 3 m(T) / s(T) (= 3 alpha (T - T_sf) / s
    # for constant data), times the tabulated flow-stress factor g(T) (1 without a table)
    v1 = 3.0 * (m_T * s - m * s_T) / (s * s)
    v2 = 3.0 * (m_TT * s - m * s_TT) / (s * s) - 2.0 * s_T * v1 / s
    Jth = math.exp(3.0 * m / s)
    g, g_T, g_TT = flow_factor(T, elastic)
    J1, J2 = v1 * Jth, (v2 + v1 * v1) * Jth
    vol = (w * g * Jth, w * (g_T * Jth + g * J1), w * (g_TT * Jth + 2.0 * g_T * J1 + g * J2),
           w * flow_factor(T_n, elastic)[0] * math.exp(3.0 * m_n / s_n))
    frozen = frozen_terms(kinds, params, trans, widths, T, T_n, p_n, vol)

    # --- scalar return map: minimise over dp >= 0 (safeguarded Newton on a monotone f)
    status = OK
    dp = 0.0
    f0, fd0, Wp, D, V, q = _plastic_terms(0.0, r, s, mu, Tq, T_n, dt, p_n, kinds, params, frozen)
    plastic = f0 < 0.0 and r > 0.0
    if plastic:
        # Newton on u = log(dp), safeguarded by bisection: f(e^u) is smooth in u even for
        # power-type viscous laws (psi'' -> inf as dp -> 0), and monotone increasing.
        hi = r / SQ32
        u_hi = math.log(hi)
        u_lo = u_hi - 70.0
        tau_tr = SQ32 * 2.0 * s * mu * r
        x = -f0 / fd0 if fd0 > 0.0 else 0.0
        u = math.log(x) if 0.0 < x < hi else u_hi - 1.0
        converged = False
        f, fd, Wp, D, V, q = _plastic_terms(math.exp(u_lo), r, s, mu, Tq, T_n, dt, p_n, kinds, params, frozen)
        if f >= 0.0:  # the flow is below e^-70 of the full relaxation: negligible
            u = u_lo
            converged = True
        for _it in range(200):
            if converged:
                break
            x = math.exp(u)
            f, fd, Wp, D, V, q = _plastic_terms(x, r, s, mu, Tq, T_n, dt, p_n, kinds, params, frozen)
            if abs(f) <= 1e-15 * tau_tr:
                converged = True
                break
            if f > 0.0:
                u_hi = u
            else:
                u_lo = u
            du = -f / (fd * x) if fd > 0.0 else 0.0
            if u_hi - u_lo <= 1e-14 * max(1.0, abs(u)) or abs(du) <= 1e-15 * max(1.0, abs(u)):
                converged = True
                break
            un = u + du
            u = un if u_lo < un < u_hi else 0.5 * (u_lo + u_hi)
        dp = math.exp(u)
        if not converged:  # converged exits leave the terms evaluated at dp already
            status = NOT_CONVERGED
            f, fd, Wp, D, V, q = _plastic_terms(dp, r, s, mu, Tq, T_n, dt, p_n, kinds, params, frozen)
    D_n = law_terms(kinds, params, frozen, p_n, 0.0)[1][0]

    # --- reduced energy in (r, theta, T) and its derivatives
    re = r - SQ32 * dp
    Wdev = mu * re * re
    U, W_th, W_thth, U_T, W_thT, U_TT = volumetric_energy(theta, T, elastic)
    W_T_cap, W_T_cap1, W_T_cap2 = capacity_energy(T, elastic)
    W_new = s * Wdev + U + Wp[0] + W_T_cap
    ratio = Tq / T_n
    dissip = (D[0] - D_n) + dp * V[1]           # energy dissipated in the step, J/m^3
    value = W_new - W_n + rho_eta_n * (T - T_n) + ratio * (D[0] - D_n) + dt * V[0]
    dW_dT = s_T * Wdev + U_T + Wp[3] + W_T_cap1
    E_T = dW_dT + rho_eta_n
    E_TT = Wp[5] + W_T_cap2 + U_TT + s_TT * Wdev
    if not classic:
        E_T += dissip / T_n
        if plastic:
            E_TT += dp * dp * V[2] / (T_n * T_n * dt)
    W_r = 2.0 * s * mu * re
    W_rr = 2.0 * s * mu
    W_rT = 2.0 * s_T * mu * re
    W_TT = E_TT
    if plastic:
        E_rd = -2.0 * s * mu * SQ32
        E_dd = 3.0 * s * mu + Wp[2] + ratio * (D[2] + V[2] * Tq / (T_n * dt))
        E_dT = -2.0 * s_T * mu * SQ32 * re + Wp[4]
        if not classic:
            E_dT += (D[1] + V[1]) / T_n + ratio * V[2] * dp / (T_n * dt)
        W_rr -= E_rd * E_rd / E_dd
        W_rT -= E_rd * E_dT / E_dd
        W_TT -= E_dT * E_dT / E_dd
        W_r_over_r = 2.0 * s * mu * re / r
    else:
        W_r_over_r = 2.0 * s * mu

    # --- principal derivatives: d/d eps_i
    Wi = np.empty(3)
    WiT = np.empty(3)
    Wij = np.empty((3, 3))
    for i in range(3):
        Wi[i] = W_r_over_r * dev[i] + W_th
        WiT[i] = (W_rT * N[i] if plastic else 2.0 * s_T * mu * dev[i]) + W_thT
        for j in range(3):
            dij = 1.0 if i == j else 0.0
            Wij[i, j] = W_rr * N[i] * N[j] + W_r_over_r * (dij - 1.0 / 3.0 - N[i] * N[j]) + W_thth

    # --- chain to eigenvalues of C^e_tr: eps = 1/2 log(lambda)
    phi = np.empty(3)
    phiT = np.empty(3)
    phi2 = np.empty((3, 3))
    for i in range(3):
        phi[i] = Wi[i] / (2.0 * lam[i])
        phiT[i] = WiT[i] / (2.0 * lam[i])
    for i in range(3):
        for j in range(3):
            phi2[i, j] = Wij[i, j] / (4.0 * lam[i] * lam[j])
        phi2[i, i] -= Wi[i] / (2.0 * lam[i] * lam[i])
    g = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            if i == j:
                continue
            dl = lam[i] - lam[j]
            if abs(dl) > 1e-5 * max(lam[i], lam[j]):
                g[i, j] = (phi[i] - phi[j]) / dl
            else:  # coalescing eigenvalues: symmetric (second-order) limit
                g[i, j] = 0.5 * ((phi2[i, i] - phi2[i, j]) + (phi2[j, j] - phi2[j, i]))

    # --- map back: B = F^p_n^-1 Q, G = F B
    B = _mm(Ainv, Q, np.empty((3, 3)))
    G = _mm(F, B, np.empty((3, 3)))
    for i in range(3):
        for J in range(3):
            acc = 0.0
            accT = 0.0
            for a in range(3):
                acc += phi[a] * G[i, a] * B[J, a]
                accT += phiT[a] * G[i, a] * B[J, a]
            P[i, J] = 2.0 * acc
            dPdT[i, J] = 2.0 * accT
    S2 = np.zeros((3, 3))
    for J in range(3):
        for L in range(3):
            acc = 0.0
            for a in range(3):
                acc += phi[a] * B[J, a] * B[L, a]
            S2[J, L] = acc
    # A4[iJ, kL] = 2 d_ik S2[J, L] + sum_a U_a[iJ] W_a[kL] + sum_(a != c) V_ac[iJ] Y_ac[kL], with
    # U_a = G_a (x) B_a, V_ac = G_a (x) B_c, W_a = 4 sum_c phi2[a, c] U_c, Y_ac = 2 g_ac (V_ac + V_ca)
    U = np.empty((3, 9))
    V = np.empty((3, 3, 9))
    for a in range(3):
        for c in range(3):
            for i in range(3):
                for J in range(3):
                    V[a, c, 3 * i + J] = G[i, a] * B[J, c]
        U[a, :] = V[a, a, :]
    Wt = np.zeros((3, 9))
    Y = np.zeros((3, 3, 9))
    for a in range(3):
        for c in range(3):
            w = 4.0 * phi2[a, c]
            for q in range(9):
                Wt[a, q] += w * U[c, q]
            if a != c:
                for q in range(9):
                    Y[a, c, q] = 2.0 * g[a, c] * (V[a, c, q] + V[c, a, q])
    A2 = A4.reshape((9, 9))
    for r1 in range(9):
        for r2 in range(r1, 9):
            acc = 0.0
            for a in range(3):
                acc += U[a, r1] * Wt[a, r2]
                for c in range(3):
                    if a != c:
                        acc += V[a, c, r1] * Y[a, c, r2]
            if r1 // 3 == r2 // 3:
                acc += 2.0 * S2[r1 % 3, r2 % 3]
            A2[r1, r2] = acc
            A2[r2, r1] = acc

    # --- new state: F^p_{n+1} = exp(sqrt(3/2) dp N) F^p_n
    if dp > 0.0:
        E = np.zeros((3, 3))
        for a in range(3):
            ex = math.exp(SQ32 * dp * N[a])
            for i in range(3):
                for j in range(3):
                    E[i, j] += ex * Q[i, a] * Q[j, a]
        _mm(E, Fp_n, Fp_new)
    else:
        Fp_new[:, :] = Fp_n
    scalars[0] = value
    scalars[1] = E_T
    scalars[2] = W_TT
    scalars[3] = p_n + dp
    scalars[4] = -dW_dT
    scalars[5] = W_new
    scalars[6] = dissip
    scalars[7] = SQ32 * W_r
    scalars[8] = dp
    scalars[9] = status


@njit(cache=True, parallel=True)
def update_many(F, T, Fp_n, p_n, T_n, rho_eta_n, W_n, dt, elastic, kinds, params, trans, widths, w,
                P, A4, dPdT, Fp_new, scalars):
    """:func:`update_point` over m points in parallel; arrays carry a leading (m,) axis."""
    for i in prange(F.shape[0]):
        update_point(F[i], T[i], Fp_n[i], p_n[i], T_n[i], rho_eta_n[i], W_n[i], dt, elastic, kinds, params,
                     trans, widths, w[i], P[i], A4[i], dPdT[i], Fp_new[i], scalars[i])


@njit(cache=True)
def update_serial(F, T, Fp_n, p_n, T_n, rho_eta_n, W_n, dt, elastic, kinds, params, trans, widths, w,
                  P, A4, dPdT, Fp_new, scalars):
    """Serial twin of :func:`update_many` (no thread start-up: for a few points)."""
    for i in range(F.shape[0]):
        update_point(F[i], T[i], Fp_n[i], p_n[i], T_n[i], rho_eta_n[i], W_n[i], dt, elastic, kinds, params,
                     trans, widths, w[i], P[i], A4[i], dPdT[i], Fp_new[i], scalars[i])
