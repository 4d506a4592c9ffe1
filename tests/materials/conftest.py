"""Shared materials for the constitutive tests: one per flow-stress model plus the blends."""

import numpy as np
import pytest

from lmesim.materials import Material, preset, single_law

STEEL = dict(density_kg_m3=7850.0, young_Pa=200e9, poisson=0.29, heat_capacity_J_kgK=470.0,
             conductivity_W_mK=52.0, expansion_1_K=1.2e-5, modulus_temperature_coefficient_1_K=3e-4)


def model_materials() -> dict[str, Material]:
    """Each model with a partly stored split (beta = 0.7) where the model allows it."""
    laws = {
        "power_law": single_law("power_law", 0.7, sigma1_Pa=250e6, b=50.0, n=4.0, sigma_sat_Pa=150e6, d=20.0,
                                sigma_v_Pa=60e6, reference_strain_rate_1_s=1.0, m=5.0, omega1_1_K=1e-3,
                                omega_sat_1_K=8e-4, omega_v_1_K=5e-4),
        "norton_hoff": single_law("norton_hoff", 1.0, A_Pa=401e6, B_K=242.0, m=0.12, n=0.10,
                                  reference_strain_rate_1_s=0.001, p0=0.0002),
        "johnson_cook": single_law("johnson_cook", 0.7, A_Pa=330e6, B_Pa=280e6, n=0.38, C=0.05,
                                   reference_strain_rate_1_s=0.05, reference_temperature_K=293.15,
                                   melting_temperature_K=1773.15, m=1.4),
        "zerilli_armstrong": single_law("zerilli_armstrong", 0.7, A_Pa=100e6, B_Pa=300e6, n=0.5, C1_Pa=500e6,
                                        C2_Pa=200e6, C3_1_K=2e-3, C4_1_K=1e-4),
        "linear": single_law("linear", 0.7, yield_stress_Pa=400e6, hardening_modulus_Pa=1e9, omega_1_K=5e-4),
    }
    out = {name: Material(name, flow=law, **STEEL) for name, law in laws.items()}
    out["P265GH_johnson_cook"] = preset("P265GH_johnson_cook", dissipated_fraction=0.6)
    out["P265GH_norton_hoff"] = preset("P265GH_norton_hoff")
    return out


@pytest.fixture(scope="session")
def materials() -> dict[str, Material]:
    return model_materials()


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q
