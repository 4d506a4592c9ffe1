"""The coupled solver against closed forms typed from the sources.

* free thermal expansion of a heated bar: stretch exp(alpha dT) (Hencky: log strain
  alpha dT, exactly), zero stress;
* the same bar clamped on every side: sigma = -E alpha dT / (1 - 2 nu), exactly (J = 1);
  clamped at the ends only: sigma_zz = -E alpha dT (small strain; the Hencky value exactly);
* the thermoelastic (Kelvin) effect of an adiabatic elastic bar: dT = -alpha T0 sigma / (rho c),
  and the model's exact isentrope rho c log(T / T0) = -3 kappa alpha log J;
* the conduction plate with the mechanics held: the coupled thermal equation (the heat
  equation in entropy form) converges to the linear solver's result at first order in dt.
"""

import math

import numpy as np
import pytest

from lmesim.app.runner import prepare
from lmesim.io.case import load_case

E, NU, RHO, C, K, ALPHA, T0 = 200e9, 0.3, 7850.0, 500.0, 50.0, 1.2e-5, 293.15
KAPPA = E / (3 * (1 - 2 * NU))
MU = E / (2 * (1 + NU))

MATERIAL = f"""
[material]
name = "elastic steel"
density_kg_m3 = {RHO}
young_Pa = {E}
poisson = {NU}
conductivity_W_mK = {K}
heat_capacity_J_kgK = {C}
expansion_1_K = {{alpha}}

[[material.flow_stress]]
model = "linear"
yield_stress_Pa = 1e12
hardening_modulus_Pa = 0.0
"""


def _run(tmp_path, body: str, alpha: float = ALPHA):
    path = tmp_path / "case.toml"
    path.write_text(body + MATERIAL.format(alpha=alpha))
    analysis = prepare(load_case(path))
    steps = list(analysis.steps())
    return analysis, steps


BAR = """
[case]
name = "bar"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.01
length_m = 0.04
divisions = [3, 6]
perturbation = 0.2
points_per_simplex = 1

[time]
end_s = 1.0
dt_s = 1.0
"""


def _points(analysis, step):
    return analysis.point_values(step)


def _bc(kind: str, region: str, **values) -> str:
    """One [[bc]] table of a case file."""
    lines = [f"\n[[bc]]\ntype = \"{kind}\"\nregion = \"{region}\""]
    lines += [f"{key} = {value}" for key, value in values.items()]
    return "\n".join(lines) + "\n"


ADIABATIC = "\n[thermal]\nconduction = false\n"


def test_free_thermal_expansion_is_exp_alpha_dT_and_stress_free(tmp_path):
    dT = 100.0
    a, steps = _run(tmp_path, BAR + _bc("temperature", "all", value_K=T0 + dT) + _bc("displacement", "z_min", z_m=0.0))
    last = steps[-1]
    u, T = a.body.split(last.state["state"].z)
    stretch = math.exp(ALPHA * dT)
    X = a.disc.nodes
    expected = X * (stretch - 1.0)
    np.testing.assert_allclose(u, expected, atol=1e-9 * np.abs(expected).max())
    pv = _points(a, last)
    assert pv["von_mises_Pa"].max() < 1e-6 * E * ALPHA * dT
    assert np.abs(pv["pressure_Pa"]).max() < 1e-6 * E * ALPHA * dT


def test_fully_clamped_bar_has_the_hydrostatic_thermal_stress(tmp_path):
    dT = 100.0
    a, steps = _run(tmp_path, BAR + _bc("temperature", "all", value_K=T0 + dT)
                    + _bc("displacement", "r_max", r_m=0.0, z_m=0.0) + _bc("displacement", "z_min", z_m=0.0)
                    + _bc("displacement", "z_max", z_m=0.0))
    sig = _points(a, steps[-1])["stress_Pa"]
    expected = -E * ALPHA * dT / (1 - 2 * NU)
    for i in range(3):
        np.testing.assert_allclose(sig[:, i, i], expected, rtol=1e-9)


