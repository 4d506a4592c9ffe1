"""Adaptive time stepping for the coupled solver: cut on failure, grow after easy steps.

A step that Newton cannot converge (diverged, stalled, constitutive failure, failed
linear solve) is rejected, never committed: the step is retried from the same state
with ``dt * cut``. A step that converges in at most ``easy_iterations`` lets the next
one grow by ``growth`` (up to ``dt_max``); one that needed more than
``slow_iterations`` shrinks the next by ``cut``; iterations with a kept factor (modified
Newton) count as a third (:attr:`~lmesim.solvers.newton.NewtonReport.effort`). With
``max_temperature_change`` (K), the next step is also scaled by that over the largest nodal
temperature change of the step just taken (within ``cut`` and ``growth``): lagged sources
(friction heat) stay accurate where the temperature races, and the steps grow as a part
cools. Every cut is logged and counted. A step that still fails at ``dt_min`` stops the
run with a message naming the time, the step, the worst residual and where it is. Times in s.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from lmesim.core.errors import SolverError
from lmesim.physics.thermomechanics import BodyTerms
from lmesim.solvers.coupled import CoupledProblem, CoupledState
from lmesim.solvers.newton import NewtonFailure, NewtonReport

log = logging.getLogger(__name__)


@dataclass
class StepControl:
    """Time-step control (s). ``growth`` > 1, 0 < ``cut`` < 1."""

    dt_initial: float
    dt_min: float
    dt_max: float
    growth: float = 1.5
    cut: float = 0.5
    easy_iterations: int = 5
    slow_iterations: int = 12
    max_temperature_change: float | None = None


@dataclass
class Accepted:
    """One committed step: its state, Newton report, body terms, step size, the cuts it took, its index."""

    state: CoupledState
    report: NewtonReport
    terms: BodyTerms
    dt: float
    cuts: int
    index: int
    next_dt: float  # the size the controller picked for the next step, s


class StepFailure(SolverError):
    """The run cannot continue: a step failed at the smallest step size."""

    def __init__(self, message: str, report: NewtonReport | None = None):
        super().__init__(message)
        self.report = report


def march(problem: CoupledProblem, state: CoupledState, end_s: float, control: StepControl,
          locate: Callable[[int], str] | None = None, first_index: int = 1,
          dt: float | None = None, stops=()) -> Iterator[Accepted]:
    """Yield every accepted step from ``state`` to ``end_s``.

    locate : maps the index of the worst reduced unknown to a description ("u_z at node
        12, X = (...) m") for the failure message
    first_index : index of the first step (restarts continue the count)
    dt : the step size to start with (default ``control.dt_initial``; restarts pass the
        size reached)
    stops : times (s) the steps must land on exactly (the knots of time tables): a step that
        would cross one ends there
    """
    dt = control.dt_initial if dt is None else dt
    index = first_index
    tiny = 1e-12 * end_s
    while state.time_s < end_s - tiny:
        target = end_s
        for stop in stops:  # the first knot ahead (not one just reached)
            if state.time_s + tiny < stop < end_s - tiny:
                target = stop
                break
        remaining = target - state.time_s
        step_dt = min(dt, remaining)
        if remaining - step_dt < 1e-3 * step_dt:  # no sliver of a last step
            step_dt = remaining
        cuts = 0
        while True:
            try:
                new_state, report, terms = problem.step(state, step_dt)
                break
            except NewtonFailure as exc:
                where = f" at {locate(exc.report.worst)}" if locate is not None and exc.report.worst >= 0 else ""
                if step_dt <= control.dt_min * (1 + 1e-9):
                    raise StepFailure(
                        f"step {index} from t = {state.time_s:.6g} s failed at the smallest step dt = {step_dt:.3g} s "
                        f"after {cuts} cut(s): {exc.report.message or exc.report.reason}"
                        f" (worst residual{where})", exc.report) from None
                cuts += 1
                new_dt = max(control.dt_min, step_dt * control.cut)
                log.info("step %d at t = %.6g s: %s after %d iteration(s); cutting dt %.3g -> %.3g s", index,
                         state.time_s, exc.report.reason, exc.report.iterations, step_dt, new_dt)
                step_dt = new_dt
        base = step_dt if cuts else dt  # a last step shortened to reach end_s keeps the controller's size
        if cuts == 0 and report.effort <= control.easy_iterations:
            dt = min(control.dt_max, base * control.growth)
        elif report.effort > control.slow_iterations:
            dt = max(control.dt_min, base * control.cut)
        else:
            dt = base
        if control.max_temperature_change is not None:
            T_dofs = problem.body.T_dofs
            change = float(abs(new_state.z[T_dofs] - state.z[T_dofs]).max(initial=0.0))
            if change > 0.0:
                factor = min(control.growth, max(control.cut, control.max_temperature_change / change))
                dt = max(control.dt_min, min(dt, base * factor, control.dt_max))
        yield Accepted(new_state, report, terms, step_dt, cuts, index, dt)
        state = new_state
        index += 1
