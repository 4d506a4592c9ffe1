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
* The ``*_tables`` variants keep the thesis's flow laws and replace the constants by tables of
  temperature for forming and welding (:func:`c_mn_steel_tables`): representative of C-Mn
  steel, not measured on P265GH (sources there and in docs/materials.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from lmesim.materials.material import FlowDomain, Material, MaterialError, blended, single_law

C_TO_K = 273.15
#: Width of the smooth blend across the 600 C phase change of P265GH (lmesim's choice).
P265GH_BLEND_WIDTH_K = 40.0
_P265GH_THERMOELASTIC = dict(density_kg_m3=7850.0, young_Pa=200e9, poisson=0.29, heat_capacity_J_kgK=470.0,
                             conductivity_W_mK=52.0, expansion_1_K=1e-5)


#: EN 1993-1-2:2005 (Eurocode 3 part 1-2) section 3.4, carbon steel, as functions of theta in deg C
def _ec3_heat_capacity(theta: np.ndarray) -> np.ndarray:
    """c_a(theta), J/(kg K), eq. 3.2 of EN 1993-1-2 (20-1200 C; peak 5000 J/(kg K) at 735 C)."""
    th = np.asarray(theta, dtype=float)
    return np.where(th < 600.0, 425.0 + 7.73e-1 * th - 1.69e-3 * th**2 + 2.22e-6 * th**3,
                    np.where(th < 735.0, 666.0 + 13002.0 / (738.0 - th),
                             np.where(th < 900.0, 545.0 + 17820.0 / (th - 731.0), 650.0)))


def _ec3_conductivity(theta: np.ndarray) -> np.ndarray:
    """lambda_a(theta), W/(m K), eq. 3.3 of EN 1993-1-2: 54 - 3.33e-2 theta to 800 C, 27.3 above."""
    th = np.asarray(theta, dtype=float)
    return np.where(th < 800.0, 54.0 - 3.33e-2 * th, 27.3)


def _ec3_expansion(theta: np.ndarray) -> np.ndarray:
    """alpha(theta), 1/K: the derivative of EN 1993-1-2's thermal elongation (eq. 3.1a): 1.2e-5 + 0.8e-8 theta
    to 750 C, 0 on the plateau to 860 C (the ferrite-austenite transformation), 2e-5 above."""
    th = np.asarray(theta, dtype=float)
    return np.where(th < 750.0, 1.2e-5 + 0.8e-8 * th, np.where(th <= 860.0, 0.0, 2.0e-5))


#: knots (deg C) of the piecewise-linear c(T): dense on the 735 C peak, where the EN 1993-1-2 curve has
#: a pole-like shape (its enthalpy from 20 to 1200 C is kept within 0.5 %, over 600-900 C within 1.3 %)
_C_KNOTS_C = (20, 100, 200, 300, 400, 500, 550, 600, 650, 680, 700, 710, 720, 725, 730, 733, 735, 737, 740, 745,
              750, 760, 775, 800, 850, 900, 1200)
#: knots (deg C) of the expansion coefficient: the plateau's ends as 20 K steps centred on 750 and 860 C (the
#: cubic's step is symmetric: the elongation is kept outside the steps, within 1e-5 at 1200 C). Not narrower: the
#: thermal strain's curvature under a pressure p adds about 3 p alpha' to d2W/dT2, which must stay well below the
#: heat capacity's -rho c / T; with 5 K steps under 300 MPa a tenth of it is left at 860 C, at 20 K the
#: potential stays concave with margin (tests/materials/test_presets_tables.py). The 5 K steps, with the thesis's
#: volumetric energy, made it convex at 750 C and stalled Newton in cooling welds (docs/welding.md)
_ALPHA_KNOTS_C = (20, 200, 400, 600, 740, 760, 850, 870, 1200)
#: Young's modulus, GPa: ASME BPVC Section II-D Table TM-1, carbon steels with C <= 0.30 %, at 70-1100 F
#: (21-593 C; as printed in Roark's Formulas for Stress and Strain, "temperature effects of elastic modulus")
_ASME_E_C = (21.0, 93.0, 149.0, 204.0, 260.0, 316.0, 371.0, 427.0, 482.0, 538.0, 593.0)
_ASME_E_GPA = (203.4, 198.6, 195.1, 191.0, 188.2, 184.1, 175.8, 166.9, 154.4, 140.7, 124.1)
#: above 593 C: the shape of EN 1993-1-2 Table 3.1's k_E (0.31 at 600 C, 0.13, 0.09, 0.0675, 0.045, 0.0225 at
#: 700-1100 C) joined to ASME's value at 593 C; held at its 1100 C value beyond (EN's 0 at 1200 C is no modulus)
_EC3_KE = {600.0: 0.31, 700.0: 0.13, 800.0: 0.09, 900.0: 0.0675, 1000.0: 0.045, 1100.0: 0.0225}


def c_mn_steel_tables(young_Pa: float = 200e9) -> dict[str, dict[str, list[float]]]:
    """Temperature tables of a C-Mn steel for forming and welding (``{temperatures_K, values}`` per key).

    Representative of low-carbon / C-Mn steels, not measured on P265GH:

    * ``conductivity_W_mK``, ``heat_capacity_J_kgK`` (with the 735 C transformation peak of
      5000 J/(kg K), the effective capacity that carries the latent heat) and
      ``expansion_1_K`` (the instantaneous coefficient, zero on the 750-860 C plateau): the
      carbon-steel curves of EN 1993-1-2:2005 section 3.4, 20-1200 C;
    * ``young_Pa``: ASME BPVC II-D Table TM-1 (carbon steels, C <= 0.30 %) to 593 C, scaled so
      that 21 C gives ``young_Pa`` (Table 4.3's 200 GPa), then EN 1993-1-2's k_E shape to
      1100 C (9 GPa there), constant beyond. EN 1993-1-2's own k_E is a fire-design (creep
      including) slope; ASME's is the elastic modulus, which the forming and weld steps of
      seconds see.

    The tables end with flat pieces (the cubic of E and alpha is flat at its end knots).
    """
    cap_C = np.asarray(_C_KNOTS_C, dtype=float)
    alpha_C = np.asarray(_ALPHA_KNOTS_C, dtype=float)
    e_C = list(_ASME_E_C) + [t for t in _EC3_KE if t > 600.0] + [1500.0]
    e_GPa = list(_ASME_E_GPA) + [_ASME_E_GPA[-1] * _EC3_KE[t] / _EC3_KE[600.0] for t in _EC3_KE if t > 600.0]
    e_GPa.append(e_GPa[-1])
    scale = young_Pa / (_ASME_E_GPA[0] * 1e9)

    def table(theta_C, values) -> dict[str, list[float]]:
        return {"temperatures_K": [float(t) + C_TO_K for t in theta_C], "values": [float(v) for v in values]}

    return {
        "conductivity_W_mK": table((20.0, 800.0, 1500.0), (_ec3_conductivity(20.0), 27.3, 27.3)),
        "heat_capacity_J_kgK": table(cap_C, _ec3_heat_capacity(cap_C)),
        "expansion_1_K": table(alpha_C, _ec3_expansion(alpha_C)),
        "young_Pa": table(e_C, [v * 1e9 * scale for v in e_GPa]),
    }


#: the source line of the tabulated variants (after the flow law's)
_TABLES_SOURCE = ("Table 4.3 (nu, E at 21 C); tables representative of C-Mn steel: k(T), c(T) with the 735 C "
                  "peak, alpha(T): EN 1993-1-2:2005 3.4; E(T): ASME II-D TM-1 (C <= 0.3 %) to 593 C, "
                  "EN 1993-1-2 k_E shape to 1100 C")


def _with_tables(material: Material, name: str) -> Material:
    flow_source = material.source.split(", Table 4.3")[0]
    return dataclasses.replace(material, name=name, source=f"{flow_source}, {_TABLES_SOURCE}",
                               **c_mn_steel_tables(material.young_Pa))


def p265gh_johnson_cook(dissipated_fraction: float = 1.0, tables: bool = False) -> Material:
    """P265GH, Johnson-Cook, two domains (thesis Table 5.2, standard form); ``tables``: with
    :func:`c_mn_steel_tables` instead of Table 4.3's constants (``P265GH_johnson_cook_tables``)."""
    low = FlowDomain("johnson_cook", dict(A_Pa=330e6, B_Pa=280e6, n=1 / 2.632, C=0.0,
                                          reference_strain_rate_1_s=0.05, reference_temperature_K=300 + C_TO_K,
                                          melting_temperature_K=1500 + C_TO_K, m=1 / 0.714), dissipated_fraction)
    high = FlowDomain("johnson_cook", dict(A_Pa=125e6, B_Pa=200e6, n=1 / 10.0, C=0.18,
                                           reference_strain_rate_1_s=0.05, reference_temperature_K=600 + C_TO_K,
                                           melting_temperature_K=1500 + C_TO_K, m=1 / 2.778), dissipated_fraction)
    mat = Material("P265GH_johnson_cook", flow=blended([low, high], [600 + C_TO_K], [P265GH_BLEND_WIDTH_K]),
                   source="Foca 2015, Table 5.2 (flow), Table 4.3 (thermo-elastic)", **_P265GH_THERMOELASTIC)
    return _with_tables(mat, "P265GH_johnson_cook_tables") if tables else mat


def p265gh_norton_hoff(tables: bool = False) -> Material:
    """P265GH, Norton-Hoff, two domains (thesis Table 5.1), purely dissipative; ``tables`` as for
    :func:`p265gh_johnson_cook` (``P265GH_norton_hoff_tables``)."""
    low = FlowDomain("norton_hoff", dict(A_Pa=401e6, B_K=242.0, m=0.02, n=0.10, reference_strain_rate_1_s=0.001,
                                         p0=0.0002))
    high = FlowDomain("norton_hoff", dict(A_Pa=3.2e6, B_K=4430.0, m=0.14, n=0.09, reference_strain_rate_1_s=0.001,
                                          p0=0.0002))
    mat = Material("P265GH_norton_hoff", flow=blended([low, high], [600 + C_TO_K], [P265GH_BLEND_WIDTH_K]),
                   source="Foca 2015, Table 5.1 (flow), Table 4.3 (thermo-elastic)", **_P265GH_THERMOELASTIC)
    return _with_tables(mat, "P265GH_norton_hoff_tables") if tables else mat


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
    "P265GH_johnson_cook_tables": lambda **options: p265gh_johnson_cook(**options, tables=True),
    "P265GH_norton_hoff_tables": lambda **options: p265gh_norton_hoff(**options, tables=True),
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