def test_bar_clamped_at_its_ends_has_the_uniaxial_thermal_stress(tmp_path):
    dT = 10.0
    a, steps = _run(tmp_path, BAR + _bc("temperature", "all", value_K=T0 + dT) + _bc("displacement", "z_min", z_m=0.0)
                    + _bc("displacement", "z_max", z_m=0.0))
    sig = _points(a, steps[-1])["stress_Pa"]
    # small strain: -E alpha dT, up to the Cauchy/Kirchhoff factor 1/J = 1 - 2 (1 + nu) alpha dT / 3 ... (3e-4
    # here); the Hencky solution (e_rr = e_tt = e, e_zz = 0, tau_rr = 0) exactly
    np.testing.assert_allclose(sig[:, 1, 1], -E * ALPHA * dT, rtol=1e-3)
    e = 3 * KAPPA * ALPHA * dT / (2 * MU / 3 + 2 * KAPPA)
    tau_zz = 2 * MU * (-2 * e / 3) + KAPPA * (2 * e - 3 * ALPHA * dT)
    np.testing.assert_allclose(sig[:, 1, 1], tau_zz / math.exp(2 * e), rtol=1e-8)
    assert np.abs(sig[:, 0, 0]).max() < 1e-8 * E * ALPHA * dT


def test_adiabatic_elastic_bar_cools_when_stretched_by_the_kelvin_amount(tmp_path):
    stretch = 1e-4
    a, steps = _run(tmp_path, BAR + ADIABATIC + _bc("displacement", "z_min", z_m=0.0)
                    + _bc("displacement", "z_max", z_m=stretch * 0.04))
    pv = _points(a, steps[-1])
    sigma = pv["stress_Pa"][:, 1, 1]
    T = pv["T_K"]
    assert sigma.min() > 0  # in tension
    # Thomson (Kelvin): dT = -alpha T0 sigma / (rho c_p) for an adiabatic uniaxial stress, with the heat
    # capacity at constant stress c_p = c_v + 9 kappa alpha^2 T0 / rho (the model's c is c_v, at constant
    # strain; here c_p exceeds it by 1.6 %)
    c_p = C + 9 * KAPPA * ALPHA**2 * T0 / RHO
    kelvin = -ALPHA * T0 * sigma / (RHO * c_p)
    np.testing.assert_allclose(T - T0, kelvin, rtol=1e-3)
    J = np.linalg.det(steps[-1].state["terms"].F)
    np.testing.assert_allclose(T, T0 * np.exp(-3 * KAPPA * ALPHA * np.log(J) / (RHO * C)), rtol=1e-10)


def test_a_wrong_expansion_sign_fails_the_kelvin_check(tmp_path):
    """The Kelvin check can fail: with alpha < 0 the bar warms instead."""
    a, steps = _run(tmp_path, BAR + ADIABATIC + _bc("displacement", "z_min", z_m=0.0)
                    + _bc("displacement", "z_max", z_m=4e-6), alpha=-ALPHA)
    pv = _points(a, steps[-1])
    kelvin = -ALPHA * T0 * pv["stress_Pa"][:, 1, 1] / (RHO * (C + 9 * KAPPA * ALPHA**2 * T0 / RHO))
    assert not np.allclose(pv["T_K"] - T0, kelvin, rtol=0.5)


PLATE = """
[case]
name = "plate"
analysis = "{analysis}"

[geometry]
shape = "rectangle"
size_m = [0.3, 0.1]
divisions = [12, 2]
points_per_simplex = 3

[time]
end_s = 3600.0
dt_s = {dt}

[initial]
temperature_K = 293.15

[[bc]]
type = "temperature"
region = "x_min"
value_K = 393.15

[[probe]]
name = "middle"
point = [0.15, 0.05]
"""

HELD = """
[[bc]]
type = "displacement"
region = "all"
x_m = 0.0
y_m = 0.0
"""


