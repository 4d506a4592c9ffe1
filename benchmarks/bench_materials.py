"""Constitutive update throughput: updates with full tangents per second, per model.

Run: ``NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/bench_materials.py [--points 200000]``.
Each update returns W_n, P, dW/dT, the 3x3x3x3 F-F block, the F-T block and d2W/dT2 at
every point. States: a previous plastic state (F^p from a random deviatoric log strain,
p ~ U(0.02, 0.4)) and a random trial F with 3 % perturbation, so that every point is
plastic (the expensive branch); the elastic branch is timed apart.
"""

import argparse
import os
import platform
import time

import numba
import numpy as np
from scipy.linalg import expm

from lmesim.core.fields import FieldStore
from lmesim.materials import Material, preset, single_law
from lmesim.materials.state import ConstitutiveUpdate

STEEL = dict(density_kg_m3=7850.0, young_Pa=200e9, poisson=0.29, heat_capacity_J_kgK=470.0,
             conductivity_W_mK=52.0, expansion_1_K=1.2e-5)

MODELS = {
    "johnson_cook": Material("jc", flow=single_law("johnson_cook", 0.9, A_Pa=330e6, B_Pa=280e6, n=0.38, C=0.05,
                                                   reference_strain_rate_1_s=0.05, melting_temperature_K=1773.15,
                                                   m=1.4), **STEEL),
    "P265GH_johnson_cook (2 domains)": preset("P265GH_johnson_cook"),
    "norton_hoff": Material("nh", flow=single_law("norton_hoff", 1.0, A_Pa=401e6, B_K=242.0, m=0.12, n=0.1,
                                                  reference_strain_rate_1_s=1e-3, p0=2e-4), **STEEL),
    "power_law": Material("pl", flow=single_law("power_law", 0.9, sigma1_Pa=250e6, b=50.0, n=4.0,
                                                sigma_sat_Pa=150e6, d=20.0, sigma_v_Pa=60e6, m=5.0), **STEEL),
    "zerilli_armstrong": Material("za", flow=single_law("zerilli_armstrong", 0.9, A_Pa=100e6, B_Pa=300e6, n=0.5,
                                                        C1_Pa=500e6, C2_Pa=200e6, C3_1_K=2e-3, C4_1_K=1e-4),
                                  **STEEL),
    "linear": Material("lin", flow=single_law("linear", 0.9, yield_stress_Pa=400e6, hardening_modulus_Pa=1e9),
                       **STEEL),
}


def states(m: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    fp = np.empty((m, 3, 3))
    base = [expm(g - np.trace(g) / 3 * np.eye(3)) for g in
            (0.5 * (a + a.T) for a in 0.05 * rng.standard_normal((64, 3, 3)))]
    for i in range(m):
        fp[i] = base[i % 64]
    F = np.eye(3) + 0.03 * rng.standard_normal((m, 3, 3))
    return fp, rng.uniform(0.02, 0.4, m), F


def bench(material: Material, m: int, elastic: bool) -> tuple[float, float]:
    update = ConstitutiveUpdate(material)
    store = FieldStore(m)
    update.init_state(store, 500.0)
    fp, p, F = states(m)
    if elastic:
        F = np.eye(3) + 1e-5 * np.random.default_rng(1).standard_normal((m, 3, 3))
    else:
        store["Fp"][:] = fp
        store["p"][:] = p
    T = np.full(m, 505.0)
    small = FieldStore(300)
    update.init_state(small, 500.0)
    update.evaluate(small, F[:300], T[:300], 1e-3)  # JIT warm-up of both kernels
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        res = update.evaluate(store, F, T, 1e-3)
        best = min(best, time.perf_counter() - t0)
    frac = float(np.mean(res.dp > 0))
    return m / best, frac


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=200_000)
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, numba threads {numba.get_num_threads()}, "
          f"Python {platform.python_version()}, numba {numba.__version__}")
    print("| model | points | plastic share | updates/s (plastic states) | updates/s (elastic states) |")
    print("|---|---|---|---|---|")
    for name, mat in MODELS.items():
        rate, frac = bench(mat, args.points, elastic=False)
        rate_e, _ = bench(mat, args.points, elastic=True)
        print(f"| {name} | {args.points:,} | {frac:.2f} | {rate:,.0f} | {rate_e:,.0f} |")


if __name__ == "__main__":
    main()
