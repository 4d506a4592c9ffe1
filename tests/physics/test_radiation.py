"""Radiation to ambient and a temperature-dependent convection coefficient (issue 16 item 3).

* The surface losses' values, slopes and integrals against their formulas and quadrature;
* the boundary-heat term with radiation and a tabulated ``h`` against finite differences
  (residual = d energy / dT, tangent = d residual / dT, symmetric, negative diagonal);
* a bar cooling by radiation alone against the closed-form lumped solution of
  ``rho c V dT/dt = -eps sigma A (T^4 - T_a^4)``, at two steps (first order in dt), with the
  energy balance (``heat_out_J`` = the internal energy lost).

Lumped solution: with ``b = eps sigma A / (rho c V)`` and ``1/(s^4 - a^4) =
[1/(s^2 - a^2) - 1/(s^2 + a^2)] / (2 a^2)``,
``t(T) = [g(T) - g(T_0)] / (4 b T_a^3)``, ``g(s) = ln((s + T_a)/(s - T_a)) + 2 atan(s / T_a)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from lmesim.app.runner import prepare
from lmesim.io.case import load_case
from lmesim.materials.tables import TemperatureTable
from lmesim.physics.conditions import STEFAN_BOLTZMANN, Convection, Radiation
from lmesim.physics.terms import BoundaryHeat

from .test_terms import _check_term, _context

H_TABLE = TemperatureTable((300.0, 450.0, 600.0), (10.0, 40.0, 25.0))


def test_radiation_loss_its_slope_and_its_integral():
    rad = Radiation(np.array([True]), 0.7, 300.0)
    T, T_n = np.array([1150.0, 402.0]), np.array([1200.0, 400.0])
    q, dq, integral = rad.loss(T, T_n, 300.0)
    c = 0.7 * STEFAN_BOLTZMANN
    np.testing.assert_allclose(q, c * (T**4 - 300.0**4), rtol=1e-14)
    np.testing.assert_allclose(dq, 4 * c * T**3, rtol=1e-14)
    for i in range(2):
        expected = quad(lambda s: c * (s**4 - 300.0**4), T_n[i], T[i], epsabs=0, epsrel=1e-13)[0]
        assert integral[i] == pytest.approx(expected, rel=1e-12)
    assert STEFAN_BOLTZMANN == 5.670374419e-8  # CODATA 2018, exact


def test_tabulated_convection_loss_slope_and_integral():
    conv = Convection(np.array([True]), H_TABLE, 290.0)
    T = np.array([280.0, 350.0, 449.0, 520.0, 700.0])  # below, inside both pieces, above
    T_n = np.array([310.0, 330.0, 470.0, 560.0, 590.0])
    q, dq, integral = conv.loss(T, T_n, 290.0)
    np.testing.assert_allclose(q, np.interp(T, H_TABLE.temperatures_K, H_TABLE.values) * (T - 290.0), rtol=1e-14)
    eps = 1e-5
    fd = (conv.loss(T + eps, T_n, 290.0)[0] - conv.loss(T - eps, T_n, 290.0)[0]) / (2 * eps)
    np.testing.assert_allclose(dq, fd, rtol=1e-8)
    for i in range(T.size):
        f = lambda s: np.interp(s, H_TABLE.temperatures_K, H_TABLE.values) * (s - 290.0)  # noqa: E731
        expected = quad(f, T_n[i], T[i], points=[300.0, 450.0, 600.0], epsabs=0, epsrel=1e-12, limit=200)[0]
        assert integral[i] == pytest.approx(expected, rel=1e-10, abs=1e-9)
    # a number keeps the former closed form
    const = Convection(np.array([True]), 25.0, 290.0)
    np.testing.assert_allclose(const.loss(T, T_n, 290.0)[2], 12.5 * ((T - 290.0) ** 2 - (T_n - 290.0) ** 2))


CASE = """
[case]
name = "radiation"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.004
length_m = 0.006
divisions = [3, 4]
points_per_simplex = 1

[material]
preset = "P265GH_table_4_3"

[time]
end_s = 1.0
dt_s = 0.1

[initial]
temperature_K = 400.0

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[bc]]
type = "radiation"
region = "r_max"
emissivity = 0.8
ambient_temperature_K = {times_s = [0.0, 1.0], values = [300.0, 350.0]}

[[bc]]
type = "radiation"
region = "z_max"
emissivity = 0.5
ambient_temperature_K = 280.0

