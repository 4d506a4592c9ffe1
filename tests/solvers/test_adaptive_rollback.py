"""A rejected step is rolled back: after a cut, the committed state is the one a run started at the cut size gets.

``solvers/adaptive.py`` ``march`` retries a step that Newton could not converge from the
same state with ``dt * cut``; ``CoupledProblem.step`` touches nothing (the material-point
store included) unless Newton converges. Two checks:

* a fake problem (deterministic ``step(state, dt)`` that fails once for a large dt and
  records its calls): the retry gets the very state object of the failed attempt and
  ``dt * cut``, and what march yields is what that call returned;
* a real coupled step (the P265GH pull of ``test_coupled_newton.py`` with
  ``max_iterations = 6`` and a new tangent every iteration, which cannot take the step into
  plasticity whole: two cuts, to 0.25 s): right after
  each failed attempt the material-point store equals its state before the step, bit for
  bit, and the committed state after the cuts (dofs, velocities, energy terms, every
  material-point field) equals, bit for bit, one step of the cut size taken directly from
  the initial state of a freshly prepared copy of the case.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from lmesim.app.runner import prepare
from lmesim.io.case import load_case
from lmesim.solvers.adaptive import StepControl, march
from lmesim.solvers.newton import NewtonFailure, NewtonReport


@dataclass
class _State:
    time_s: float
    x: float


class _FakeProblem:
    """x' = x + dt^2 (not linear in dt, so a cut step is distinguishable); fails once for dt > 0.6."""

    def __init__(self):
        self.calls: list[tuple[_State, float]] = []
        self.failed = False

    def step(self, state: _State, dt: float):
        self.calls.append((state, dt))
        if dt > 0.6 and not self.failed:
            self.failed = True
            raise NewtonFailure(NewtonReport("stalled", 3, message="fake failure"))
        return replace(state, time_s=state.time_s + dt, x=state.x + dt * dt), NewtonReport("converged", 2), None


def test_march_retries_a_failed_step_from_the_same_state_with_the_cut_size():
    problem = _FakeProblem()
    start = _State(0.0, 1.0)
    accepted = next(march(problem, start, 10.0, StepControl(1.0, 0.01, 1.0, growth=1.5, cut=0.5)))
    (s1, dt1), (s2, dt2) = problem.calls
    assert s1 is start and s2 is start  # the retry starts from the state of the failed attempt
    assert (dt1, dt2) == (1.0, 0.5)
    assert start == _State(0.0, 1.0)
    assert accepted.cuts == 1 and accepted.dt == 0.5 and accepted.index == 1
    assert accepted.state == _FakeProblem().step(_State(0.0, 1.0), 0.5)[0]  # a direct step of the cut size
    assert accepted.next_dt == 0.5  # a cut step does not grow the next one


PULL = """
[case]
name = "pull"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.005
length_m = 0.02
divisions = [2, 4]
perturbation = 0.2
points_per_simplex = 1

[material]
preset = "P265GH_table_4_3"

[time]
end_s = 1.0
dt_s = 1.0
dt_min_s = 0.001

[solver]
newton_tol = 1e-10
max_iterations = 6
reuse_tangent = false

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[bc]]
type = "displacement"
region = "z_max"
z_m = {times_s = [0.0, 1.0], values = [0.0, 4e-4]}
"""


def _assert_same_store(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert sorted(a) == sorted(b)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_a_cut_step_commits_what_a_direct_step_of_the_cut_size_gives(tmp_path, monkeypatch):
    path = tmp_path / "pull.toml"
    path.write_text(PULL)
    analysis = prepare(load_case(path))
    steps = analysis.steps()
    state0 = next(steps).state["state"]
    z0, store0 = state0.z.copy(), state0.store.snapshot()

    real_step = analysis.problem.step
    attempts: list[tuple[float, bool]] = []

    def recording_step(state, dt):
        try:
            out = real_step(state, dt)
        except NewtonFailure:
            attempts.append((dt, False))
            assert state is state0
            np.testing.assert_array_equal(state.z, z0)
            _assert_same_store(state.store.snapshot(), store0)  # the rejected attempt left no trace
            raise
        attempts.append((dt, True))
        return out

    monkeypatch.setattr(analysis.problem, "step", recording_step)
    first = next(steps)
    cuts, dt = first.state["cuts"], first.state["dt"]
    assert cuts >= 1 and [ok for _, ok in attempts] == [False] * cuts + [True]
    assert dt == 0.5**cuts
    committed = first.state["state"]

    fresh = prepare(load_case(path))
    start = next(fresh.steps()).state["state"]
    np.testing.assert_array_equal(start.z, z0)  # the premise: preparing is deterministic
    _assert_same_store(start.store.snapshot(), store0)
    direct, report, _ = fresh.problem.step(start, dt)
    assert report.iterations == first.state["report"].iterations
    np.testing.assert_array_equal(committed.z, direct.z)
    np.testing.assert_array_equal(committed.v, direct.v)
    np.testing.assert_array_equal(committed.reaction, direct.reaction)
    assert committed.energy == direct.energy
    assert committed.time_s == direct.time_s
    _assert_same_store(committed.store.snapshot(), direct.store.snapshot())
    assert committed.store["p"].max() > 0.0  # the step is plastic: the store has something to roll back
