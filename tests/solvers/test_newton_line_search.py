"""The line search of the coupled Newton solver (solvers/newton.py) on a problem where it matters.

``R(q) = atan(q)`` from ``q0 = 1.5``: the root is 0, but the full Newton step overshoots to
``q = 1.5 - atan(1.5) (1 + 1.5^2) = -1.694``, where ``|R|`` is larger (1.038 > 0.983), and plain
Newton diverges from any ``|q0| > 1.3917`` (the iterates alternate in sign and grow until the
tangent ``1 / (1 + q^2)`` is singular in floating point). With the backtracking line search
(accept the first halving with ``|R(q + s dq)| <= (1 - 1e-4 s) |R(q)|``) the residual
decreases at every iteration and Newton converges. With the acceptance test inverted
(``>`` instead of ``<=``) the increasing full step is taken and the iteration diverges, so
these tests fail on that mutation.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from lmesim.solvers.newton import Evaluation, NewtonFailure, NewtonSettings, newton

Q0 = 1.5


def _tangent(q: np.ndarray) -> sp.csc_matrix:
    with np.errstate(over="ignore"):  # the diverging iterates reach 1e216
        return sp.csc_matrix(np.array([[1.0 / (1.0 + q[0] ** 2)]]))


def _evaluate(q: np.ndarray) -> Evaluation:
    q = np.asarray(q, dtype=float)
    return Evaluation(residual=np.arctan(q), tangent=lambda: _tangent(q),
                      mech=np.array([True]), heat=np.array([False]), force_scale=1.0, heat_scale=1.0)


def test_the_full_step_raises_the_residual():
    """The premise: from q0 the full Newton step lands where |R| is larger."""
    full = Q0 - np.arctan(Q0) * (1.0 + Q0**2)
    assert abs(np.arctan(full)) > abs(np.arctan(Q0))


def test_newton_with_the_line_search_converges_from_where_plain_newton_diverges():
    q, ev, report = newton(_evaluate, np.array([Q0]), NewtonSettings(tol=1e-12, max_iterations=25))
    assert report.converged
    assert abs(q[0]) < 1e-12 and ev.norm() <= 1e-12
    r = np.max(np.asarray(report.history), axis=1)
    assert np.all(np.diff(r) < 0), r  # the residual decreases at every accepted iterate
    # the first iteration backtracked: its increment is a fraction of the full step (3.19)
    full = abs(np.arctan(Q0) * (1.0 + Q0**2))
    assert report.increments[0] <= 0.5 * full + 1e-12


def test_newton_without_the_line_search_diverges():
    with pytest.raises(NewtonFailure) as info:
        newton(_evaluate, np.array([Q0]), NewtonSettings(tol=1e-12, max_iterations=25, line_search=False))
    assert not info.value.report.converged
    # the iterates left the start: the residual grew over the first iterations
    r = np.max(np.asarray(info.value.report.history), axis=1)
    assert r[1] > r[0]
