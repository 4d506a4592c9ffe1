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
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import scipy.sparse as sp

from lmesim.core.errors import SolverError
from lmesim.materials.state import ConstitutiveError
from lmesim.solvers.linear import LinearSolver, checked_solve, direct_solver

log = logging.getLogger(__name__)

#: cost of an iteration with a kept factor (residual and solve) relative to a Newton iteration
#: (residual, assembly, factorisation, solve), as the step-size control counts it: about 0.05 s
#: against 0.32-0.37 s at 1e4 coupled unknowns (docs/performance.md, "Modified Newton
#: iterations"); a third, not a sixth, because at the smaller sizes "auto" also serves a
#: residual evaluation weighs more in an iteration
KEPT_ITERATION_COST = 1.0 / 3.0

CONVERGED, DIVERGED, STALLED, CONSTITUTIVE, LINEAR = ("converged", "diverged", "stalled",
                                                     "constitutive failure", "linear solve failed")


@dataclass
class NewtonSettings:
    """tol : relative tolerance on each scaled residual; max_iterations; line_search : backtracking
    on the residual norm (halving, at most ``max_cuts`` times); divergence : residual growth
    factor over the first iterate that counts as divergence.

    reuse_tangent : keep a factorised tangent for later iterations (a modified Newton
        iteration: residual and solve, no assembly and no factorisation): an iteration with the
        kept factor is taken when its full step shrinks the scaled residual norm by at least
        ``reuse_contraction``; otherwise its trial is discarded (a refused try), the factor
        dropped and a Newton iteration taken from the same point, so the converged point is
        judged by the same residual test either way. Only a tangent returned as a
        :class:`TangentFactor` is kept (it needs a :class:`KeptTangent` from the caller).
    reuse_contraction : the largest ratio of successive norms at which a kept step is taken
    reuse_max : iterations one factor serves before a fresh tangent is built
    """

    tol: float = 1e-8
    max_iterations: int = 25
    line_search: bool = True
    max_cuts: int = 6
    divergence: float = 1e8
    reuse_tangent: bool = False
    reuse_contraction: float = 0.25
    reuse_max: int = 12


