"""Implicit dynamics of the coupled solver against closed forms (issue 8, "Dynamics checks").

* First axial vibration period of a slender elastic bar fixed at one end and given a
  uniform axial velocity: the tip displacement is a triangular wave of period
  ``T = 4 L / c``, ``c = sqrt(E / rho)``. Checked twice: the discrete first mode of the
  reduced stiffness and mass (generalised eigenvalue problem, cheap), and the period
  measured from the zero crossings of the tip displacement of a Newmark run.
* Average-acceleration Newmark (the trapezoidal rule) conserves ``1/2 v.M v + 1/2 u.K u``
  of a linear system exactly, for any dt: at a small amplitude (strain ~ v0 / c = 2e-6,
  so the finite-strain nonlinearity is ~1e-6 relative) kinetic + stored elastic energy
  stays constant to far better than 1e-4 over 10 periods with dissipation off.
* An elastic impact on a rigid wall (a short copper bar at -10 m/s held in z at z_min
  from t = 0): the bar's momentum change equals the trapezoidal time integral of the
  wall reaction (exactly what the Newmark velocity update does with the support force),
  and the first-law residual of the energy balance stays small.

Pochhammer-Chree dispersion (Rayleigh's correction) of the first mode, wavelength
``4 L``: ``c_1 / c = 1 - nu^2 pi^2 (R / 4L)^2 = 1 - 0.09 * 9.87 * (0.0125)^2 = 1 - 1.4e-4``,
70 times below the 1 % tolerance, so the one-dimensional closed form is the reference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse.linalg as sla

from lmesim.app.runner import prepare
from lmesim.io.case import load_case

E, NU, RHO = 200e9, 0.3, 7850.0
R, L = 0.005, 0.1
C_BAR = math.sqrt(E / RHO)
PERIOD = 4 * L / C_BAR  # 79.2 us
DT = PERIOD / 50
V0 = 0.01  # m/s: tip amplitude v0 L / c = 2e-7 m, strain 2e-6

ELASTIC = f"""
[material]
name = "elastic steel"
density_kg_m3 = {RHO}
young_Pa = {E}
poisson = {NU}
conductivity_W_mK = 50.0
heat_capacity_J_kgK = 500.0
expansion_1_K = 0.0

[[material.flow_stress]]
model = "linear"
yield_stress_Pa = 1e12
hardening_modulus_Pa = 0.0
"""

BAR = """
[case]
name = "vibrating_bar"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = {R}
length_m = {L}
divisions = [2, 30]
points_per_simplex = 1

[time]
end_s = {end}
dt_s = {dt}
dt_max_s = {dt}
max_steps = 100000

[dynamics]
mode = "dynamic"

[thermal]
mode = "isothermal"

[initial]
velocity_m_s = [0.0, {v0}]

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[probe]]
name = "tip"
point = [0.0, {L}]
"""


def _analysis(tmp_path, text: str, name: str = "case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return prepare(load_case(path))


def _bar(tmp_path, periods: float):
    return _analysis(tmp_path, BAR.format(R=R, L=L, end=periods * PERIOD, dt=DT, v0=V0) + ELASTIC)


def _zero_crossings(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Times (s) where u changes sign, linearly interpolated between samples (t = 0 excluded)."""
    i = np.flatnonzero((u[1:-1] > 0) & (u[2:] <= 0) | (u[1:-1] < 0) & (u[2:] >= 0)) + 1
    return t[i] + (t[i + 1] - t[i]) * u[i] / (u[i] - u[i + 1])


