"""A heat capacity tabulated against temperature through the coupled analysis (issue 16 item 3).

A small bar (conductivity 1e5 W/(m K): lumped) heated through its side by a constant flux q
crosses a transformation peak of c(T); its temperature follows the enthalpy balance
``rho V int_{T0}^T c dT = q A t`` and the energy balance holds, both up to the first-order error
of the entropy form of the step (``rho c T_n ln(T / T_n)`` per step).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from lmesim.app.runner import prepare
from lmesim.io.case import load_case

R, Q, RHO, T0 = 0.005, 4e5, 7850.0, 950.0
CT = [293.15, 600.0, 900.0, 1000.0, 1008.15, 1020.0, 1100.0, 1400.0]
CV = [440.0, 560.0, 850.0, 1500.0, 5000.0, 1400.0, 700.0, 650.0]

CASE = f"""
[case]
name = "heating through a transformation"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = {R}
length_m = 0.01
divisions = [2, 2]
points_per_simplex = 1

[material]
name = "c(T)"
density_kg_m3 = {RHO}
young_Pa = 2e11
poisson = 0.3
conductivity_W_mK = 1e5
heat_capacity_J_kgK = {{temperatures_K = {CT}, values = {CV}}}

[[material.flow_stress]]
model = "linear"
yield_stress_Pa = 1e12

[initial]
temperature_K = {T0}

[time]
end_s = 8.0
dt_s = 0.1
dt_max_s = 0.1

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[bc]]
type = "heat_flux"
region = "r_max"
value_W_m2 = {Q}
"""


def enthalpy(T: float) -> float:
    """rho int_{T0}^T c dT, J/m^3 (c piecewise linear)."""
    return RHO * quad(lambda s: np.interp(s, CT, CV), T0, T, points=CT, limit=200)[0]


def test_heating_across_the_peak_of_c_follows_the_enthalpy_balance(tmp_path):
    """950 K -> 1044.6 K in 8 s through the 1008 K peak: rise within 0.085 % (first order: 0.17 % at twice the
    step), energy balance 5.9e-4 (measured)."""
    path = tmp_path / "heating.toml"
    path.write_text(CASE)
    a = prepare(load_case(path))
    last = list(a.steps())[-1]
    T = a.point_values(last)["T_K"]
    exact = brentq(lambda x: enthalpy(x) - Q * (2.0 / R) * last.time_s, T0, 1400.0)  # A / V = 2 / R
    assert 1030.0 < exact < 1060.0  # past the peak
    assert abs(T.mean() - exact) < 2e-3 * (exact - T0)
    eb = a.energy_balance(last.state["state"])
    assert eb["heat_in_J"] == pytest.approx(2.0 * np.pi * R * 0.01 * Q * last.time_s, rel=1e-9)  # q A t
    assert eb["relative_residual"] < 1e-3
    # a constant c (its value at T0) would end 40 K higher: the table is what the run used
    constant = T0 + Q * (2.0 / R) * last.time_s / (RHO * np.interp(T0, CT, CV))
    assert constant - exact > 30.0
