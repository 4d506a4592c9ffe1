"""Shipped materials, with their sources (see docs/materials.md for the full tables).

All values SI. Thesis tables are read as formulation notes section 3 says:

* P265GH Johnson-Cook (Table 5.2): the printed exponents are ``1/n`` and ``1/m``;
  stored in the standard form, n = 1/2.632 = 0.380 and 1/10 = 0.100, m = 1/0.714 = 1.40
  and 1/2.778 = 0.360. T0 and Tm converted from deg C to K.
* P265GH Norton-Hoff (Table 5.1): m and n are the exponents themselves; B in K.
* Both P265GH sets have two domains (< 600 C, >= 600 C), blended over
  ``P265GH_BLEND_WIDTH_K`` centred on 873.15 K.
* Elastic and thermal constants of P265GH come from Table 4.3 (the only table that gives
  them): E 200 GPa, nu 0.29, k 52 W/(m K), c 470 J/(kg K), alpha 1e-5 /K, density
  7850 kg/m^3 (not in the thesis; the usual value for steel).
"""

from __future__ import annotations

from collections.abc import Callable

from lmesim.materials.material import FlowDomain, Material, MaterialError, blended, single_law

C_TO_K = 273.15
#: Width of the smooth blend across the 600 C phase change of P265GH (lmesim's choice).
P265GH_BLEND_WIDTH_K = 40.0
_P265GH_THERMOELASTIC = dict(density_kg_m3=7850.0, young_Pa=200e9, poisson=0.29, heat_capacity_J_kgK=470.0,
                             conductivity_W_mK=52.0, expansion_1_K=1e-5)


def p265gh_johnson_cook(dissipated_fraction: float = 1.0) -> Material:
    """P265GH, Johnson-Cook, two domains (thesis Table 5.2, standard form)."""
    low = FlowDomain("johnson_cook", dict(A_Pa=330e6, B_Pa=280e6, n=1 / 2.632, C=0.0,
                                          reference_strain_rate_1_s=0.05, reference_temperature_K=300 + C_TO_K,
                                          melting_temperature_K=1500 + C_TO_K, m=1 / 0.714), dissipated_fraction)
    high = FlowDomain("johnson_cook", dict(A_Pa=125e6, B_Pa=200e6, n=1 / 10.0, C=0.18,
                                           reference_strain_rate_1_s=0.05, reference_temperature_K=600 + C_TO_K,
                                           melting_temperature_K=1500 + C_TO_K, m=1 / 2.778), dissipated_fraction)
    return Material("P265GH_johnson_cook", flow=blended([low, high], [600 + C_TO_K], [P265GH_BLEND_WIDTH_K]),
                    source="Foca 2015, Table 5.2 (flow), Table 4.3 (thermo-elastic)", **_P265GH_THERMOELASTIC)


def p265gh_norton_hoff() -> Material:
    """P265GH, Norton-Hoff, two domains (thesis Table 5.1), purely dissipative."""
    low = FlowDomain("norton_hoff", dict(A_Pa=401e6, B_K=242.0, m=0.02, n=0.10, reference_strain_rate_1_s=0.001,
                                         p0=0.0002))
    high = FlowDomain("norton_hoff", dict(A_Pa=3.2e6, B_K=4430.0, m=0.14, n=0.09, reference_strain_rate_1_s=0.001,
                                          p0=0.0002))
    return Material("P265GH_norton_hoff", flow=blended([low, high], [600 + C_TO_K], [P265GH_BLEND_WIDTH_K]),
                    source="Foca 2015, Table 5.1 (flow), Table 4.3 (thermo-elastic)", **_P265GH_THERMOELASTIC)


def p265gh_convection_test() -> Material:
    """P265GH of the convection test (Table 4.3).

    The table gives initial yield 360 MPa, hardening 280 MPa, reference rate 0.05 /s and a
    rate coefficient 0.05 under the heading Johnson-Cook, without a hardening exponent or
    a thermal term: read as JC with n = 1 (linear hardening) and no thermal softening.
    """
    flow = single_law("johnson_cook", 1.0, A_Pa=360e6, B_Pa=280e6, n=1.0, C=0.05,
                      reference_strain_rate_1_s=0.05, thermal_softening=0.0)
    return Material("P265GH_table_4_3", flow=flow, source="Foca 2015, Table 4.3", **_P265GH_THERMOELASTIC)


