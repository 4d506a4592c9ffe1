"""Finite-difference checks of the constitutive update (used by the tests and ``make validate``)."""

from __future__ import annotations

import numpy as np

from lmesim.geometry.material_points import FieldStore
from lmesim.materials.state import ConstitutiveUpdate


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def tangent_errors(update: ConstitutiveUpdate, store: FieldStore, F: np.ndarray, T: np.ndarray, dt: float,
                   h_F: float = 1e-7, h_T: float = 1e-3) -> list[dict[str, float]]:
    """Relative errors of every derivative against central differences, per point.

    Returns one dict per point with keys ``P`` (dW/dF), ``FF``, ``FT``, ``dWdT``, ``TT`` and
    ``symmetry`` (|A - A^T| / |A|): max-norm errors relative to the max-norm of the
    finite-difference value.
    """
    res = update.evaluate(store, F, T, dt)
    out = []
    for i in range(store.count):
        A_fd = np.zeros((3, 3, 3, 3))
        P_fd = np.zeros((3, 3))
        for k in range(3):
            for L in range(3):
                Fp, Fm = F.copy(), F.copy()
                Fp[i, k, L] += h_F
                Fm[i, k, L] -= h_F
                rp, rm = update.evaluate(store, Fp, T, dt), update.evaluate(store, Fm, T, dt)
                A_fd[:, :, k, L] = (rp.P[i] - rm.P[i]) / (2 * h_F)
                P_fd[k, L] = (rp.value[i] - rm.value[i]) / (2 * h_F)
        Tp, Tm = T.copy(), T.copy()
        Tp[i] += h_T
        Tm[i] -= h_T
        rp, rm = update.evaluate(store, F, Tp, dt), update.evaluate(store, F, Tm, dt)
        out.append({
            "P": _rel(res.P[i], P_fd),
            "FF": _rel(res.A[i], A_fd),
            "FT": _rel(res.dPdT[i], (rp.P[i] - rm.P[i]) / (2 * h_T)),
            "dWdT": _rel(np.array(res.dWdT[i]), np.array((rp.value[i] - rm.value[i]) / (2 * h_T))),
            "TT": _rel(np.array(res.d2WdT2[i]), np.array((rp.dWdT[i] - rm.dWdT[i]) / (2 * h_T))),
            "symmetry": _rel(res.A[i], res.A[i].transpose(2, 3, 0, 1)) if np.abs(res.A[i]).max() > 0 else 0.0,
        })
    return out


def probe_state(update: ConstitutiveUpdate, kind: str, T_prev: float, rng: np.random.Generator,
                m: int = 3) -> tuple[FieldStore, np.ndarray, np.ndarray]:
    """(store, F, T) for tangent checks: 'plastic' has a previous plastic state (random F^p,
    p in [0.02, 0.4]) and a 3 % random trial F; 'elastic' starts virgin with a 5e-5 one."""
    from scipy.linalg import expm

    store = FieldStore(m)
    update.init_state(store, T_prev)
    if kind == "plastic":
        for i in range(m):
            G = 0.05 * rng.standard_normal((3, 3))
            G = 0.5 * (G + G.T)
            store["Fp"][i] = expm(G - np.trace(G) / 3 * np.eye(3))
        store["p"][:] = rng.uniform(0.02, 0.4, m)
        F = np.eye(3) + 0.03 * rng.standard_normal((m, 3, 3))
    else:
        F = np.eye(3) + 5e-5 * rng.standard_normal((m, 3, 3))
    T = T_prev + rng.uniform(-3.0, 8.0, m)
    return store, F, T
