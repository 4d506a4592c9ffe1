"""Homogeneous material-point paths against closed forms (flow curves, heating, Kelvin effect)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lmesim.materials import Material, preset, single_law
from lmesim.materials.driver import Loading, run_material_point

from .conftest import STEEL, model_materials

NO_EXPANSION = {**STEEL, "expansion_1_K": 0.0, "modulus_temperature_coefficient_1_K": 0.0}


def _tension(material, rate, T0, mode="imposed", end_strain=0.3, dt=None):
    dt = dt or end_strain / 600 / rate
    loading = Loading("uniaxial_strain_rate", mode, lambda t: T0, rate=lambda t: rate)
    hist = run_material_point(material, loading, end_strain / rate, dt)
    assert hist.status == "completed", hist.message
    return hist


@pytest.mark.parametrize("name", list(model_materials()))
def test_uniaxial_tension_follows_the_flow_stress_curve(materials, name):
    rate = 0.5
    T0 = 875.0 if name.startswith("P265GH") else 450.0
    hist = _tension(materials[name], rate, T0)
    plastic = hist["p"] > 0.02
    assert plastic.sum() > 300
    # the lateral faces are free
    assert np.abs(hist["stress_yy_Pa"]).max() < 1e-3 * np.abs(hist["stress_xx_Pa"]).max()
    # sigma_y at the point's own plastic rate (which lags the imposed one while the elastic
    # strain still grows)
    expected = materials[name].flow.flow_stress(hist["p"][plastic], hist["pdot_1_s"][plastic], T0)
    # the laws are true-stress laws: their energies are scaled from the thermally dilated
    # volume J_th, so they bound tau / J_th = J_el sigma; the Cauchy stress itself differs by
    # the elastic dilatation J_el (0.1-0.3 % here)
    mat = materials[name]
    s = 1.0 - mat.modulus_temperature_coefficient_1_K * (T0 - mat.reference_temperature_K)
    J_th = np.exp(3.0 * mat.expansion_1_K * (T0 - mat.reference_temperature_K) / s)
    J = (hist["F_xx"] * hist["F_yy"] * hist["F_zz"])[plastic]
    assert np.abs(hist["stress_xx_Pa"][plastic] / expected - 1.0).max() < 1e-2
    err = np.abs(hist["stress_xx_Pa"][plastic] * J / J_th / expected - 1.0).max()
    assert err < 5e-3, f"{name}: largest deviation from sigma_y(p, pdot, T) {err:.2e}"


def test_adiabatic_heating_equals_plastic_work_closed_form():
    s0, H = 300e6, 800e6
    mat = Material("lin", flow=single_law("linear", 1.0, yield_stress_Pa=s0, hardening_modulus_Pa=H),
                   **NO_EXPANSION)
    hist = _tension(mat, 1.0, 293.15, "adiabatic", end_strain=0.5)
    p = hist["p"][-1]
    rho_c = mat.density_kg_m3 * mat.heat_capacity_J_kgK
    expected = (s0 * p + 0.5 * H * p * p) / rho_c
    rise = hist["T_K"][-1] - 293.15
    assert abs(rise / expected - 1.0) < 0.01
    # and the dissipated energy is what heated it
    np.testing.assert_allclose(hist["dissipated_J_m3"][-1], s0 * p + 0.5 * H * p * p, rtol=2e-3)


def test_adiabatic_heating_with_thermal_softening_matches_the_ode():
    mat = preset("Ti6Al4V_johnson_cook")
    mat = Material("ti", flow=mat.flow, density_kg_m3=mat.density_kg_m3, young_Pa=mat.young_Pa,
                   poisson=mat.poisson, heat_capacity_J_kgK=mat.heat_capacity_J_kgK,
                   conductivity_W_mK=mat.conductivity_W_mK, reference_temperature_K=298.0)
    rate, T0 = 10.0, 298.0
    hist = _tension(mat, rate, T0, "adiabatic", end_strain=0.6)
    rho_c = mat.density_kg_m3 * mat.heat_capacity_J_kgK
    onset = np.flatnonzero(hist["p"] > 0)[0]
    sol = solve_ivp(lambda p, T: mat.flow.flow_stress(p, rate, T) / rho_c,
                    (hist["p"][onset], hist["p"][-1]), [hist["T_K"][onset]], rtol=1e-10, atol=1e-10)
    rise_ode = sol.y[0, -1] - T0
    rise = hist["T_K"][-1] - T0
    assert rise > 100.0
    assert abs(rise / rise_ode - 1.0) < 0.01


def test_stored_fraction_lowers_the_heating_by_exactly_that_fraction():
    def run(beta):
        law = single_law("linear", beta, yield_stress_Pa=300e6, hardening_modulus_Pa=800e6)
        return _tension(Material("lin", flow=law, **NO_EXPANSION), 1.0, 293.15, "adiabatic", end_strain=0.4)
    full, part = run(1.0), run(0.6)
    ratio = (part["T_K"][-1] - 293.15) / (full["T_K"][-1] - 293.15)
    assert abs(ratio - 0.6) < 1e-3
    # same stress-strain curve (figures 2.1-2.3): the split changes the temperature only
    np.testing.assert_allclose(part["stress_xx_Pa"], full["stress_xx_Pa"], rtol=1e-3, atol=1e3)
    # stored + dissipated = plastic work
    np.testing.assert_allclose(part["stored_J_m3"][-1] + part["dissipated_J_m3"][-1],
                               part["plastic_work_J_m3"][-1], rtol=2e-3)


def test_thermoelastic_cooling_in_adiabatic_elastic_tension():
    law = single_law("linear", 1.0, yield_stress_Pa=5e9)
    mat = Material("kelvin", flow=law, **{**STEEL, "modulus_temperature_coefficient_1_K": 0.0})
    T0 = 293.15
    hist = _tension(mat, 1e-3, T0, "adiabatic", end_strain=2e-3, dt=0.1)
    assert hist["p"][-1] == 0.0
    sigma = hist["stress_xx_Pa"][-1]
    expected = -mat.expansion_1_K * T0 * sigma / (mat.density_kg_m3 * mat.heat_capacity_J_kgK)
    assert abs((hist["T_K"][-1] - T0) / expected - 1.0) < 0.02
    # sharper: c of the free energy is at constant strain; the lateral faces are at constant stress
    c_stress = mat.heat_capacity_J_kgK + 9 * mat.bulk_modulus_Pa * mat.expansion_1_K**2 * T0 / mat.density_kg_m3
    assert abs((hist["T_K"][-1] - T0) / (expected * mat.heat_capacity_J_kgK / c_stress) - 1.0) < 2e-3


def test_time_step_convergence_is_first_order_for_a_rate_dependent_law(materials):
    mat = materials["norton_hoff"]

    def stress_at_end(dt):
        hist = run_material_point(mat, Loading("uniaxial_strain_rate", "adiabatic", lambda t: 450.0,
                                               rate=lambda t: 1.0), 0.2, dt)
        return hist["stress_xx_Pa"][-1], hist["T_K"][-1]

    ref = stress_at_end(0.2 / 12800)
    dts = np.array([0.2 / 100, 0.2 / 200, 0.2 / 400, 0.2 / 800])
    errs = np.array([[abs(v - r) for v, r in zip(stress_at_end(dt), ref, strict=True)] for dt in dts])
    for j in range(2):
        rate = np.polyfit(np.log(dts), np.log(errs[:, j]), 1)[0]
        assert 0.85 < rate < 1.2, f"observed order {rate:.2f}"


def test_creep_under_constant_stress_follows_norton_hoff():
    law = single_law("norton_hoff", 1.0, A_Pa=100e6, m=0.2, reference_strain_rate_1_s=1e-3, n=0.0, p0=1.0)
    mat = Material("nh", flow=law, **NO_EXPANSION)
    sigma = 150e6
    hist = run_material_point(mat, Loading("uniaxial_stress", "imposed", lambda t: 293.15,
                                           stress=lambda t: sigma), 1.0, 1e-3)
    assert hist.status == "completed"
    expected_rate = 1e-3 * (sigma / 100e6) ** (1 / 0.2)
    np.testing.assert_allclose(hist["stress_xx_Pa"][-1], sigma, rtol=1e-9)
    np.testing.assert_allclose(hist["pdot_1_s"][-100:], expected_rate, rtol=5e-3)


def test_simple_shear_is_isochoric_and_yields_at_the_shear_flow_stress():
    mat = Material("lin", flow=single_law("linear", 1.0, yield_stress_Pa=300e6), **NO_EXPANSION)
    hist = run_material_point(mat, Loading("simple_shear", "imposed", lambda t: 293.15, rate=lambda t: 1.0), 0.05,
                              1e-4)
    assert hist.status == "completed"
    # small shear after yield: tau ~ sigma_y / sqrt(3)
    np.testing.assert_allclose(hist["stress_xy_Pa"][-1], 300e6 / np.sqrt(3), rtol=5e-3)


def test_imposed_temperature_history_softens_the_flow_stress_on_the_way():
    from lmesim.physics.conditions import TimeFunction

    law = single_law("linear", 1.0, yield_stress_Pa=300e6, hardening_modulus_Pa=500e6, omega_1_K=1e-3)
    mat = Material("lin", flow=law, **NO_EXPANSION)
    ramp = TimeFunction.from_lists([0.0, 0.3], [293.15, 693.15])
    hist = run_material_point(mat, Loading("uniaxial_strain_rate", "imposed", ramp, rate=lambda t: 1.0), 0.3, 5e-4)
    assert hist.status == "completed"
    np.testing.assert_allclose(hist["T_K"], [ramp(t) for t in hist.time_s], rtol=1e-14)
    plastic = hist["p"] > 0.02
    expected = (300e6 + 500e6 * hist["p"]) * (1.0 - 1e-3 * (hist["T_K"] - 293.15))
    np.testing.assert_allclose(hist["mises_kirchhoff_Pa"][plastic], expected[plastic], rtol=3e-3)
