"""Conduction: the plate of section 4.4 against the exact Fourier series."""

import numpy as np
import pytest

from lmesim.basis.body import BodyBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes
from lmesim.geometry.regions import boundary_point_mask, node_mask
from lmesim.physics.analytic import slab_step_temperature
from lmesim.physics.conditions import BoundaryFlux, Convection, NodalValue
from lmesim.solvers.stepping import time_grid
from lmesim.solvers.thermal import ThermalProblem

LENGTH, DEPTH = 0.30, 0.10
RHO, CAP, COND = 7850.0, 500.0, 46.0
ALPHA = COND / (RHO * CAP)
T0, T1 = 293.15, 793.15


def _plate(nx, ny, perturbation=0.0, gamma=1.8):
    disc = Discretization.build(rectangle_nodes([0, 0], [LENGTH, DEPTH], [nx, ny], perturbation, 5))
    bb = BodyBasis.build(disc, gamma)
    return ThermalProblem(bb, RHO, CAP, COND, [NodalValue(node_mask(disc, "x_min"), T1)])


def test_probes_within_one_percent_of_the_rise_at_all_times():
    problem = _plate(30, 10)
    xs = np.array([0.05, 0.10, 0.20])
    probes = problem.bb.probe_shape_functions(np.column_stack([xs, np.full(3, 0.05)]))
    worst = 0.0
    initial = np.full(problem.bb.disc.n_nodes, T0)
    for t, temp in problem.transient(initial, time_grid(7200.0, 10.0, 0.2, 1.1)):
        exact = slab_step_temperature(xs, t, LENGTH, ALPHA, T0, T1)
        worst = max(worst, np.abs(probes.interpolate(temp) - exact).max())
    assert worst < 0.01 * (T1 - T0)


def _l2_error_at(problem, t_end, dt):
    """L2 error (K) at t_end with Richardson-extrapolated backward Euler (removes O(dt))."""
    finals = []
    for step in (2 * dt, dt):
        initial = np.full(problem.bb.disc.n_nodes, T0)
        *_, (_, final) = problem.transient(initial, np.arange(0.0, t_end + 1e-9, step))
        finals.append(final)
    coarse, fine = finals
    extrapolated = 2 * fine - coarse
    mp = problem.bb.disc.points
    exact = slab_step_temperature(mp.x[:, 0], t_end, LENGTH, ALPHA, T0, T1)
    diff = problem.bb.sf.interpolate(extrapolated) - exact
    return np.sqrt(np.sum(mp.weight * diff**2) / mp.weight.sum())


def test_spatial_convergence_rate_is_two():
    sizes = [6, 12, 24]
    errors = [_l2_error_at(_plate(n, max(2, n // 3)), 1800.0, 2.0) for n in sizes]
    rate = np.polyfit(np.log(LENGTH / np.array(sizes)), np.log(errors), 1)[0]
    assert 1.8 < rate < 2.3, (errors, rate)


def test_steady_flux_and_convection_balance():
    # Flux q into x = 0, convection to T_air on x = L: steady T is linear in x.
    disc = Discretization.build(rectangle_nodes([0, 0], [LENGTH, DEPTH], [12, 4], 0.25, 1))
    bb = BodyBasis.build(disc, 1.8)
    q, h, t_air = 5000.0, 25.0, 300.0
    problem = ThermalProblem(
        bb, RHO, CAP, COND,
        fluxes=[BoundaryFlux(boundary_point_mask(disc, "x_min"), q)],
        convections=[Convection(boundary_point_mask(disc, "x_max"), h, t_air)],
    )
    temp = problem.steady()
    x = disc.points.x[:, 0]
    exact = t_air + q / h + q * (LENGTH - x) / COND
    assert np.abs(bb.sf.interpolate(temp) - exact).max() < 1e-8 * exact.max()


@pytest.mark.parametrize("gamma", [0.8, 1.8, 4.0])
def test_steady_linear_field_is_exact_on_irregular_nodes(gamma):
    disc = Discretization.build(rectangle_nodes([0, 0], [1.0, 1.0], [6, 6], 0.3, 9))
    bb = BodyBasis.build(disc, gamma)
    problem = ThermalProblem(bb, 1.0, 1.0, 3.0, [
        NodalValue(node_mask(disc, "x_min"), 400.0), NodalValue(node_mask(disc, "x_max"), 300.0)])
    temp = problem.steady()
    exact = 400.0 - 100.0 * disc.points.x[:, 0]
    assert np.abs(bb.sf.interpolate(temp) - exact).max() < 1e-9


def test_lumped_capacity_removes_the_undershoot_and_stays_within_one_percent():
    results = {}
    for lumped in (False, True):
        problem = _plate(30, 10)
        problem = ThermalProblem(problem.bb, RHO, CAP, COND, problem.temperatures, lumped_capacity=lumped)
        xs = np.array([0.05, 0.10, 0.20])
        probes = problem.bb.probe_shape_functions(np.column_stack([xs, np.full(3, 0.05)]))
        times = time_grid(1800.0, 10.0, 0.2, 1.1)
        initial = np.full(problem.bb.disc.n_nodes, T0)
        initial[problem.fixed] = T1
        t_min, worst = np.inf, 0.0
        for t, temp in problem.transient(initial, times):
            t_min = min(t_min, problem.bb.sf.interpolate(temp).min())
            exact = slab_step_temperature(xs, t, LENGTH, ALPHA, T0, T1)
            worst = max(worst, np.abs(probes.interpolate(temp) - exact).max())
        results[lumped] = (t_min, worst)
    assert results[False][0] < T0 - 1.0  # the consistent matrix undershoots
    assert results[True][0] > T0 - 1e-9  # the lumped one does not
    assert results[True][1] < 0.01 * (T1 - T0)
    # row-sum lumping keeps the total heat capacity; LME functions are positive, so every
    # lumped capacity is positive
    p_cons = _plate(30, 10)
    p_lump = ThermalProblem(p_cons.bb, RHO, CAP, COND, p_cons.temperatures, lumped_capacity=True)
    np.testing.assert_allclose(p_lump.m.sum(), p_cons.m.sum(), rtol=1e-12)
    assert p_lump.m.nnz == p_cons.bb.disc.n_nodes and p_lump.m.diagonal().min() > 0


def test_step_numbers_in_messages_continue_after_a_restart():
    """A restart steps a slice of the grid; a failure there names the step of the whole run."""
    problem = _plate(6, 2)
    temps = problem.transient(np.full(problem.bb.disc.n_nodes, 293.15), np.array([100.0, 110.0, 120.0]),
                              first_step=11)
    next(temps)
    assert problem.transient_system(10.0).what == "transient conduction, step 11 (t = 110 s)"
    next(temps)
    assert problem.transient_system(10.0).what == "transient conduction, step 12 (t = 120 s)"
