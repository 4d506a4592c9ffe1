"""Newton's method for the coupled step, with a line search on the scaled residual norm.

The coupled potential is a saddle (minimum in the displacements, maximum in the
temperatures, formulation notes section 2), so the line search backtracks on the norm
of the residual, never on the potential. Convergence is judged on the mechanical
residual (N) and the thermal one (J/K) separately, each relative to its own scale (the
largest per-point contribution), so that neither dominates; the increments are
reported too. Every stop has a reason (:class:`NewtonReport`).

The tangent callable of an :class:`Evaluation` returns either the reduced tangent as a scipy
matrix (scaled, factorised and solved here by :func:`_scaled_solve`: small problems, tests)
or an already factorised :class:`TangentFactor`, such as the
:class:`~lmesim.solvers.reduction.ReducedFactor` of a
:class:`~lmesim.solvers.reduction.ReducedTangent` (the fast path of the coupled solver: fixed
pattern, symbolic analysis kept), whose ``solve`` Newton calls directly.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import scipy.sparse as sp

from lmesim.core.errors import SolverError
from lmesim.materials.state import ConstitutiveError
from lmesim.solvers.linear import LinearSolver, checked_solve, direct_solver

log = logging.getLogger(__name__)

CONVERGED, DIVERGED, STALLED, CONSTITUTIVE, LINEAR = ("converged", "diverged", "stalled",
                                                     "constitutive failure", "linear solve failed")


@dataclass
class NewtonSettings:
    """tol : relative tolerance on each scaled residual; max_iterations; line_search : backtracking
    on the residual norm (halving, at most ``max_cuts`` times); divergence : residual growth
    factor over the first iterate that counts as divergence."""

    tol: float = 1e-8
    max_iterations: int = 25
    line_search: bool = True
    max_cuts: int = 6
    divergence: float = 1e8


class TangentFactor(Protocol):
    """A factorised reduced tangent: ``solve(rhs, what)`` returns ``x`` with ``K x = rhs`` (nq,),
    unscaled in and out, and checks its own residual, raising
    :class:`~lmesim.core.errors.SolverError` (naming ``what``) when it fails."""

    def solve(self, rhs: np.ndarray, what: str = ...) -> np.ndarray:
        ...


@dataclass
class Evaluation:
    """What the problem returns at a trial point q.

    residual : (nq,) reduced residual; tangent : a callable building the (nq, nq) reduced
    tangent (a scipy matrix) or its factorisation (a :class:`TangentFactor`), called at most
    once (:attr:`matrix`) and only for accepted iterates, so that rejected line-search trials
    cost a residual only; mech, heat : (nq,) boolean masks of
    the mechanical and thermal unknowns;
    force_scale, heat_scale : the scales of the two residuals (N, J/K); payload : anything
    the caller wants back for the converged point
    """

    residual: np.ndarray
    tangent: Callable[[], sp.spmatrix | TangentFactor]
    mech: np.ndarray
    heat: np.ndarray
    force_scale: float
    heat_scale: float
    payload: object = None
    _matrix: sp.spmatrix | TangentFactor | None = None

    @property
    def matrix(self) -> sp.spmatrix | TangentFactor:
        """The reduced tangent (nq, nq) or its factorisation, built on first use."""
        if self._matrix is None:
            self._matrix = self.tangent()
        return self._matrix

    def norms(self) -> tuple[float, float]:
        """Scaled infinity norms (mechanical, thermal)."""
        r = self.residual
        rm = float(np.abs(r[self.mech]).max(initial=0.0)) / self.force_scale
        rt = float(np.abs(r[self.heat]).max(initial=0.0)) / self.heat_scale
        return rm, rt

    def norm(self) -> float:
        return max(self.norms())


@dataclass
class NewtonReport:
    """reason : one of converged, diverged, stalled, constitutive failure, linear solve failed;
    iterations; history : [(mechanical, thermal)] scaled residual norms per iterate;
    increments : largest entry of each accepted Newton increment; message : why it stopped
    (failures); worst : index of the reduced unknown with the largest scaled residual."""

    reason: str
    iterations: int
    history: list[tuple[float, float]] = field(default_factory=list)
    increments: list[float] = field(default_factory=list)
    message: str = ""
    worst: int = -1

    @property
    def converged(self) -> bool:
        return self.reason == CONVERGED


class NewtonFailure(SolverError):
    """A Newton solve that stopped without converging; ``report`` says why."""

    def __init__(self, report: NewtonReport):
        super().__init__(report.message or report.reason)
        self.report = report


def newton(evaluate: Callable[[np.ndarray], Evaluation], q0: np.ndarray,
           settings: NewtonSettings | None = None, solver: LinearSolver | None = None,
           what: str = "coupled step", symmetric: bool = True) -> tuple[np.ndarray, Evaluation, NewtonReport]:
    """Solve ``R(q) = 0`` from q0; ``evaluate(q)`` returns an :class:`Evaluation`.

    solver : factorises the tangents returned as scipy matrices (default: the direct solver
        chosen by size, symmetric indefinite when ``symmetric``, unsymmetric otherwise); a
        tangent returned as a :class:`TangentFactor` is solved by itself
    symmetric : the tangents are symmetric (only used for the default solver)

    Returns (q, evaluation at q, report). Raises :class:`NewtonFailure` with the report
    when it does not converge (diverged, stalled, constitutive failure or a failed solve).
    """
    s = settings or NewtonSettings()
    solver = solver or direct_solver(None, symmetric=symmetric, definite=False)
    report = NewtonReport(STALLED, 0)
    q = np.array(q0, dtype=float)
    try:
        ev = evaluate(q)
    except ConstitutiveError as exc:
        report.reason, report.message = CONSTITUTIVE, f"{what}: at the initial guess: {exc}"
        raise NewtonFailure(report) from None
    first = ev.norm()
    report.history.append(ev.norms())
    for it in range(1, s.max_iterations + 1):
        report.iterations = it
        if ev.norm() <= s.tol:
            report.reason = CONVERGED
            return q, ev, report
        if not np.isfinite(ev.norm()) or ev.norm() > s.divergence * max(first, s.tol):
            report.reason = DIVERGED
            report.message = f"{what}: Newton diverged (scaled residual {ev.norm():.3g})"
            report.worst = _worst(ev)
            raise NewtonFailure(report)
        try:
            dq = _direction(solver, ev.matrix, -ev.residual, what)
        except SolverError as exc:
            report.reason, report.message = LINEAR, f"{what}: {exc}"
            report.worst = _worst(ev)
            raise NewtonFailure(report) from None
        step, trial, failure = _line_search(evaluate, q, dq, ev, s)
        if trial is None:
            report.reason = CONSTITUTIVE
            report.message = f"{what}: {failure}"
            report.worst = _worst(ev)
            raise NewtonFailure(report)
        q = q + step * dq
        ev = trial
        report.history.append(ev.norms())
        report.increments.append(float(step * np.abs(dq).max(initial=0.0)))
        log.debug("%s: iteration %d step %.3g residual (N %.3e, T %.3e)", what, it, step, *ev.norms())
    if ev.norm() <= s.tol:
        report.reason = CONVERGED
        return q, ev, report
    report.reason = STALLED
    report.worst = _worst(ev)
    report.message = (f"{what}: no convergence in {s.max_iterations} Newton iterations (scaled residual "
                      f"{ev.norm():.3g} > {s.tol:g})")
    raise NewtonFailure(report)


def _direction(solver: LinearSolver, tangent: sp.spmatrix | TangentFactor, rhs: np.ndarray,
               what: str) -> np.ndarray:
    """The Newton increment: a factorised tangent solves itself, a matrix goes through :func:`_scaled_solve`."""
    if sp.issparse(tangent):
        return _scaled_solve(solver, tangent, rhs, what)
    return tangent.solve(rhs, what=what)


def _scaled_solve(solver: LinearSolver, matrix: sp.spmatrix, rhs: np.ndarray, what: str) -> np.ndarray:
    """Solve with the symmetric diagonal scaling ``S K S``, ``S = |diag K|^-1/2``.

    The u-u entries (N/m, ~E h) and the T-T ones (J/K^2, ~rho c V / T) differ by ten orders of
    magnitude: unscaled, SuperLU's threshold pivoting refuses the small thermal diagonal and
    fills in (235 s to factorise 1e4 coupled unknowns); scaled, every diagonal entry is +-1.
    ``S K S y = S b`` with ``x = S y`` is exact for an unsymmetric ``K`` too: the scaling
    changes the pivoting, not the solution (the solver's own symmetry flag decides whether
    only a triangle is read).
    """
    d = np.abs(matrix.diagonal())
    scale = 1.0 / np.sqrt(np.where(d > 0.0, d, 1.0))
    S = sp.diags(scale)
    scaled = (S @ matrix @ S).tocsc()
    return scale * checked_solve(solver.factorize(scaled), scaled, scale * rhs, what, tol=1e-6)


def _line_search(evaluate, q, dq, ev0: Evaluation, s: NewtonSettings):
    """Backtrack on the scaled residual norm; returns (step, evaluation, failure message)."""
    step = 1.0
    best: tuple[float, Evaluation] | None = None
    failure = ""
    for _cut in range(s.max_cuts + 1):
        try:
            trial = evaluate(q + step * dq)
        except ConstitutiveError as exc:
            failure = str(exc)
            step *= 0.5
            continue
        n = trial.norm()
        if not s.line_search or (np.isfinite(n) and n <= (1.0 - 1e-4 * step) * ev0.norm()):
            return step, trial, ""
        if np.isfinite(n) and (best is None or n < best[1].norm()):
            best = (step, trial)
        step *= 0.5
    if best is not None:  # no decrease: take the best trial and let the iteration count decide
        return best[0], best[1], ""
    return 0.0, None, failure or "no admissible step along the Newton direction"


def _worst(ev: Evaluation) -> int:
    """Index of the reduced unknown with the largest scaled residual."""
    r = np.abs(ev.residual) / np.where(ev.mech, ev.force_scale, ev.heat_scale)
    return int(np.argmax(r)) if r.size else -1
