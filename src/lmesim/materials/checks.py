"""Finite-difference checks of the constitutive update (used by the tests and ``make validate``)."""

from __future__ import annotations

import numpy as np

from lmesim.core.fields import FieldStore
from lmesim.materials.material import Material, single_law
from lmesim.materials.presets import preset
from lmesim.materials.state import ConstitutiveUpdate

#: Thermo-elastic constants of the reference set (steel-like, with expansion and
#: temperature-dependent moduli so that every coupling term is exercised).
REFERENCE_STEEL = dict(density_kg_m3=7850.0, young_Pa=200e9, poisson=0.29, heat_capacity_J_kgK=470.0,
                       conductivity_W_mK=52.0, expansion_1_K=1.2e-5, modulus_temperature_coefficient_1_K=3e-4)


def reference_materials() -> dict[str, Material]:
    """One material per flow-stress model (partly stored, beta = 0.7, where the model allows
    it) plus the two P265GH blends: the set the tests and ``make validate`` check."""
    laws = {
        "power_law": single_law("power_law", 0.7, sigma1_Pa=250e6, b=50.0, n=4.0, sigma_sat_Pa=150e6, d=20.0,
                                sigma_v_Pa=60e6, m=5.0, omega1_1_K=1e-3, omega_sat_1_K=8e-4, omega_v_1_K=5e-4),
        "norton_hoff": single_law("norton_hoff", 1.0, A_Pa=401e6, B_K=242.0, m=0.12, n=0.10,
                                  reference_strain_rate_1_s=0.001, p0=0.0002),
        "johnson_cook": single_law("johnson_cook", 0.7, A_Pa=330e6, B_Pa=280e6, n=0.38, C=0.05,
                                   reference_strain_rate_1_s=0.05, melting_temperature_K=1773.15, m=1.4),
        "zerilli_armstrong": single_law("zerilli_armstrong", 0.7, A_Pa=100e6, B_Pa=300e6, n=0.5, C1_Pa=500e6,
                                        C2_Pa=200e6, C3_1_K=2e-3, C4_1_K=1e-4),
        "linear": single_law("linear", 0.7, yield_stress_Pa=400e6, hardening_modulus_Pa=1e9, omega_1_K=5e-4),
    }
    out = {name: Material(name, flow=law, **REFERENCE_STEEL) for name, law in laws.items()}
    out["P265GH_johnson_cook"] = preset("P265GH_johnson_cook", dissipated_fraction=0.6)
    out["P265GH_norton_hoff"] = preset("P265GH_norton_hoff")
    return out


def probe_temperature(name: str) -> float:
    """Temperature at which a reference material is probed, K: the P265GH blends inside their
    600 C band (853-893 K), a few K above the high domain's T0 = 873.15 K where T*^0.36
    curves steeply (central differences need T - T0 >> 1e-3 K); the others at 450 K."""
    return 882.0 if name.startswith("P265GH") else 450.0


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
