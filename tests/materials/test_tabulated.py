"""Thermo-elastic data tabulated against temperature in the constitutive update (issue 16 item 3).

* heat capacity c(T) (piecewise linear): the exact heat-capacity energy W^T with
  ``-T d2W^T/dT2 = rho0 c(T)``, zero entropy at T_r, and the internal energy of heating equal
  to ``int rho0 c dT``, through the update;
* Young's modulus E(T), expansion alpha(T) and the flow-stress factor g(T) (monotone cubics):
  every derivative of the update against finite differences, elastic and plastic, and the
  volumetric energy (the one definition the locking-free body also uses) against its formula;
* the tables' interpolation itself: the monotone cubic's derivatives and integral, no
  overshoot, constant beyond the ends.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad

from lmesim.core.fields import FieldStore
from lmesim.materials import ConstitutiveUpdate, Material, single_law
from lmesim.materials.tables import TemperatureTable, capacity_block, capacity_eval, cubic_block, cubic_values
from lmesim.materials.update import capacity_energy

from .conftest import STEEL

RHO = STEEL["density_kg_m3"]
#: c(T), J/(kg K): a transformation peak on a slope (EN 1993-1-2's shape, coarser)
C_TABLE = {"temperatures_K": [293.15, 600.0, 900.0, 1000.0, 1008.15, 1020.0, 1100.0, 1400.0],
           "values": [440.0, 560.0, 850.0, 1500.0, 5000.0, 1400.0, 700.0, 650.0]}


def _c(T: float) -> float:
    return float(np.interp(T, C_TABLE["temperatures_K"], C_TABLE["values"]))


def _material(**changes) -> Material:
    law = single_law("linear", 0.7, yield_stress_Pa=400e6, hardening_modulus_Pa=1e9, omega_1_K=5e-4)
    return Material("tabulated", flow=law, **{**STEEL, **changes})


def test_tabulated_capacity_energy_is_exact():
    mat = _material(heat_capacity_J_kgK=C_TABLE)
    assert float(mat.heat_capacity_J_kgK) == pytest.approx(440.0)
    elastic = mat.pack()
    Tr = mat.reference_temperature_K
    for T in (250.0, 293.15, 450.0, 1004.0, 1011.0, 1250.0, 1500.0):  # below the table, on its knots, beyond
        W, W1, W2 = capacity_energy(T, elastic)
        entropy = quad(lambda s: RHO * _c(s) / s, Tr, T, points=C_TABLE["temperatures_K"], limit=200)[0]
        energy = quad(lambda s: RHO * _c(s), Tr, T, points=C_TABLE["temperatures_K"], limit=200)[0]
        assert W1 == pytest.approx(-entropy, rel=1e-11, abs=1e-6)
        assert W == pytest.approx(energy - T * entropy, rel=1e-10, abs=1e-3)
        assert -T * W2 == pytest.approx(RHO * _c(T), rel=1e-13)
    # the constant form is unchanged: rho c [(T - T_r) - T log(T / T_r)]
    const = _material().pack()
    rc = RHO * STEEL["heat_capacity_J_kgK"]
    assert capacity_energy(700.0, const)[0] == pytest.approx(rc * ((700.0 - Tr) - 700.0 * math.log(700.0 / Tr)),
                                                             rel=1e-15)


def test_capacity_block_integrals_and_derivatives():
    table = TemperatureTable.from_value(C_TABLE)
    block = capacity_block(table, 2.0)
    for T in (200.0, 293.15, 700.0, 1008.15, 1012.0, 1600.0):
        y, c0, c1 = capacity_eval(block, 0, T)
        assert y == pytest.approx(2.0 * _c(T), rel=1e-14)
        t0 = table.temperatures_K[0]
        assert c0 == pytest.approx(2.0 * quad(_c, t0, T, points=table.temperatures_K, limit=200)[0], rel=1e-12,
                                   abs=1e-9)
        assert c1 == pytest.approx(2.0 * quad(lambda s: _c(s) / s, t0, T, points=table.temperatures_K,
                                              limit=200)[0], rel=1e-12, abs=1e-12)


def test_energy_of_heating_equals_the_integral_of_c():
    """At F = I without expansion the internal energy W + T rho eta of the update rises by int rho c dT."""
    mat = _material(heat_capacity_J_kgK=C_TABLE, expansion_1_K=0.0, modulus_temperature_coefficient_1_K=0.0)
    update = ConstitutiveUpdate(mat)
    T0 = 900.0
    temps = np.array([950.0, 1005.0, 1008.15, 1015.0, 1100.0, 1350.0])
    store = FieldStore(temps.size)
    update.init_state(store, T0)
    F = np.broadcast_to(np.eye(3), (temps.size, 3, 3)).copy()
    res = update.evaluate(store, F, temps, 1.0)
    assert np.all(res.status == 0)
    e0 = store["free_energy"] + T0 * store["rho_eta"]
    e1 = res.free_energy + temps * res.rho_eta
    for i, T in enumerate(temps):
        heat = quad(lambda s: RHO * _c(s), T0, T, points=C_TABLE["temperatures_K"], limit=200)[0]
        assert e1[i] - e0[i] == pytest.approx(heat, rel=1e-10)
    latent = quad(lambda s: _c(s) - 700.0, 1000.0, 1020.0, points=[1008.15])[0]
    assert latent > 2.5e4  # J/kg under the peak: the test crosses a real transformation


@pytest.mark.parametrize("kind", ["elastic", "plastic"])
def test_derivatives_with_a_tabulated_capacity_match_finite_differences(kind):
    from lmesim.materials.checks import probe_state, tangent_errors

    update = ConstitutiveUpdate(_material(heat_capacity_J_kgK=C_TABLE))
    store, F, T = probe_state(update, kind, 1003.0, np.random.default_rng(11))  # on the peak's rising side
    for errors in tangent_errors(update, store, F, T, 1e-3):
        for block in ("P", "FF", "FT", "dWdT", "TT"):
            assert errors[block] < 1e-6, f"{block}: {errors[block]:.2e}"


# -- E(T), alpha(T): monotone cubics ------------------------------------------------------------
#: E(T) in Pa with a steep drop (ASME-like to 870 K, then softer), alpha(T) with a transformation dip
E_TABLE = {"temperatures_K": [293.15, 473.15, 673.15, 873.15, 1073.15, 1273.15],
           "values": [200e9, 190e9, 170e9, 120e9, 40e9, 15e9]}
ALPHA_TABLE = {"temperatures_K": [293.15, 700.0, 1000.0, 1020.0, 1130.0, 1150.0, 1500.0],
               "values": [1.2e-5, 1.5e-5, 1.8e-5, 0.0, 0.0, 2.0e-5, 2.0e-5]}
TABULATED = {
    "E": dict(young_Pa=E_TABLE, modulus_temperature_coefficient_1_K=0.0),
    "alpha": dict(expansion_1_K=ALPHA_TABLE),
    "E_alpha_c": dict(young_Pa=E_TABLE, modulus_temperature_coefficient_1_K=0.0, expansion_1_K=ALPHA_TABLE,
                      heat_capacity_J_kgK=C_TABLE),
}


def test_monotone_cubic_kernel_and_numpy_twin_agree_and_do_not_overshoot():
    from lmesim.materials.tables import cubic_eval

    table = TemperatureTable.from_value(ALPHA_TABLE)
    block = cubic_block(table)
    T = np.linspace(250.0, 1600.0, 2701)
    y, y1, y2, integral = cubic_values(block, T)
    kernel = np.array([cubic_eval(block, 0, t) for t in T])
    np.testing.assert_allclose(kernel, np.stack([y, y1, y2, integral], axis=1), rtol=1e-13, atol=1e-20)
    knots = np.asarray(ALPHA_TABLE["temperatures_K"])
    np.testing.assert_allclose(cubic_values(block, knots)[0], ALPHA_TABLE["values"], atol=1e-20)  # interpolates
    assert y.min() >= 0.0 and y.max() <= 2.0e-5 * (1 + 1e-14)  # monotone between knots: no overshoot
    h = 1e-4
    inner = (T > 300.0) & (T < 1490.0) & (np.min(np.abs(T[:, None] - knots[None, :]), axis=1) > 1e-2)
    for k, d in enumerate((y1, y2)):
        fd = (cubic_values(block, T + h)[k] - cubic_values(block, T - h)[k]) / (2 * h)
        np.testing.assert_allclose(d[inner], fd[inner], rtol=1e-6, atol=1e-6 * np.abs(d).max())
    # C1 at the knots (the slope is continuous), flat at and beyond the ends
    for t in knots:
        left, right = cubic_values(block, t - 1e-9)[1], cubic_values(block, t + 1e-9)[1]
        assert abs(left - right) < 1e-6 * np.abs(y1).max()
    assert cubic_values(block, 250.0)[0] == 1.2e-5 and cubic_values(block, 250.0)[1] == 0.0
    for t in (250.0, 800.0, 1015.0, 1400.0, 1600.0):
        exact = quad(lambda s: float(cubic_values(block, s)[0]), knots[0], t, points=list(knots), limit=400)[0]
        assert float(cubic_values(block, t)[3]) == pytest.approx(exact, rel=1e-10, abs=1e-16)


@pytest.mark.parametrize("kind", ["elastic", "plastic"])
@pytest.mark.parametrize("name", list(TABULATED))
@pytest.mark.parametrize("T_prev", [640.0, 1010.0])
def test_derivatives_with_tabulated_modulus_and_expansion_match_finite_differences(name, kind, T_prev):
    from lmesim.materials.checks import probe_state, tangent_errors

    mat = _material(**TABULATED[name])
    update = ConstitutiveUpdate(dataclasses.replace(mat, stress_free_temperature_K=500.0))
    store, F, T = probe_state(update, kind, T_prev, np.random.default_rng(21))
    res = update.evaluate(store, F, T, 1e-3)
    assert np.all(res.status == 0)
    if kind == "plastic":
        assert np.all(res.dp > 0)
    for errors in tangent_errors(update, store, F, T, 1e-3):
        for block in ("P", "FF", "FT", "dWdT", "TT"):
            assert errors[block] < 1e-6, f"{block}: {errors[block]:.2e}"
        assert errors["symmetry"] < 1e-13


def test_volumetric_energy_with_tables_is_its_formula_and_its_derivatives_are_exact():
    """U = s kappa (theta - 3 eps_th)^2 / 2 with s = E(T)/E(T_r), eps_th = int_{T_sf}^T alpha (the square
    completed: zero at the free dilatation)."""
    from lmesim.materials.update import volumetric_energy

    mat = dataclasses.replace(_material(**TABULATED["E_alpha_c"]), stress_free_temperature_K=400.0)
    e = mat.pack()
    kappa = mat.bulk_modulus_Pa
    for theta, T in ((0.004, 700.0), (-0.01, 1010.0), (0.02, 1140.0)):
        s = float(mat.modulus_factor(T))
        eps = quad(lambda t: float(cubic_values(cubic_block(TemperatureTable.from_value(ALPHA_TABLE)), t)[0]),
                   400.0, T, points=ALPHA_TABLE["temperatures_K"], limit=400)[0]
        E = TemperatureTable.from_value(E_TABLE)
        assert s == pytest.approx(float(E.cubic(T) / E.cubic(mat.reference_temperature_K)), rel=1e-14)
        assert float(mat.thermal_strain(T)) == pytest.approx(eps, rel=1e-10)
        U = volumetric_energy(theta, T, e)
        assert U[0] == pytest.approx(0.5 * s * kappa * (theta - 3 * eps) ** 2, rel=1e-10)
        h = 1e-3
        Up, Um = volumetric_energy(theta, T + h, e), volumetric_energy(theta, T - h, e)
        assert U[3] == pytest.approx((Up[0] - Um[0]) / (2 * h), rel=1e-6)
        assert U[4] == pytest.approx((Up[1] - Um[1]) / (2 * h), rel=1e-6)
        assert U[5] == pytest.approx((Up[3] - Um[3]) / (2 * h), rel=1e-5, abs=1e-6 * abs(U[3]))
        ht = 1e-7
        assert U[1] == pytest.approx((volumetric_energy(theta + ht, T, e)[0] - volumetric_energy(theta - ht, T, e)[0])
                                     / (2 * ht), rel=1e-7)


@pytest.mark.parametrize("tables", ["E_alpha_c", "alpha_only"])
def test_a_free_body_heats_by_the_c_table_whatever_its_expansion_and_modulus_tables(tables):
    """Stress-free (F = exp(eps_th) I) with tabulated E and alpha, the internal energy W + T rho eta of the
    update rises by int rho c dT, and -T d2W/dT2 is rho c(T): the c table is the free body's heat
    capacity. The thesis's U = s kappa theta^2 / 2 - 3 kappa0 m theta misses it by
    -T d2/dT2 (9 kappa0^2 m^2 / (2 s kappa)) (2.6 % of the heat from 900 to 1350 K here)."""
    extra = TABULATED["E_alpha_c"] if tables == "E_alpha_c" else {"heat_capacity_J_kgK": C_TABLE,
                                                                  "expansion_1_K": ALPHA_TABLE,
                                                                  "modulus_temperature_coefficient_1_K": 0.0}
    mat = _material(**extra)
    update = ConstitutiveUpdate(mat)
    T0 = 900.0
    temps = np.array([950.0, 1005.0, 1008.15, 1015.0, 1100.0, 1350.0])
    store = FieldStore(temps.size)
    update.init_state(store, T0)
    store["T_prev"][:] = T0
    F0 = np.exp(float(mat.thermal_strain(T0))) * np.eye(3)
    start = update.evaluate(store, np.broadcast_to(F0, (temps.size, 3, 3)).copy(), np.full(temps.size, T0), 1.0)
    F = np.exp(mat.thermal_strain(temps))[:, None, None] * np.eye(3)
    res = update.evaluate(store, F, temps, 1.0)
    assert np.all(res.status == 0) and np.abs(res.P).max() < 1e-6 * mat.young_Pa * 1e-2
    e0 = start.free_energy + T0 * start.rho_eta
    e1 = res.free_energy + temps * res.rho_eta
    for i, T in enumerate(temps):
        heat = quad(lambda s: RHO * _c(s), T0, T, points=C_TABLE["temperatures_K"], limit=200)[0]
        assert e1[i] - e0[i] == pytest.approx(heat, rel=1e-8)
    # at fixed F the curvature gives the heat capacity at constant strain, c_v = c_p - 9 kappa(T) alpha^2 T / rho
    # (c_p, the free body's, is the table): typed, with alpha the derivative of the thermal strain
    h = 1e-3
    alpha = (mat.thermal_strain(temps + h) - mat.thermal_strain(temps - h)) / (2 * h)
    kappa_T = mat.bulk_modulus_Pa * mat.modulus_factor(temps)
    c_v = RHO * np.array([_c(t) for t in temps]) - 9 * kappa_T * alpha**2 * temps
    np.testing.assert_allclose(-temps * res.d2WdT2, c_v, rtol=1e-6)


def test_free_expansion_is_stress_free_and_the_clamped_stress_is_kappa_of_T_times_the_thermal_strain():
    """With a tabulated E the free dilatation is 3 eps_th(T) whatever E does (not 3 eps_th / s), and a point held
    at F = I carries the pressure 3 kappa(T) eps_th(T)."""
    mat = _material(**TABULATED["E_alpha_c"])
    update = ConstitutiveUpdate(mat)
    temps = np.array([600.0, 1010.0, 1200.0])
    store = FieldStore(temps.size)
    update.init_state(store, mat.reference_temperature_K)
    eps = mat.thermal_strain(temps)
    assert np.all(eps > 0) and eps[2] > eps[1]
    free = np.exp(eps)[:, None, None] * np.eye(3)
    res = update.evaluate(store, free, temps, 1.0)
    assert np.abs(res.P).max() < 1e-6 * mat.young_Pa * eps.max()
    np.testing.assert_allclose(mat.thermal_dilatation(temps), np.exp(3 * eps), rtol=1e-14)
    held = update.evaluate(store, np.broadcast_to(np.eye(3), (3, 3, 3)).copy(), temps, 1.0)
    E_T = TemperatureTable.from_value(E_TABLE).cubic(temps)  # the table's cubic at T, Pa
    kappa_T = E_T / (3 * (1 - 2 * STEEL["poisson"]))
    for i in range(3):
        np.testing.assert_allclose(np.diag(held.P[i]), -3 * kappa_T[i] * eps[i], rtol=1e-12)


# -- the flow-stress factor g(T) ----------------------------------------------------------------
G_TABLE = {"temperatures_K": [293.15, 673.15, 873.15, 1073.15, 1273.15], "values": [1.0, 1.0, 0.6, 0.2, 0.08]}


@pytest.mark.parametrize("kind", ["elastic", "plastic"])
@pytest.mark.parametrize("T_prev", [800.0, 1000.0])
def test_derivatives_with_a_flow_stress_factor_match_finite_differences(kind, T_prev):
    from lmesim.materials.checks import probe_state, tangent_errors

    law = single_law("johnson_cook", 0.7, A_Pa=330e6, B_Pa=280e6, n=0.38, C=0.05, reference_strain_rate_1_s=0.05,
                     thermal_softening=0.0)
    mat = Material("g(T)", flow=law, flow_stress_factor=G_TABLE, **TABULATED["E_alpha_c"],
                   **{k: v for k, v in STEEL.items() if k not in TABULATED["E_alpha_c"]})
    update = ConstitutiveUpdate(mat)
    store, F, T = probe_state(update, kind, T_prev, np.random.default_rng(31))
    res = update.evaluate(store, F, T, 1e-3)
    assert np.all(res.status == 0) and (kind == "elastic" or np.all(res.dp > 0))
    for errors in tangent_errors(update, store, F, T, 1e-3):
        for block in ("P", "FF", "FT", "dWdT", "TT"):
            assert errors[block] < 1e-6, f"{block}: {errors[block]:.2e}"


@pytest.mark.parametrize("T", [500.0, 900.0, 1100.0])
def test_flow_stress_factor_scales_the_yield_stress(T):
    """Isothermal plastic step of a rate-independent linear law: Kirchhoff Mises = g(T) J_th (s0 + H p)."""
    law = single_law("linear", 0.6, yield_stress_Pa=400e6, hardening_modulus_Pa=1e9)
    mat = _material(expansion_1_K=1.2e-5, flow_stress_factor=G_TABLE)
    mat = dataclasses.replace(mat, flow=law)
    g = float(mat.flow_factor(T))
    assert g == pytest.approx(float(TemperatureTable.from_value(G_TABLE).cubic(T)))
    update = ConstitutiveUpdate(mat)
    store = FieldStore(1)
    update.init_state(store, T)
    J = float(mat.thermal_dilatation(T)) ** (1 / 3)
    lam = 1.03
    F = (J * np.diag([lam, lam**-0.5, lam**-0.5]))[None]
    res = update.evaluate(store, F, np.array([T]), 1e-3)
    assert res.dp[0] > 0
    expected = g * J**3 * (400e6 + 1e9 * res.p[0])
    assert res.mises_kirchhoff[0] == pytest.approx(expected, rel=1e-9)
    with pytest.raises(Exception, match="flow_stress_factor: values must be > 0"):
        _material(flow_stress_factor={"temperatures_K": [300.0, 400.0], "values": [1.0, 0.0]})
