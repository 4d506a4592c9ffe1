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
    ``sigma_v = s_v(T) (pdot/pdot0)^(1/m)``, ``s(T) = s(T0) max(0, 1 - omega (T - T0))``.
``norton_hoff`` (eq. 2.74 read as formulation notes section 3)
    ``sigma_v = A exp(B/T) (pdot/pdot0)^m (1 + p/p0)^n``; purely dissipative, no elastic
    domain. ``1 + p/p0`` regularises the printed ``p/p0`` (zero stress at p = 0).
``johnson_cook`` (standard published form)
    ``sigma_0 = (A + B p^n) (1 - T*^m)`` (T*^m made C2 at T0 below T* = 1e-3),
    ``sigma_v = (A + B p^n) (1 - T*^m) C ln(pdot/pdot0)``
    for ``pdot > pdot0`` and 0 below: the rate factor ``1 + C ln`` is floored at 1, which
    keeps ``psi*_v`` convex and non-negative.
``zerilli_armstrong`` (eq. 2.80)
    ``sigma_0 = A + B p^n``, ``sigma_v = (C1 + C2 sqrt(p)) exp(-C3 T) (pdot/pdot0)^(C4 T)``.
``linear`` (Taylor bar)
    ``sigma_0 = (s0 + H p) max(0, 1 - omega (T - T0))``, rate independent.
