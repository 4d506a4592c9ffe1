"""Constant loads and Dirichlet values are computed once per transient run, with the results of
recomputing them at every step (issue 9, item 5)."""

import numpy as np

from lmesim.basis.body import BodyBasis
from lmesim.core.timefunctions import TimeFunction
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes
from lmesim.geometry.regions import boundary_point_mask, node_mask
from lmesim.physics.conditions import BoundaryFlux, Convection, NodalValue
from lmesim.solvers import constraints as constraints_module
from lmesim.solvers import thermal as thermal_module
from lmesim.solvers.stepping import time_grid
from lmesim.solvers.thermal import ThermalProblem


def _problem(bb, hot, flux, air):
    disc = bb.disc
    return ThermalProblem(bb, 7850.0, 500.0, 46.0, [NodalValue(node_mask(disc, "x_min"), hot)],
                          [BoundaryFlux(boundary_point_mask(disc, "y_max"), flux)],
                          [Convection(boundary_point_mask(disc, "x_max"), 25.0, air)], linear_solver="direct")


def _counting(monkeypatch, module, name):
    calls = [0]
    original = getattr(module, name)

    def counted(*args, **kwargs):
        calls[0] += 1
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, counted)
    return calls


def test_constant_conditions_are_computed_once_and_match_per_step_recomputation(monkeypatch):
    disc = Discretization.build(rectangle_nodes([0, 0], [0.3, 0.1], [12, 4]))
    bb = BodyBasis.build(disc, 1.8)
    times = time_grid(600.0, 20.0, 1.0, 1.3)  # graded: several distinct step sizes (systems)
    steps = len(times) - 1
    # the same values as tables constant in time: these are evaluated at every step, as before
    table = lambda v: TimeFunction((0.0, 1e4), (v, v))  # noqa: E731
    per_step = _problem(bb, table(793.15), table(2.0e4), table(293.15))
    offsets = _counting(monkeypatch, constraints_module.Constraints, "offset")
    loads = _counting(monkeypatch, thermal_module, "boundary_load")
    initial = np.full(disc.n_nodes, 293.15)
    reference = [temp for _, temp in per_step.transient(initial, times)]
    assert loads[0] == steps and offsets[0] == steps  # recomputed at every step
    offsets[0] = loads[0] = 0
    constant = _problem(bb, 793.15, 2.0e4, 293.15)
    result = [temp for _, temp in constant.transient(initial, times)]
    assert loads[0] == 1  # the boundary load, once for the whole run
    distinct = len(np.unique(np.round(np.diff(times), 12)))
    assert offsets[0] == distinct < steps  # the Dirichlet lift, once per step-size system
    for a, b in zip(reference, result, strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-13, atol=0.0)


def test_constant_constraints_report_time_independence():
    c = constraints_module.Constraints(4)
    c.fix(np.array([0]), 300.0)
    assert c.time_independent
    c.fix(np.array([1]), lambda t: np.array([t]))
    assert not c.time_independent
