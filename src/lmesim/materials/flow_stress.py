"""Flow-stress models and their stored / dissipated split (thesis chapter 2, section 3).

Every model is written as ``sigma_y(p, pdot, T) = sigma_0(p, T) + sigma_v(pdot; p, T)``:
a rate-independent part ``sigma_0`` and a rate part ``sigma_v`` with ``sigma_v(0) = 0``
(except Zerilli-Armstrong with ``C4 = 0``, whose rate part is a constant threshold).

* The rate-independent part is split by the dissipated fraction ``beta`` (the
  Taylor-Quinney-type ratio of Table 4.3, 1 = fully dissipated): a stored energy
  ``W^p(p, T) = (1 - beta) int_0^p sigma_0 dp`` (eqs 2.72, 2.78, 2.81) and a dissipated
  part ``beta sigma_0`` whose incremental dissipation is the path integral
  ``D(p_{n+1}) - D(p_n)``, ``D = beta int_0^p sigma_0 dp``.
* The rate part is always dissipated: ``psi*_v(pdot)`` with ``d psi*_v / d pdot = sigma_v``
  (eqs 2.73, 2.75, 2.79, 2.82).

The dissipated parts are evaluated with the hardening and temperature frozen at the
start of the step (``p_n``, ``T_n``); only ``W^p`` depends on the current temperature.
This keeps the incremental dissipation convex in ``pdot`` and gives the entropy
equation exactly the dissipated energy of the step (formulation notes section 2).

Models (all stresses in Pa, temperatures in K, rates in 1/s):

``power_law`` (Stainier & Ortiz 2010, eqs 2.70-2.71)
    ``sigma_0 = s1(T) (1 + b p)^(1/n) + s_sat(T) (1 - exp(-d p))``,
    ``sigma_v = s_v(T) (pdot/pdot0)^(1/m)``, ``s(T) = s(T0) [1 - omega (T - T0)]``.
``norton_hoff`` (eq. 2.74 read as formulation notes section 3)
    ``sigma_v = A exp(B/T) (pdot/pdot0)^m (1 + p/p0)^n``; purely dissipative, no elastic
    domain. ``1 + p/p0`` regularises the printed ``p/p0`` (zero stress at p = 0).
``johnson_cook`` (standard published form)
    ``sigma_0 = (A + B p^n) (1 - T*^m)``, ``sigma_v = (A + B p^n) (1 - T*^m) C ln(pdot/pdot0)``
    for ``pdot > pdot0`` and 0 below: the rate factor ``1 + C ln`` is floored at 1, which
    keeps ``psi*_v`` convex and non-negative.
``zerilli_armstrong`` (eq. 2.80)
    ``sigma_0 = A + B p^n``, ``sigma_v = (C1 + C2 sqrt(p)) exp(-C3 T) (pdot/pdot0)^(C4 T)``.
``linear`` (Taylor bar)
    ``sigma_0 = (s0 + H p) max(0, 1 - omega (T - T0))``, rate independent.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

POWER_LAW, NORTON_HOFF, JOHNSON_COOK, ZERILLI_ARMSTRONG, LINEAR = 0, 1, 2, 3, 4
MODEL_KINDS = {"power_law": POWER_LAW, "norton_hoff": NORTON_HOFF, "johnson_cook": JOHNSON_COOK,
               "zerilli_armstrong": ZERILLI_ARMSTRONG, "linear": LINEAR}
N_PARAMS = 16
#: Slot of the dissipated fraction beta in every parameter vector.
BETA = N_PARAMS - 1

#: Parameters per model, in slot order: (name, unit, default; None = required).
#: Every name carries its unit, as in case files; documented in docs/materials.md.
PARAMETERS: dict[str, tuple[tuple[str, str, float | None], ...]] = {
    "power_law": (("sigma1_Pa", "Pa", None), ("b", "-", 0.0), ("n", "-", 1.0), ("sigma_sat_Pa", "Pa", 0.0),
                  ("d", "-", 0.0), ("sigma_v_Pa", "Pa", 0.0), ("reference_strain_rate_1_s", "1/s", 1.0),
                  ("m", "-", 1.0), ("omega1_1_K", "1/K", 0.0), ("omega_sat_1_K", "1/K", 0.0),
                  ("omega_v_1_K", "1/K", 0.0), ("reference_temperature_K", "K", 293.15)),
    "norton_hoff": (("A_Pa", "Pa", None), ("B_K", "K", 0.0), ("m", "-", None), ("n", "-", 0.0),
                    ("reference_strain_rate_1_s", "1/s", 1.0), ("p0", "-", 1.0)),
    "johnson_cook": (("A_Pa", "Pa", None), ("B_Pa", "Pa", 0.0), ("n", "-", 1.0), ("C", "-", 0.0),
                     ("reference_strain_rate_1_s", "1/s", 1.0), ("reference_temperature_K", "K", 293.15),
                     ("melting_temperature_K", "K", None), ("m", "-", 1.0), ("thermal_softening", "0/1", 1.0)),
    "zerilli_armstrong": (("A_Pa", "Pa", None), ("B_Pa", "Pa", 0.0), ("n", "-", 1.0), ("C1_Pa", "Pa", 0.0),
                          ("C2_Pa", "Pa", 0.0), ("C3_1_K", "1/K", 0.0), ("C4_1_K", "1/K", 0.0),
                          ("reference_strain_rate_1_s", "1/s", 1.0)),
    "linear": (("yield_stress_Pa", "Pa", None), ("hardening_modulus_Pa", "Pa", 0.0), ("omega_1_K", "1/K", 0.0),
               ("reference_temperature_K", "K", 293.15)),
}

_TINY = 1e-300


@nb.njit(cache=True, inline="always")
def _powm1(x: float, e: float) -> float:
    """x^e for x >= 0 with 0^e -> 0 (e > 0), a huge value (e < 0), 1 (e = 0)."""
    if x > 0.0:
        return x ** e
    if e > 0.0:
        return 0.0
    if e == 0.0:
        return 1.0
    return 1e300


@nb.njit(cache=True)
def rate_independent(kind: int, par: np.ndarray, p: float, T: float) -> tuple:
    """Rate-independent part of one model.

    Returns (S, s, s_p, S_T, s_T, S_TT): ``S = int_0^p sigma_0 dp`` (J/m^3), ``s = sigma_0``
    (Pa), and the derivatives ``ds/dp``, ``dS/dT``, ``ds/dT``, ``d2S/dT2``.
    """
    if kind == JOHNSON_COOK or kind == ZERILLI_ARMSTRONG:
        A, B, n = par[0], par[1], par[2]
        g = A + B * _powm1(p, n)
        G = A * p + B * _powm1(p, n + 1.0) / (n + 1.0)
        g_p = B * n * _powm1(p, n - 1.0)
        h, h_T, h_TT = 1.0, 0.0, 0.0
        if kind == JOHNSON_COOK and par[8] != 0.0:
            T0, Tm, m = par[5], par[6], par[7]
            ts = (T - T0) / (Tm - T0)
            if ts >= 1.0:
                h = 0.0
            elif ts > 0.0:
                h = 1.0 - ts ** m
                h_T = -m * ts ** (m - 1.0) / (Tm - T0)
                h_TT = -m * (m - 1.0) * ts ** (m - 2.0) / (Tm - T0) ** 2
        return G * h, g * h, g_p * h, G * h_T, g * h_T, G * h_TT
    if kind == POWER_LAW:
        s1, b, n, ssat, d = par[0], par[1], par[2], par[3], par[4]
        w1, wsat, T0 = par[8], par[9], par[11]
        f1 = s1 * (1.0 - w1 * (T - T0))
        f1_T = -s1 * w1
        fs = ssat * (1.0 - wsat * (T - T0))
        fs_T = -ssat * wsat
        if b > 0.0:
            base = 1.0 + b * p
            k1 = base ** (1.0 / n)
            k1_p = b / n * base ** (1.0 / n - 1.0)
            K1 = (base ** (1.0 / n + 1.0) - 1.0) / (b * (1.0 / n + 1.0))
        else:
            k1, k1_p, K1 = 1.0, 0.0, p
        if d > 0.0:
            e = math.exp(-d * p)
            k2, k2_p, K2 = 1.0 - e, d * e, p + (e - 1.0) / d
        else:
            k2, k2_p, K2 = 0.0, 0.0, 0.0
        S = f1 * K1 + fs * K2
        return S, f1 * k1 + fs * k2, f1 * k1_p + fs * k2_p, f1_T * K1 + fs_T * K2, f1_T * k1 + fs_T * k2, 0.0
    if kind == LINEAR:
        s0, H, w, T0 = par[0], par[1], par[2], par[3]
        h = 1.0 - w * (T - T0)
        h_T = -w
        if h <= 0.0:
            h, h_T = 0.0, 0.0
        G = s0 * p + 0.5 * H * p * p
        g = s0 + H * p
        return G * h, g * h, H * h, G * h_T, g * h_T, 0.0
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0  # Norton-Hoff: no rate-independent part


@nb.njit(cache=True)
def viscous(kind: int, par: np.ndarray, q: float, p: float, T: float) -> tuple:
    """Rate part: (psi, psi', psi'') of the dissipation potential ``psi*_v(q; p, T)``.

    q : equivalent plastic strain rate, 1/s (>= 0); p, T frozen at the start of the step.
    ``psi`` in W/m^3, ``psi' = sigma_v`` in Pa, ``psi''`` in Pa s.
    """
    if kind == JOHNSON_COOK:
        A, B, n, C, r0 = par[0], par[1], par[2], par[3], par[4]
        h = 1.0
        if par[8] != 0.0:
            ts = (T - par[5]) / (par[6] - par[5])
            if ts >= 1.0:
                h = 0.0
            elif ts > 0.0:
                h = 1.0 - ts ** par[7]
        K = (A + B * _powm1(p, n)) * h * C
        x = q / r0
        if x <= 1.0 or K == 0.0:
            return 0.0, 0.0, 0.0
        lx = math.log(x)
        return K * r0 * (x * lx - x + 1.0), K * lx, K / q
    if kind == NORTON_HOFF:
        A, B, m, n, r0, p0 = par[0], par[1], par[2], par[3], par[4], par[5]
        K = A * math.exp(B / T) * (1.0 + p / p0) ** n
        x = q / r0
        return (K * r0 * _powm1(x, m + 1.0) / (m + 1.0), K * _powm1(x, m),
                K * m * _powm1(x, m - 1.0) / r0)
    if kind == POWER_LAW:
        sv, r0, m, wv, T0 = par[5], par[6], par[7], par[10], par[11]
        K = sv * (1.0 - wv * (T - T0))
        if K <= 0.0:
            return 0.0, 0.0, 0.0
        e = 1.0 / m
        x = q / r0
        return K * r0 * _powm1(x, e + 1.0) / (e + 1.0), K * _powm1(x, e), K * e * _powm1(x, e - 1.0) / r0
    if kind == ZERILLI_ARMSTRONG:
        C1, C2, C3, C4, r0 = par[3], par[4], par[5], par[6], par[7]
        K = (C1 + C2 * math.sqrt(max(p, 0.0))) * math.exp(-C3 * T)
        e = C4 * T
        x = q / r0
        return K * r0 * _powm1(x, e + 1.0) / (e + 1.0), K * _powm1(x, e), K * e * _powm1(x, e - 1.0) / r0
    return 0.0, 0.0, 0.0


@nb.njit(cache=True, inline="always")
def _smoothstep(T: float, centre: float, width: float) -> tuple:
    """Quintic C2 step from 0 to 1 over [centre - width/2, centre + width/2]: (s, s', s'')."""
    t = (T - (centre - 0.5 * width)) / width
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= 1.0:
        return 1.0, 0.0, 0.0
    s = t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
    s1 = 30.0 * t * t * (1.0 - t) * (1.0 - t) / width
    s2 = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t) / (width * width)
    return s, s1, s2


@nb.njit(cache=True)
def domain_weight(k: int, T: float, transitions: np.ndarray, widths: np.ndarray) -> tuple:
    """Weight of temperature domain k at T and its two T-derivatives.

    ``w_k = s_{k-1} (1 - s_k)`` with smooth steps ``s_i`` at the transitions; with
    non-overlapping bands the weights are a partition of unity.
    """
    nd = transitions.shape[0] + 1
    a, a1, a2 = 1.0, 0.0, 0.0
    if k > 0:
        a, a1, a2 = _smoothstep(T, transitions[k - 1], widths[k - 1])
    b, b1, b2 = 0.0, 0.0, 0.0
    if k < nd - 1:
        b, b1, b2 = _smoothstep(T, transitions[k], widths[k])
    return a * (1.0 - b), a1 * (1.0 - b) - a * b1, a2 * (1.0 - b) - 2.0 * a1 * b1 - a * b2


@nb.njit(cache=True)
def stored_energy(kinds: np.ndarray, params: np.ndarray, transitions: np.ndarray, widths: np.ndarray,
                  p: float, T: float) -> tuple:
    """Stored plastic energy ``W^p(p, T)`` of a (blended) law and its derivatives.

    Returns (W, W_p, W_pp, W_T, W_pT, W_TT), J/m^3 and per unit p / K.
    """
    W = W_p = W_pp = W_T = W_pT = W_TT = 0.0
    for k in range(kinds.shape[0]):
        w, w1, w2 = domain_weight(k, T, transitions, widths)
        if w == 0.0 and w1 == 0.0 and w2 == 0.0:
            continue
        f = 1.0 - params[k, BETA]
        S, s, s_p, S_T, s_T, S_TT = rate_independent(kinds[k], params[k], p, T)
        W += f * w * S
        W_p += f * w * s
        W_pp += f * w * s_p
        W_T += f * (w1 * S + w * S_T)
        W_pT += f * (w1 * s + w * s_T)
        W_TT += f * (w2 * S + 2.0 * w1 * S_T + w * S_TT)
    return W, W_p, W_pp, W_T, W_pT, W_TT


@nb.njit(cache=True)
def dissipated_rate_independent(kinds: np.ndarray, params: np.ndarray, transitions: np.ndarray,
                                widths: np.ndarray, p: float, T_frozen: float) -> tuple:
    """``D(p) = beta int_0^p sigma_0 dp`` at the frozen temperature: (D, D', D'')."""
    D = D1 = D2 = 0.0
    for k in range(kinds.shape[0]):
        w = domain_weight(k, T_frozen, transitions, widths)[0]
        if w == 0.0:
            continue
        beta = params[k, BETA]
        S, s, s_p, _, _, _ = rate_independent(kinds[k], params[k], p, T_frozen)
        D += beta * w * S
        D1 += beta * w * s
        D2 += beta * w * s_p
    return D, D1, D2


@nb.njit(cache=True)
def viscous_potential(kinds: np.ndarray, params: np.ndarray, transitions: np.ndarray, widths: np.ndarray,
                      q: float, p_frozen: float, T_frozen: float) -> tuple:
    """Blended rate potential ``psi*_v(q)``: (psi, psi', psi'')."""
    v = v1 = v2 = 0.0
    for k in range(kinds.shape[0]):
        w = domain_weight(k, T_frozen, transitions, widths)[0]
        if w == 0.0:
            continue
        a, b, c = viscous(kinds[k], params[k], q, p_frozen, T_frozen)
        v += w * a
        v1 += w * b
        v2 += w * c
    return v, v1, v2


@nb.njit(cache=True)
def flow_stress_kernel(kinds: np.ndarray, params: np.ndarray, transitions: np.ndarray, widths: np.ndarray,
                       p: np.ndarray, pdot: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``sigma_y(p, pdot, T)`` (Pa) of the blended law, elementwise over (n,) arrays."""
    out = np.empty(p.shape[0])
    for i in range(p.shape[0]):
        total = 0.0
        for k in range(kinds.shape[0]):
            w = domain_weight(k, T[i], transitions, widths)[0]
            if w == 0.0:
                continue
            s = rate_independent(kinds[k], params[k], p[i], T[i])[1]
            total += w * (s + viscous(kinds[k], params[k], pdot[i], p[i], T[i])[1])
        out[i] = total
    return out