"""

from __future__ import annotations

import math

import numpy as np

from lmesim.core.jit import njit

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


#: Johnson-Cook T* below which T*^m is replaced by a C2 quintic (docs/materials.md).
JC_ONSET = 1e-3


@njit(cache=True, inline="always")
def _powm1(x: float, e: float) -> float:
    """x^e for x >= 0 with 0^e -> 0 (e > 0), a huge value (e < 0), 1 (e = 0)."""
    if x > 0.0:
        return x ** e
    if e > 0.0:
        return 0.0
    if e == 0.0:
        return 1.0
    return 1e300


@njit(cache=True)
def thermal_factors(kind: int, par: np.ndarray, T: float) -> tuple:
    """Temperature factors of the rate-independent part, ``sigma_0 = f1(T) k1(p) + f2(T) k2(p)``.

    Returns (f1, f1_T, f1_TT, f2, f2_T, f2_TT) (dimensionless for JC, ZA, linear; Pa for
    the power law, whose stresses sit in the factors).
    """
    if kind == JOHNSON_COOK:
        h, h_T, h_TT = 1.0, 0.0, 0.0
        if par[8] != 0.0:
            T0, Tm, m = par[5], par[6], par[7]
            ts = (T - T0) / (Tm - T0)
            if ts >= 1.0:
                h = 0.0
            elif ts > JC_ONSET:
                tm = ts ** m
                h = 1.0 - tm
                h_T = -m * tm / ts / (Tm - T0)
                h_TT = -m * (m - 1.0) * tm / (ts * ts) / (Tm - T0) ** 2
            elif ts > 0.0:
                # T*^m has an unbounded slope (m < 1) or curvature (m < 2) at T0: below
                # T* = JC_ONSET it is replaced by the quintic a t^3 + b t^4 + c t^5 (t = T*/JC_ONSET)
                # that meets it with value, slope and curvature, so h is C2 in T everywhere
                k = m * (m - 1.0)
                c = 0.5 * (k - 6.0 * m + 12.0)
                b = 7.0 * m - 15.0 - k
                a = 1.0 - b - c
                t = ts / JC_ONSET
                scale = JC_ONSET ** m
                h = 1.0 - scale * t * t * t * (a + t * (b + t * c))
                h_T = -scale * t * t * (3.0 * a + t * (4.0 * b + 5.0 * c * t)) / (JC_ONSET * (Tm - T0))
                h_TT = -scale * t * (6.0 * a + t * (12.0 * b + 20.0 * c * t)) / (JC_ONSET * (Tm - T0)) ** 2
        return h, h_T, h_TT, 0.0, 0.0, 0.0
    if kind == ZERILLI_ARMSTRONG:
        return 1.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if kind == POWER_LAW:
        s1, ssat, w1, wsat, T0 = par[0], par[3], par[8], par[9], par[11]
        f1, f1_T = s1 * (1.0 - w1 * (T - T0)), -s1 * w1
        f2, f2_T = ssat * (1.0 - wsat * (T - T0)), -ssat * wsat
        if f1 <= 0.0:  # linear softening ends at zero strength
            f1, f1_T = 0.0, 0.0
        if f2 <= 0.0:
            f2, f2_T = 0.0, 0.0
        return f1, f1_T, 0.0, f2, f2_T, 0.0
    if kind == LINEAR:
        h = 1.0 - par[2] * (T - par[3])
        if h <= 0.0:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        return h, -par[2], 0.0, 0.0, 0.0, 0.0
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0  # Norton-Hoff: no rate-independent part


@njit(cache=True)
def hardening_terms(kind: int, par: np.ndarray, p: float) -> tuple:
    """Hardening shapes of the rate-independent part: (K1, k1, k1_p, K2, k2, k2_p) with
    ``K_j = int_0^p k_j dp`` and ``k_j_p = dk_j/dp``."""
    if kind == JOHNSON_COOK or kind == ZERILLI_ARMSTRONG:
        A, B, n = par[0], par[1], par[2]
        pn = _powm1(p, n)
        k_p = B * n * (pn / p if p > 0.0 else _powm1(0.0, n - 1.0))
        return A * p + B * p * pn / (n + 1.0), A + B * pn, k_p, 0.0, 0.0, 0.0
    if kind == POWER_LAW:
        b, n, d = par[1], par[2], par[4]
        if b > 0.0:
            base = 1.0 + b * p
            t = base ** (1.0 / n)
            k1, k1_p, K1 = t, b / n * t / base, (t * base - 1.0) / (b * (1.0 / n + 1.0))
        else:
            k1, k1_p, K1 = 1.0, 0.0, p
        if d > 0.0:
            e = math.exp(-d * p)
            return K1, k1, k1_p, p + (e - 1.0) / d, 1.0 - e, d * e
        return K1, k1, k1_p, 0.0, 0.0, 0.0
    if kind == LINEAR:
        s0, H = par[0], par[1]
        return s0 * p + 0.5 * H * p * p, s0 + H * p, H, 0.0, 0.0, 0.0
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


@njit(cache=True)
def rate_independent(kind: int, par: np.ndarray, p: float, T: float) -> tuple:
    """Rate-independent part of one model.

    Returns (S, s, s_p, S_T, s_T, S_TT): ``S = int_0^p sigma_0 dp`` (J/m^3), ``s = sigma_0``
    (Pa), and the derivatives ``ds/dp``, ``dS/dT``, ``ds/dT``, ``d2S/dT2``.
    """
    f1, f1_T, f1_TT, f2, f2_T, f2_TT = thermal_factors(kind, par, T)
    K1, k1, k1_p, K2, k2, k2_p = hardening_terms(kind, par, p)
    return (f1 * K1 + f2 * K2, f1 * k1 + f2 * k2, f1 * k1_p + f2 * k2_p, f1_T * K1 + f2_T * K2,
            f1_T * k1 + f2_T * k2, f1_TT * K1 + f2_TT * K2)


@njit(cache=True)
def viscous_coefficient(kind: int, par: np.ndarray, p: float, T: float) -> tuple:
    """``psi*_v(q) = K phi(q; e, pdot0)``: (K in Pa, exponent e (-1: the JC log form), pdot0 in 1/s)."""
    if kind == JOHNSON_COOK:
        h = thermal_factors(kind, par, T)[0]
        return (par[0] + par[1] * _powm1(p, par[2])) * h * par[3], -1.0, par[4]
    if kind == NORTON_HOFF:
        A, B, m, n, r0, p0 = par[0], par[1], par[2], par[3], par[4], par[5]
        return A * math.exp(B / T) * (1.0 + p / p0) ** n, m, r0
    if kind == POWER_LAW:
        return max(par[5] * (1.0 - par[10] * (T - par[11])), 0.0), 1.0 / par[7], par[6]
    if kind == ZERILLI_ARMSTRONG:
        return (par[3] + par[4] * math.sqrt(max(p, 0.0))) * math.exp(-par[5] * T), par[6] * T, par[7]
    return 0.0, 1.0, 1.0


@njit(cache=True, inline="always")
def viscous_shape(q: float, e: float, r0: float) -> tuple:
    """(phi, phi', phi'') in q: ``r0 (x ln x - x + 1)`` for x = q/r0 > 1 (e < 0, JC, floored),
    else ``r0 x^(e+1) / (e+1)``."""
    x = q / r0
    if e < 0.0:
        if x <= 1.0:
            return 0.0, 0.0, 0.0
        lx = math.log(x)
        return r0 * (x * lx - x + 1.0), lx, 1.0 / q
    xe = _powm1(x, e)
    if x > 0.0:
        return r0 * x * xe / (e + 1.0), xe, e * xe / (x * r0)
    return 0.0, xe, e * _powm1(0.0, e - 1.0) / r0


@njit(cache=True)
def viscous(kind: int, par: np.ndarray, q: float, p: float, T: float) -> tuple:
    """Rate part: (psi, psi', psi'') of the dissipation potential ``psi*_v(q; p, T)``.

    q : equivalent plastic strain rate, 1/s (>= 0); p, T frozen at the start of the step.
    ``psi`` in W/m^3, ``psi' = sigma_v`` in Pa, ``psi''`` in Pa s.
    """
    K, e, r0 = viscous_coefficient(kind, par, p, T)
    if K == 0.0:
        return 0.0, 0.0, 0.0
    a, b, c = viscous_shape(q, e, r0)
    return K * a, K * b, K * c


@njit(cache=True, inline="always")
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


@njit(cache=True)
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


#: Columns of the per-domain table of terms frozen during one return map (see frozen_terms).
_W, _W1, _W2, _WN, _BETA, _F, _FN, _KV, _EV, _R0 = 0, 1, 2, 3, 4, 5, 11, 13, 14, 15
N_FROZEN = 16


@njit(cache=True)
def frozen_terms(kinds: np.ndarray, params: np.ndarray, transitions: np.ndarray, widths: np.ndarray,
                 T: float, T_n: float, p_n: float, vol: tuple = (1.0, 0.0, 0.0, 1.0)) -> np.ndarray:
    """Everything of a (blended) law that stays fixed while ``p`` varies in one update.

    Per domain (rows): weights w, w', w'' at T and w at T_n; beta; the thermal factors at T
    (6) and at T_n (f1, f2); the viscous coefficient K, exponent e and pdot0 at (p_n, T_n).
    ``vol = (J, dJ/dT, d2J/dT2 at T, J at T_n)`` scales every plastic energy from the
    thermally dilated volume to the reference volume (1 for the law itself).
    """
    nd = kinds.shape[0]
    out = np.zeros((nd, N_FROZEN))
    for k in range(nd):
        w, w1, w2 = domain_weight(k, T, transitions, widths)
        wn = domain_weight(k, T_n, transitions, widths)[0]
        out[k, _W], out[k, _W1], out[k, _W2], out[k, _WN] = w, w1, w2, wn
        out[k, _BETA] = params[k, BETA]
        J, J1, J2, Jn = vol
        f = thermal_factors(kinds[k], params[k], T)
        for j in (0, 3):
            out[k, _F + j] = J * f[j]
            out[k, _F + j + 1] = J1 * f[j] + J * f[j + 1]
            out[k, _F + j + 2] = J2 * f[j] + 2.0 * J1 * f[j + 1] + J * f[j + 2]
        fn = thermal_factors(kinds[k], params[k], T_n)
        out[k, _FN], out[k, _FN + 1] = Jn * fn[0], Jn * fn[3]
        K, e, r0 = viscous_coefficient(kinds[k], params[k], p_n, T_n)
        out[k, _KV], out[k, _EV], out[k, _R0] = Jn * K, e, r0
    return out


@njit(cache=True)
def law_terms(kinds: np.ndarray, params: np.ndarray, frozen: np.ndarray, p: float, q: float) -> tuple:
    """The law at plastic strain p and rate q (1/s), given :func:`frozen_terms`.

    Returns three tuples: the stored energy ``W^p(p, T)`` with (W, W_p, W_pp, W_T, W_pT,
    W_TT); the rate-independent dissipated part ``D(p)`` at T_n with (D, D', D''); the rate
    potential ``psi*_v(q)`` at (p_n, T_n) with (psi, psi', psi''). J/m^3 and derivatives.
    """
    W0 = W1 = W2 = W3 = W4 = W5 = 0.0
    D0 = D1 = D2 = 0.0
    V0 = V1 = V2 = 0.0
    for k in range(kinds.shape[0]):
        fr = frozen[k]
        stored = fr[_W] != 0.0 or fr[_W1] != 0.0 or fr[_W2] != 0.0
        if not stored and fr[_WN] == 0.0:
            continue
        K1, k1, k1_p, K2, k2, k2_p = hardening_terms(kinds[k], params[k], p)
        beta = fr[_BETA]
        if stored and beta < 1.0:
            f1, f1_T, f1_TT, f2, f2_T, f2_TT = fr[_F], fr[_F + 1], fr[_F + 2], fr[_F + 3], fr[_F + 4], fr[_F + 5]
            S, sg, s_p = f1 * K1 + f2 * K2, f1 * k1 + f2 * k2, f1 * k1_p + f2 * k2_p
            S_T, s_T, S_TT = f1_T * K1 + f2_T * K2, f1_T * k1 + f2_T * k2, f1_TT * K1 + f2_TT * K2
            a, w, w1, w2 = 1.0 - beta, fr[_W], fr[_W1], fr[_W2]
            W0 += a * w * S
            W1 += a * w * sg
            W2 += a * w * s_p
            W3 += a * (w1 * S + w * S_T)
            W4 += a * (w1 * sg + w * s_T)
            W5 += a * (w2 * S + 2.0 * w1 * S_T + w * S_TT)
        wn = fr[_WN]
        if wn != 0.0:
            bw = beta * wn
            D0 += bw * (fr[_FN] * K1 + fr[_FN + 1] * K2)
            D1 += bw * (fr[_FN] * k1 + fr[_FN + 1] * k2)
            D2 += bw * (fr[_FN] * k1_p + fr[_FN + 1] * k2_p)
            if fr[_KV] != 0.0:
                a0, a1, a2 = viscous_shape(q, fr[_EV], fr[_R0])
                c = wn * fr[_KV]
                V0 += c * a0
                V1 += c * a1
                V2 += c * a2
    return (W0, W1, W2, W3, W4, W5), (D0, D1, D2), (V0, V1, V2)


@njit(cache=True)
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
