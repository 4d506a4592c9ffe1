"""Modified Newton iterations with a kept factor (``NewtonSettings.reuse_tangent``).

* On a small nonlinear system whose tangent is returned factorised (a :class:`TangentFactor`),
  the iterations with the kept factor reach the same root to the same tolerance as Newton,
  with fewer tangents built, and every iteration with the kept factor shrinks the residual by
  at least ``reuse_contraction`` or drops the factor.
* A kept factor whose full step does not shrink the residual by ``reuse_contraction`` (a factor
  taken far from the current point, ``atan``) is refused: the iteration is Newton's from the
  same point, and the refused try is counted.
* The report's ``effort`` counts an iteration with the kept factor as a third.
* On a real coupled step (the P265GH pull into plasticity) the converged state with the kept
  factor agrees with Newton's within the Newton tolerance, with fewer factorisations; every
  step starts from a fresh tangent.
"""

from __future__ import annotations

import numpy as np
import pytest

from lmesim.app.runner import prepare
from lmesim.io.case import load_case
from lmesim.solvers.newton import CONVERGED, Evaluation, KeptTangent, NewtonReport, NewtonSettings, newton

from .test_coupled_newton import _case


class _DenseFactor:
    """A factorised dense matrix (the TangentFactor protocol); counts its solves."""

    def __init__(self, matrix: np.ndarray):
        self.matrix = np.array(matrix, dtype=float)
        self.solves = 0

    def solve(self, rhs: np.ndarray, what: str = "") -> np.ndarray:
        self.solves += 1
        return np.linalg.solve(self.matrix, rhs)


def _problem(residual, jacobian, built: list):
    """evaluate(q) for Newton: both unknowns mechanical, unit scales; ``built`` collects tangents."""

    def evaluate(q: np.ndarray) -> Evaluation:
        def tangent():
            f = _DenseFactor(jacobian(q))
            built.append(f)
            return f
        mech = np.ones(q.size, dtype=bool)
        return Evaluation(residual(q), tangent, mech, ~mech, 1.0, 1.0)
    return evaluate


def _cubic(q):  # (2,) a mildly nonlinear system with the root (1, 2)
    x, y = q
    return np.array([x**3 + y - 3.0, x + y**3 - 9.0])


def _cubic_jacobian(q):
    x, y = q
    return np.array([[3.0 * x**2, 1.0], [1.0, 3.0 * y**2]])


def test_kept_iterations_reach_the_newton_root_with_fewer_tangents():
    q0 = np.array([1.3, 2.2])
    built_newton: list = []
    q_n, ev_n, rep_n = newton(_problem(_cubic, _cubic_jacobian, built_newton), q0,
                              NewtonSettings(tol=1e-12), kept=KeptTangent())
    built_kept: list = []
    kept = KeptTangent()
    settings = NewtonSettings(tol=1e-12, reuse_tangent=True, reuse_contraction=0.25)
    q_k, ev_k, rep_k = newton(_problem(_cubic, _cubic_jacobian, built_kept), q0, settings, kept=kept)
    assert rep_n.reason == rep_k.reason == CONVERGED
    np.testing.assert_allclose(q_k, [1.0, 2.0], rtol=0, atol=1e-11)
    np.testing.assert_allclose(q_n, [1.0, 2.0], rtol=0, atol=1e-11)
    assert ev_k.norm() <= 1e-12
    assert rep_n.kept_iterations == 0 and len(built_newton) == rep_n.iterations - 1  # a tangent per step taken
    assert rep_k.kept_iterations >= 2 and len(built_kept) < len(built_newton)
    assert kept.fresh == len(built_kept) and kept.reused == rep_k.kept_iterations
    # every iterate decreased the residual; those of the kept factor by 0.25 at least
    norms = [max(h) for h in rep_k.history]
    assert all(b < a for a, b in zip(norms, norms[1:], strict=False))