def test_discrete_first_axial_mode_has_the_closed_form_period(tmp_path):
    """The first generalised eigenvalue of the reduced tangent and mass: measured 0.99990 T."""
    a = _bar(tmp_path, 1.0)
    st = a.initial_state()
    terms = a.body.evaluate(st.store, st.z, DT, None)
    t = a.problem._t  # z = T q + g: the reduced (free) dofs
    k = (t.T @ a.body.pattern.matrix(terms.data) @ t).tocsc()
    m = (t.T @ a.problem.mass @ t).tocsc()
    w2 = np.sort(sla.eigsh(k, k=2, M=m, sigma=0.0, return_eigenvectors=False))
    periods = 2 * np.pi / np.sqrt(w2)
    assert periods[0] == pytest.approx(PERIOD, rel=1e-3)
    # the second axial mode of a fixed-free bar has a third of the period (measured 0.33326 T)
    assert periods[1] == pytest.approx(PERIOD / 3, rel=2e-3)
    # the check can fail: the dilatational (laterally confined) wave speed would give a 16 % shorter period
    c_p = math.sqrt(E * (1 - NU) / ((1 + NU) * (1 - 2 * NU) * RHO))
    assert abs(periods[0] / (4 * L / c_p) - 1) > 0.1


@pytest.fixture(scope="module")
def ten_periods(tmp_path_factory):
    """Tip displacement and energies of 10.2 periods at dt = T/50 (510 steps, ~35 s on a shared core)."""
    a = _bar(tmp_path_factory.mktemp("bar"), 10.2)
    t, tip, kinetic, elastic, residual, iters = [], [], [], [], [], []
    for s in a.steps():
        st = s.state["state"]
        u, _ = a.body.split(st.z)
        t.append(s.time_s)
        tip.append(float(a.probe_sf.interpolate(u)[0, 1]))
        eb = a.energy_balance(st)
        kinetic.append(eb["kinetic_J"])
        elastic.append(eb["stored_elastic_J"])
        residual.append(eb["relative_residual"])
        iters.append(s.state["report"].iterations if s.state["report"] else 0)
        assert s.state["cuts"] == 0
    return {k: np.asarray(v) for k, v in (("t", t), ("tip", tip), ("kinetic", kinetic), ("elastic", elastic),
                                          ("residual", residual), ("iterations", iters))}


@pytest.mark.slow
def test_tip_displacement_zero_crossings_give_the_period(ten_periods):
    t, tip = ten_periods["t"], ten_periods["tip"]
    np.testing.assert_allclose(np.diff(t), DT, rtol=1e-9)  # dt_max_s = dt_s: the steps never grow
    # the triangular wave's amplitude v0 L / c (measured 0.952 of it: the sampled peak at dt = T/50 and the
    # truncated harmonics of the corner)
    assert 0.9 < tip.max() / (V0 * L / C_BAR) <= 1.01
    crossings = _zero_crossings(t, tip)
    assert crossings.size == 20  # two per period
    # A triangular wave's zero crossings are sharp: its odd harmonics n have amplitudes 1/n^2 but slopes
    # 1/n, and at dt = T/50 the high ones carry Newmark's phase error (omega_n dt)^2 / 12 (3 % at n = 5)
    # and the node set's dispersion. Single half periods then scatter by up to 3 % (measured 0.969-1.019
    # T/2); the slope of a least-squares line through the 20 crossings averages that out: measured
    # 0.99988 T, against 1.0013 T expected from Newmark's elongation of the first mode alone (the phase
    # noise of the harmonics explains the rest).
    slope = np.polyfit(np.arange(crossings.size), crossings, 1)[0]
    assert 2 * slope == pytest.approx(PERIOD, rel=0.01)
    assert crossings[-1] / 20 == pytest.approx(PERIOD / 2, rel=0.01)


@pytest.mark.slow
def test_kinetic_plus_elastic_energy_is_conserved_over_ten_periods(ten_periods):
    kin, el = ten_periods["kinetic"], ten_periods["elastic"]
    total = kin + el
    e0 = total[0]
    assert e0 == pytest.approx(0.5 * RHO * math.pi * R**2 * L * V0**2, rel=0.05)  # less the fixed end's nodes
    # the energy really moves between the two forms (at t = L/c the bar is at rest and all elastic)
    assert kin.min() < 0.05 * e0 and el.max() > 0.95 * e0
    drift = np.abs(total - e0).max() / e0
    assert drift < 1e-4  # measured 2.6e-7 (the finite-strain nonlinearity at strain 2e-6 and Newton's tol)
    assert ten_periods["residual"].max() < 1e-4  # the first-law residual: measured 2.8e-7