def _probe_temperature(tmp_path, analysis_name, dt, extra=""):
    text = PLATE.format(analysis=analysis_name, dt=dt) + extra
    if analysis_name == "thermal_transient":
        text += f"\n[material]\ndensity_kg_m3 = {RHO}\nconductivity_W_mK = {K}\nheat_capacity_J_kgK = {C}\n"
        path = tmp_path / f"{analysis_name}_{dt}.toml"
        path.write_text(text)
        a = prepare(load_case(path))
        last = list(a.steps())[-1]
        return float(a.probe_sf.interpolate(last.state)[0])
    path = tmp_path / f"{analysis_name}_{dt}.toml"
    path.write_text(text + MATERIAL.format(alpha=0.0))
    a = prepare(load_case(path))
    last = list(a.steps())[-1]
    return float(a.probe_sf.interpolate(a.body.split(last.state["state"].z)[1])[0])


@pytest.mark.slow
def test_conduction_through_the_coupled_solver_converges_to_the_linear_solver(tmp_path):
    diffs = []
    for dt in (600.0, 300.0):
        linear = _probe_temperature(tmp_path, "thermal_transient", dt)
        coupled = _probe_temperature(tmp_path, "thermomechanical", dt, HELD)
        diffs.append(abs(coupled - linear))
    rise = 100.0
    assert diffs[1] < 0.01 * rise
    assert 1.5 < diffs[0] / diffs[1] < 2.7  # first order in dt: the entropy form's log(T/T_n) vs T - T_n


def test_convective_cooling_of_a_small_body_follows_newton_s_law(tmp_path):
    """A conductive disc (Biot number 1e-4) cooling by convection: T - T_air = (T0 - T_air) exp(-h A t / (rho c V))."""
    h, r, length, hot = 50.0, 0.002, 0.004, 393.15
    tau = RHO * C * (math.pi * r**2 * length) / (h * 2 * math.pi * r * length)  # side surface only
    a, steps = _run(tmp_path, f"""
[case]
name = "cooling"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = {r}
length_m = {length}
divisions = [2, 2]
points_per_simplex = 1

[initial]
temperature_K = {hot}

[time]
end_s = {0.5 * tau}
dt_s = {tau / 400}
dt_max_s = {tau / 400}

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[bc]]
type = "convection"
region = "r_max"
h_W_m2K = {h}
air_temperature_K = {T0}
""", alpha=0.0)
    T = _points(a, steps[-1])["T_K"]
    t = steps[-1].time_s
    expected = T0 + (hot - T0) * math.exp(-t / tau)
    # backward Euler at dt = tau / 400: relative error of the decay ~ dt / (2 tau) t / tau = 6e-4
    np.testing.assert_allclose(T - T0, expected - T0, rtol=2e-3)
    eb = a.energy_balance(steps[-1].state["state"])
    assert eb["heat_out_J"] > 0 and eb["relative_residual"] < 1e-2


def test_energy_balance_of_a_pulled_elastic_bar_is_half_force_times_stretch(tmp_path):
    """External work of a dead traction ramped to sigma on a free-sided bar: sigma^2 V / (2 E) (uniaxial stress)."""
    sigma, radius, length = 1.0e7, 0.01, 0.04
    a, steps = _run(tmp_path, BAR + "\n[thermal]\nmode = \"isothermal\"\n" + _bc("displacement", "z_min", z_m=0.0)
                    + _bc("traction", "z_max", z_Pa=f"{{times_s = [0.0, 1.0], values = [0.0, {sigma}]}}"))
    balance = a.energy_balance(steps[-1].state["state"])
    volume = math.pi * radius**2 * length
    np.testing.assert_allclose(balance["external_work_J"], sigma**2 * volume / (2 * E), rtol=2e-3)
    # one trapezoidal step on a response nonlinear at the order of the strain (5e-5, finite strain)
    np.testing.assert_allclose(balance["stored_elastic_J"], balance["external_work_J"], rtol=2e-4)
    assert balance["relative_residual"] < 2e-4