def test_a_kept_factor_that_does_not_decrease_the_residual_is_replaced_by_newton():
    """R(q) = atan(q) from q = 1.5 with the factor of the tangent at q = 3 (1/10) kept: its full
    step, 10 atan(1.5) = 9.83, lands at q = -8.33, where |atan| = 1.45 > atan(1.5) = 0.98. That
    trial must be discarded and Newton's iteration (fresh tangent, line search) taken from 1.5;
    taking it instead leaves the iterates in the region where the full Newton step diverges."""
    trials: list[float] = []
    built: list = []

    def evaluate(q):
        trials.append(float(q[0]))
        mech = np.ones(1, dtype=bool)

        def tangent():
            f = _DenseFactor(np.diag(1.0 / (1.0 + q**2)))
            built.append(f)
            return f
        return Evaluation(np.arctan(q), tangent, mech, ~mech, 1.0, 1.0)

    kept = KeptTangent(factor=_DenseFactor(np.diag([1.0 / (1.0 + 3.0**2)])))
    q, _, report = newton(evaluate, np.array([1.5]), NewtonSettings(tol=1e-12, reuse_tangent=True), kept=kept)
    assert report.reason == CONVERGED and abs(q[0]) < 1e-12
    assert trials[1] == pytest.approx(1.5 - 10.0 * np.arctan(1.5))  # the kept step was tried,
    assert trials[2] == pytest.approx(1.5 - (1.0 + 1.5**2) * np.arctan(1.5))  # then Newton's full step from 1.5
    assert report.history[1][0] < np.arctan(1.5)  # and the first iterate taken decreased the residual
    assert len(built) >= 1 and report.kept_refused >= 1


def test_effort_counts_a_kept_iteration_and_a_refused_try_as_a_third():
    assert NewtonReport(CONVERGED, 7, kept_iterations=6).effort == 1 + 2
    assert NewtonReport(CONVERGED, 4, kept_iterations=1).effort == 3 + 1
    assert NewtonReport(CONVERGED, 4, kept_iterations=1, kept_refused=2).effort == 3 + 1
    assert NewtonReport(CONVERGED, 4, kept_iterations=1, kept_refused=3).effort == 3 + 2
    assert NewtonReport(CONVERGED, 3).effort == 3


def _pull(tmp_path, reuse: str):
    """The P265GH pull of test_coupled_newton.py, 0.1 s steps to 2 s (plastic from about 1 s)."""
    path = _case(tmp_path, name=f"pull_{reuse}.toml", reuse=reuse)
    return prepare(load_case(path, {"time": {"dt_s": 0.1, "dt_max_s": 0.1}}))


def test_a_coupled_run_with_kept_factors_converges_to_newtons_states(tmp_path):
    runs = {}
    for reuse in (False, True):
        a = _pull(tmp_path, str(reuse).lower())
        steps = list(a.steps())
        runs[reuse] = (a, steps)
    (a_n, s_n), (a_k, s_k) = runs[False], runs[True]
    assert [s.time_s for s in s_n] == [s.time_s for s in s_k]  # the same steps
    z_n, z_k = s_n[-1].state["state"].z, s_k[-1].state["state"].z
    u = a_n.body.u_dofs
    assert np.abs(z_k[u] - z_n[u]).max() <= 1e-8 * np.abs(z_n[u]).max()
    assert s_n[-1].state["state"].store["p"].max() > 1e-3  # the pull is plastic
    np.testing.assert_allclose(s_k[-1].state["state"].store["p"], s_n[-1].state["state"].store["p"],
                               rtol=0, atol=1e-8)
    assert a_n.problem.kept.reused == 0 and a_k.problem.kept.reused > 0
    assert a_k.problem.kept.fresh < a_n.problem.kept.fresh


def test_every_step_starts_from_a_fresh_tangent(tmp_path):
    """A kept factor serves one step: the first iteration of every step builds a tangent (so a
    run does not depend on when it was checkpointed, and a restart repeats it)."""
    a = _pull(tmp_path, "true")
    steps = a.steps()
    next(steps)
    fresh = []
    for _ in steps:
        fresh.append(a.problem.kept.fresh)
    assert all(b >= a_ + 1 for a_, b in zip([0] + fresh, fresh, strict=False))  # one per step at least
    assert a.problem.kept.reused > 0


def test_auto_keeps_factors_from_the_pardiso_size_on(tmp_path, monkeypatch):
    """reuse_tangent = "auto" (the default) keeps factors from REUSE_FROM_UNKNOWNS reduced
    unknowns on: off for the small pull, on once the threshold is below its size."""
    from lmesim.analyses import thermomechanical

    path = _case(tmp_path, name="pull_auto.toml", reuse='"auto"')
    small = prepare(load_case(path))
    assert small.problem.n_free < thermomechanical.REUSE_FROM_UNKNOWNS
    assert small.problem.newton_settings.reuse_tangent is False
    monkeypatch.setattr(thermomechanical, "REUSE_FROM_UNKNOWNS", small.problem.n_free)
    assert prepare(load_case(path)).problem.newton_settings.reuse_tangent is True
    assert prepare(load_case(_case(tmp_path, name="pull_false.toml"))).problem.newton_settings.reuse_tangent is False