IMPACT_L, IMPACT_R = 0.02, 0.0032
COPPER_C = math.sqrt(117e9 / 8930.0)
IMPACT_PERIOD = 4 * IMPACT_L / COPPER_C  # 22 us: contact (held) for a full period
IMPACT = f"""
[case]
name = "elastic_impact"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = {IMPACT_R}
length_m = {IMPACT_L}
divisions = [3, 20]
points_per_simplex = 1

[basis]
gamma = 1.0

[material]
preset = "copper_taylor_bar"
expansion_1_K = 0.0

[[material.flow_stress]]
model = "linear"
yield_stress_Pa = 1e12
hardening_modulus_Pa = 0.0

[dynamics]
mode = "dynamic"

[thermal]
mode = "isothermal"

[initial]
velocity_m_s = [0.0, -10.0]

[time]
end_s = {1.25 * IMPACT_PERIOD}
dt_s = {IMPACT_PERIOD / 50}
dt_max_s = {IMPACT_PERIOD / 50}

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0
"""


def test_elastic_impact_momentum_change_is_the_wall_impulse(tmp_path):
    a = _analysis(tmp_path, IMPACT)
    lumped = np.asarray(a.problem.mass.sum(axis=1)).ravel()  # sum_b M_ab v_b summed over a: the momentum
    zdofs = a.body.u_dofs[:, 1]
    wall = zdofs[a._fixed_u[:, 1]]
    t, momentum, reaction, residual = [], [], [], []
    for s in a.steps():
        st = s.state["state"]
        t.append(s.time_s)
        momentum.append(float(np.dot(lumped[zdofs], st.v[zdofs])))
        reaction.append(float(st.reaction[wall].sum()) if st.reaction is not None else 0.0)
        residual.append(a.energy_balance(st)["relative_residual"])
    t, momentum, reaction = np.asarray(t), np.asarray(momentum), np.asarray(reaction)
    p0 = momentum[0]
    mass = 8930.0 * math.pi * IMPACT_R**2 * IMPACT_L
    assert p0 == pytest.approx(-10.0 * mass, rel=0.1)  # the held nodes start at rest
    # 1D closed form: the wall reverses the bar's momentum in 2 L / c (+m v0 at t = T/2), with a force rho c v0 A
    # (10.4 kN). Measured: -0.915 p0 at T/2 (the rest is in radial, Poisson-coupled vibration) and a 1.49x
    # peak force (the face is laterally confined at first, c_dilatational / c = 1.27 for nu = 0.35, plus the
    # undamped ringing of the velocity jump on the held nodes)
    assert np.interp(IMPACT_PERIOD / 2, t, momentum) / p0 == pytest.approx(-1.0, abs=0.15)
    assert reaction.max() > 0  # the wall pushes the bar up (+z)
    impulse = np.concatenate([[0.0], np.cumsum(0.5 * (reaction[1:] + reaction[:-1]) * np.diff(t))])
    change = momentum - p0
    # exact in exact arithmetic: Newmark's v_n+1 = v_n + dt (a_n + a_n+1) / 2 and sum_a (M a)_a = wall force
    # (the internal forces sum to zero along z); measured 2.3e-10 of |p0|, the Newton tolerance's share
    np.testing.assert_allclose(change, impulse, atol=1e-7 * abs(p0))
    assert abs(change).max() > 0.5 * abs(p0)  # the bar really bounced (its momentum changed sign)
    # the first-law residual (no work at the wall: du = 0 there): measured 1.18e-4 at 10 m/s and 1.18e-5 at
    # 1 m/s. The trapezoidal rule conserves the energy of a linear body only; its error here is
    # proportional to the strain (v0 / c = 2.8e-3), i.e. to the finite-strain nonlinearity of the response
    assert max(residual) < 3e-4