[[bc]]
type = "convection"
region = "r_max"
h_W_m2K = {temperatures_K = [300.0, 450.0, 600.0], values = [10.0, 40.0, 25.0]}
air_temperature_K = 290.0
"""


def test_boundary_heat_with_radiation_and_a_tabulated_h_against_finite_differences(tmp_path):
    path = tmp_path / "radiation.toml"
    path.write_text(CASE)
    a = prepare(load_case(path))
    term = next(t for t in a.problem.terms if isinstance(t, BoundaryHeat))
    assert len(term.radiation) == 2 and isinstance(term.convection[0].coefficient, TemperatureTable)
    state, ctx = _context(a)
    rng = np.random.default_rng(5)
    z = state.z.copy()
    # 380-520 K at the nodes: both pieces of the h table, off its knots
    z[a.body.T_dofs] = 451.0 + 60.0 * rng.uniform(-1, 1, a.disc.n_nodes)
    prep = term.begin_step(ctx)
    k = _check_term(term, z, ctx, prep, a.body.T_dofs, h=1e-4, rel=1e-6)
    assert np.all(np.diag(k)[a.body.T_dofs][np.abs(np.diag(k)[a.body.T_dofs]) > 0] < 0.0)  # a maximum in T
    v = term.evaluate(z, ctx, prep)
    assert v.heat_out > 0 and v.heat_in == 0.0
    # the radiation term alone: slope 4 eps sigma T^3 (a wrong power or factor fails the FD check above)
    only = BoundaryHeat(term.nb, term.weight, term.x, term.T_dofs, radiation=term.radiation[1:])
    Tq = term.nb @ z[a.body.T_dofs]
    pts = term.radiation[1].points
    flow = only.evaluate(z, ctx, only.begin_step(ctx)).heat_out
    expected = float(np.sum(term.weight[pts] * 0.5 * STEFAN_BOLTZMANN * (Tq[pts] ** 4 - 280.0**4)))
    assert flow == pytest.approx(expected, rel=1e-12)


RHO, C, EPS, TA, T0 = 7850.0, 470.0, 0.8, 300.0, 1200.0
RADIUS = 0.005

COOLING = f"""
[case]
name = "radiative cooling"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = {RADIUS}
length_m = 0.01
divisions = [2, 2]
points_per_simplex = 1

[material]
name = "conducting steel"
density_kg_m3 = {RHO}
young_Pa = 2e11
poisson = 0.3
conductivity_W_mK = 1e5
heat_capacity_J_kgK = {C}

[[material.flow_stress]]
model = "linear"
yield_stress_Pa = 1e12

[initial]
temperature_K = {T0}

[time]
end_s = 100.0
dt_s = {{dt}}
dt_max_s = {{dt}}

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[bc]]
type = "radiation"
region = "r_max"
emissivity = {EPS}
ambient_temperature_K = {TA}
"""


def lumped_time(T: float) -> float:
    """Time (s) for the lumped bar (A / V = 2 / R, only the side radiates) to cool from T0 to T."""
    b = EPS * STEFAN_BOLTZMANN * (2.0 / RADIUS) / (RHO * C)

    def g(s: float) -> float:
        return math.log((s + TA) / (s - TA)) + 2.0 * math.atan(s / TA)

    return (g(T) - g(T0)) / (4.0 * b * TA**3)


def _cooling(tmp_path, dt: float) -> tuple[float, float, dict]:
    """(T at the end, the lumped T at that time, the energy balance) of the radiating bar."""
    path = tmp_path / f"cooling_{dt:g}.toml"
    path.write_text(COOLING.format(dt=dt))
    a = prepare(load_case(path))
    last = list(a.steps())[-1]
    T = a.point_values(last)["T_K"]
    assert np.ptp(T) < 1e-3  # lumped: Biot number 2e-5
    exact = brentq(lambda s: lumped_time(s) - last.time_s, TA + 1e-9, T0)
    return float(T.mean()), exact, a.energy_balance(last.state["state"])


def test_bar_cooling_by_radiation_follows_the_lumped_closed_form(tmp_path):
    """100 s, 1200 K -> 788.9 K: the error of the temperature drop is first order in dt: 0.48 % at dt = 1 s,
    0.95 % at 2 s (0.24 % at 0.5 s), what backward Euler gives on the lumped equation itself."""
    T1, exact, eb = _cooling(tmp_path, 1.0)
    T2, exact2, _ = _cooling(tmp_path, 2.0)
    assert exact == exact2 and 780.0 < exact < 800.0
    err1, err2 = abs(T1 - exact) / (T0 - exact), abs(T2 - exact) / (T0 - exact)
    assert err1 < 5e-3
    assert 1.8 < err2 / err1 < 2.2  # backward Euler: first order
    # the energy balance: what radiated out is the internal energy lost, rho c V (T0 - T) with c constant, up to
    # the entropy form's first-order gap (rho c T_n ln(T / T_n) per step instead of rho c (T - T_n)): 2.5e-3 at
    # dt = 1 s, 1.2e-3 at 0.5 s
    volume = math.pi * RADIUS**2 * 0.01
    assert eb["heat_out_J"] == pytest.approx(RHO * C * volume * (T0 - T1), rel=4e-3)
    assert eb["heat_out_J"] > 1000.0 and eb["relative_residual"] < 4e-3