@dataclass
class KeptTangent:
    """The factorised tangent a modified Newton iteration reuses, carried by the caller across
    Newton solves (the coupled step carries it through its augmented-Lagrangian passes and drops
    it when the next step starts).

    factor : the kept factorisation, or None; uses : iterations it has served;
    fresh, reused : counts of Newton iterations (a tangent built and factorised) and of
    iterations with the kept factor, over the life of this object (for benchmarks and logs)
    """

    factor: TangentFactor | None = None
    uses: int = 0
    fresh: int = 0
    reused: int = 0

    def drop(self) -> None:
        """Forget the factor: the next iteration builds a fresh tangent."""
        self.factor, self.uses = None, 0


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
    (failures); worst : index of the reduced unknown with the largest scaled residual;
    kept_iterations : how many of the iterations solved with a kept factor (modified Newton);
    kept_refused : tries with the kept factor whose step was refused (each a residual
    evaluation and a solve, not an iteration)."""

    reason: str
    iterations: int
    history: list[tuple[float, float]] = field(default_factory=list)
    increments: list[float] = field(default_factory=list)
    message: str = ""
    worst: int = -1
    kept_iterations: int = 0
    kept_refused: int = 0

    @property
    def converged(self) -> bool:
        return self.reason == CONVERGED

    @property
    def effort(self) -> int:
        """The step's work in Newton iterations' worth: an iteration with a kept factor, and a
        refused try with it, each count :data:`KEPT_ITERATION_COST` (what the step-size control
        judges a step by, so that modified Newton iterations count about what they cost; a step
        may still take another path than Newton's, e.g. a first step of 14 iterations instead of 12
        that crosses the control's slow_iterations)."""
        kept = self.kept_iterations + self.kept_refused
        return self.iterations - self.kept_iterations + math.ceil(kept * KEPT_ITERATION_COST)


class NewtonFailure(SolverError):
    """A Newton solve that stopped without converging; ``report`` says why."""

    def __init__(self, report: NewtonReport):
        super().__init__(report.message or report.reason)
        self.report = report


def newton(evaluate: Callable[[np.ndarray], Evaluation], q0: np.ndarray,
           settings: NewtonSettings | None = None, solver: LinearSolver | None = None,
           what: str = "coupled step", symmetric: bool = True,
           kept: KeptTangent | None = None) -> tuple[np.ndarray, Evaluation, NewtonReport]:
    """Solve ``R(q) = 0`` from q0; ``evaluate(q)`` returns an :class:`Evaluation`.

    solver : factorises the tangents returned as scipy matrices (default: the direct solver
        chosen by size, symmetric indefinite when ``symmetric``, unsymmetric otherwise); a
        tangent returned as a :class:`TangentFactor` is solved by itself
    symmetric : the tangents are symmetric (only used for the default solver)
    kept : the factor kept between iterations and solves when ``settings.reuse_tangent``
        (updated in place; dropped when this solve fails)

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
    # whether the last iteration shrank the residual by s.reuse_contraction; a factor handed in
    # (from the previous augmented-Lagrangian pass of the step) is tried once
    contracting = kept is not None and kept.factor is not None
    for it in range(1, s.max_iterations + 1):
        report.iterations = it
        if ev.norm() <= s.tol:
            report.reason = CONVERGED
            return q, ev, report
        if not np.isfinite(ev.norm()) or ev.norm() > s.divergence * max(first, s.tol):
            report.reason = DIVERGED
            report.message = f"{what}: Newton diverged (scaled residual {ev.norm():.3g})"
            report.worst = _worst(ev)
            _drop(kept)
            raise NewtonFailure(report)
        # a kept factor is tried after an iteration that contracted the residual as a kept step
        # must (where Newton itself converges slowly, at the onset of plastic flow, a kept step is
        # refused, a residual and a solve wasted), and in the first half of the iterations only
        if (s.reuse_tangent and kept is not None and kept.factor is not None and contracting
                and it <= s.max_iterations // 2):
            moved = _kept_iteration(evaluate, q, ev, kept, s, what)
            if moved is None:
                report.kept_refused += 1
                log.debug("%s: iteration %d: the kept tangent's step refused, a new tangent", what, it)
            else:
                q, ev, dq = moved
                report.kept_iterations += 1
                report.history.append(ev.norms())
                report.increments.append(float(np.abs(dq).max(initial=0.0)))
                log.debug("%s: iteration %d (kept tangent) residual (N %.3e, T %.3e)", what, it, *ev.norms())
                continue
        try:
            matrix = ev.matrix
            dq = _direction(solver, matrix, -ev.residual, what)
        except SolverError as exc:
            report.reason, report.message = LINEAR, f"{what}: {exc}"
            report.worst = _worst(ev)
            _drop(kept)
            raise NewtonFailure(report) from None
        if kept is not None:
            kept.fresh += 1
            if s.reuse_tangent and not sp.issparse(matrix):
                kept.factor, kept.uses = matrix, 0
        step, trial, failure = _line_search(evaluate, q, dq, ev, s)
        if trial is None:
            report.reason = CONSTITUTIVE
            report.message = f"{what}: {failure}"
            report.worst = _worst(ev)
            _drop(kept)
            raise NewtonFailure(report)
        q = q + step * dq
        contracting = trial.norm() <= s.reuse_contraction * ev.norm()
        ev = trial
        report.history.append(ev.norms())
        report.increments.append(float(step * np.abs(dq).max(initial=0.0)))
        log.debug("%s: iteration %d step %.3g residual (N %.3e, T %.3e)", what, it, step, *ev.norms())
    if ev.norm() <= s.tol:
        report.reason = CONVERGED
        return q, ev, report
    report.reason = STALLED
    report.worst = _worst(ev)
    _drop(kept)
    report.message = (f"{what}: no convergence in {s.max_iterations} Newton iterations (scaled residual "
                      f"{ev.norm():.3g} > {s.tol:g})")
    raise NewtonFailure(report)


def _kept_iteration(evaluate, q: np.ndarray, ev: Evaluation, kept: KeptTangent, s: NewtonSettings, what: str):
    """One modified Newton iteration with the kept factor: (q, evaluation, increment) when its
    full step shrinks the scaled residual norm by ``s.reuse_contraction`` at least, else None
    (the factor is dropped and the caller takes a Newton iteration from the same point: a weak
    kept step, taken, leaves Newton a worse start and its line search cuts, measured on the
    necking test). The factor's ``s.reuse_max``-th use drops it too, after the step."""
    try:
        dq = kept.factor.solve(-ev.residual, what=what)
        trial = evaluate(q + dq)
    except (SolverError, ConstitutiveError):
        kept.drop()
        return None
    n, n0 = trial.norm(), ev.norm()
    if not (np.isfinite(n) and n <= s.reuse_contraction * n0):
        kept.drop()
        return None
    kept.uses += 1
    kept.reused += 1
    if kept.uses >= s.reuse_max:
        kept.drop()
    return q + dq, trial, dq


def _drop(kept: KeptTangent | None) -> None:
    if kept is not None:
        kept.drop()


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