def copper_taylor_bar() -> Material:
    """Copper of the Taylor bar (formulation notes section 4): J2, linear hardening.

    E 117 GPa, nu 0.35, 8930 kg/m^3, yield 400 MPa, hardening 100 MPa from the notes. The
    thermal constants (c 385 J/(kg K), k 401 W/(m K), alpha 1.7e-5 /K) are handbook values
    for pure copper and the dissipated fraction 0.9 the classic Taylor-Quinney value; the
    thesis gives none of them.
    """
    flow = single_law("linear", 0.9, yield_stress_Pa=400e6, hardening_modulus_Pa=100e6)
    return Material("copper_taylor_bar", density_kg_m3=8930.0, young_Pa=117e9, poisson=0.35,
                    heat_capacity_J_kgK=385.0, conductivity_W_mK=401.0, expansion_1_K=1.7e-5, flow=flow,
                    source="Taylor bar benchmark (formulation notes section 4); thermal: handbook")


def ti6al4v_johnson_cook(dissipated_fraction: float = 1.0, thermal_softening: bool = True) -> Material:
    """Ti-6Al-4V, Johnson-Cook (Lesuer 2000 set, as widely quoted): for figure 2.3.

    A 1098 MPa, B 1092 MPa, n 0.93, C 0.014, m 1.1, T0 298 K, Tm 1878 K, reference rate 1 /s;
    E 113.8 GPa, nu 0.342, 4430 kg/m^3, c 526 J/(kg K), k 6.7 W/(m K), alpha 8.6e-6 /K.
    """
    flow = single_law("johnson_cook", dissipated_fraction, A_Pa=1098e6, B_Pa=1092e6, n=0.93, C=0.014,
                      reference_strain_rate_1_s=1.0, reference_temperature_K=298.0, melting_temperature_K=1878.0,
                      m=1.1, thermal_softening=1.0 if thermal_softening else 0.0)
    return Material("Ti6Al4V_johnson_cook", density_kg_m3=4430.0, young_Pa=113.8e9, poisson=0.342,
                    heat_capacity_J_kgK=526.0, conductivity_W_mK=6.7, expansion_1_K=8.6e-6, flow=flow,
                    reference_temperature_K=298.0, source="Lesuer 2000 (JC), handbook thermo-elastic")


def mild_steel_power_law(dissipated_fraction: float = 1.0, thermal_softening: bool = False) -> Material:
    """Illustrative mild steel with the power law of eqs 2.70-2.71 (figure 2.1).

    Not fitted to a test: sigma1 250 MPa, b 50, n 4, saturation 150 MPa with d 20,
    sigma_v 60 MPa, reference rate 1 /s, m 10; optional linear softening 1e-3 /K on
    every term. Thermo-elastic constants as P265GH.
    """
    omega = 1e-3 if thermal_softening else 0.0
    flow = single_law("power_law", dissipated_fraction, sigma1_Pa=250e6, b=50.0, n=4.0, sigma_sat_Pa=150e6,
                      d=20.0, sigma_v_Pa=60e6, reference_strain_rate_1_s=1.0, m=10.0, omega1_1_K=omega,
                      omega_sat_1_K=omega, omega_v_1_K=omega)
    return Material("mild_steel_power_law", flow=flow, source="illustrative (eqs 2.70-2.71)",
                    **_P265GH_THERMOELASTIC)


PRESETS: dict[str, Callable[..., Material]] = {
    "P265GH_johnson_cook": p265gh_johnson_cook,
    "P265GH_norton_hoff": p265gh_norton_hoff,
    "P265GH_table_4_3": p265gh_convection_test,
    "copper_taylor_bar": copper_taylor_bar,
    "Ti6Al4V_johnson_cook": ti6al4v_johnson_cook,
    "mild_steel_power_law": mild_steel_power_law,
}


def preset(name: str, **options: object) -> Material:
    """A shipped material by name (``lmesim.materials.presets.PRESETS`` lists them)."""
    try:
        factory = PRESETS[name]
    except KeyError:
        raise MaterialError(f"unknown material preset {name!r} (have {', '.join(PRESETS)})") from None
    return factory(**options)
