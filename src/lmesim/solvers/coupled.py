"""One monolithic thermo-mechanical step: a sum of terms, constraints, Newton.

The step ``n -> n+1`` solves the stationarity of the incremental potential
(formulation notes section 2) in the nodal displacements and temperatures at once. The
potential is a sum of :class:`~lmesim.physics.terms.Term` objects (the body, inertia, dead
loads, boundary heat, contact, ...): each adds its residual and its tangent entries, the
problem sums them into one fixed sparsity pattern (built once, with a map from each term's
entries into it) and hands the reduced matrix to the linear solver. Constraints
``z = T q + g(t)`` (:class:`~lmesim.solvers.constraints.Constraints`) hold prescribed
displacement components and temperatures, and rigid platens (tied groups driven by a force
or a displacement).

Terms with an augmented Lagrangian (contact) update their multipliers after Newton has
converged and the step is solved again from there, the iterations counted in the step's
report. Every term's state lives in :class:`CoupledState` (``terms``): a rejected step
commits nothing, and a checkpoint holds every term's state by construction
(:meth:`CoupledProblem.checkpoint`).

Units: SI; axisymmetric forces and heat flows are those of the whole ring.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.sparse as sp

from lmesim.core.errors import InputError
from lmesim.core.fields import FieldStore
from lmesim.physics.terms import AugmentationFailed, StepContext, Term, TermState
from lmesim.physics.thermomechanics import BodyTerms, CoupledBody
from lmesim.solvers.constraints import Constraints
from lmesim.solvers.linear import LinearSolver
from lmesim.solvers.newton import Evaluation, KeptTangent, NewtonFailure, NewtonReport, NewtonSettings, newton
from lmesim.solvers.reduction import ReducedTangent


@dataclass
class CoupledState:
    """The state at the end of a committed step.

    z : (N,) dofs (u in m, T in K); v, a : (N,) velocity m/s and acceleration m/s^2
    (zero on the T dofs and in quasi-static runs); time_s; store : material points;
    energy : running energy-balance terms (J), see :data:`ENERGY_KEYS`;
    terms : each term's committed state, by term name
    """

    z: np.ndarray
    v: np.ndarray
    a: np.ndarray
    time_s: float
    store: FieldStore
    energy: dict[str, float] = field(default_factory=dict)
    boundary_force: np.ndarray | None = None  # (N,) external + support forces on the u dofs, N
    reaction: np.ndarray | None = None  # (N,) residual on constrained dofs at the end of the step
    last_dt: float = 0.0  # size of the step that produced this state, s (0: the initial state)
    terms: dict[str, TermState] = field(default_factory=dict)


ENERGY_KEYS = ("external_work_J", "heat_in_J", "heat_out_J", "plastic_work_J", "dissipated_J")

#: Augmented-Lagrangian passes (Newton solves) per step before the step counts as failed
MAX_AUGMENTATIONS = 50


class CoupledProblem:
    """The coupled problem of one body; :meth:`step` advances a :class:`CoupledState` by dt.

    Parameters
    ----------
    body : the body's discrete operators (its term, :class:`~lmesim.physics.thermomechanics.BodyTerm`,
        must be among ``terms``)
    constraints : prescribed dofs and tied groups on the coupled dof vector (N,)
    terms : the terms of the potential, names unique
    mass : (N, N) mass matrix (kg) for implicit dynamics (its :class:`~lmesim.physics.terms.Inertia`
        term among ``terms``), None for a quasi-static problem
    newton_settings : tolerances of the Newton solve
    solver : linear solver of the (symmetric indefinite) tangent
    """

    def __init__(self, body: CoupledBody, constraints: Constraints, terms: Sequence[Term],
                 mass: sp.csr_matrix | None = None, newton_settings: NewtonSettings | None = None,
                 solver: LinearSolver | None = None):
        self.body = body
        self.terms = list(terms)
        names = [t.name for t in self.terms]
        if len(set(names)) != len(names):
            raise ValueError(f"term names must be unique, got {names}")
        self.mass = mass
        self.newton_settings = newton_settings or NewtonSettings()
        self.solver = solver
        self.symmetric = all(t.symmetric for t in self.terms)
        self._u_mask = np.zeros(body.size, dtype=bool)  # (N,) the displacement dofs
        self._u_mask[body.u_dofs] = True
        self.kept = KeptTangent()  # the factor of modified Newton iterations: one step's at most (step)
        self._build_pattern()
        self.set_constraints(constraints)

    # -- structure -----------------------------------------------------------------------
    def _build_pattern(self) -> None:
        """One CSR pattern for the sum of the terms, and each term's entry map into it."""
        n = self.body.size
        parts = [(t, t.structure()) for t in self.terms]
        rows = [np.asarray(s[0], dtype=np.int64) for _, s in parts if s is not None]
        cols = [np.asarray(s[1], dtype=np.int64) for _, s in parts if s is not None]
        keys = np.unique(np.concatenate(rows) * n + np.concatenate(cols)) if rows else np.zeros(0, np.int64)
        r, c = keys // n, keys % n
        self.indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(r, minlength=n), out=self.indptr[1:])
        self.indices = c
        self._maps: dict[str, np.ndarray] = {}
        for term, s in parts:
            if s is not None:
                self._maps[term.name] = np.searchsorted(keys, np.asarray(s[0], np.int64) * n
                                                        + np.asarray(s[1], np.int64))
        self._identity = {name: bool(m.size == keys.size and np.array_equal(m, np.arange(keys.size)))
                          for name, m in self._maps.items()}
        # a term whose entries are distinct is added by one indexed addition (no summing of repeats)
        self._distinct = {name: bool(np.unique(m).size == m.size) for name, m in self._maps.items()}

    def set_constraints(self, constraints: Constraints) -> None:
        """Use these constraints from the next step on (a new phase may hold other dofs)."""
        self.constraints = constraints
        self._t = constraints.matrix()
        self._tt = self._t.T.tocsr()
        counts = np.asarray(self._t.sum(axis=0)).ravel()
        self._counts = np.maximum(counts, 1.0)
        is_T = np.zeros(self.body.size, dtype=bool)
        is_T[self.body.T_dofs] = True
        self._q_heat = (self._tt @ is_T.astype(float)) > 0
        self._q_mech = ~self._q_heat
        self._constrained = np.asarray(self._t.sum(axis=1)).ravel() == 0  # fixed dofs
        for grp in constraints.groups:
            self._constrained[grp.dofs] = True
        # every temperature prescribed (isothermal runs): the u-T and T-T blocks drop out of the reduction
        self.body.thermal_blocks = bool(self._q_heat.any())
        # the map from the pattern straight into the solver's arrays, and its symbolic analysis (once)
        self._reduced = ReducedTangent(self.indptr, self.indices, self.body.size, self._t, symmetric=self.symmetric,
                                       definite=False, solver=_solver_choice(self.solver))

    def term(self, name: str) -> Term:
        """The term called ``name``."""
        for t in self.terms:
            if t.name == name:
                return t
        raise KeyError(name)

    @property
    def dynamic(self) -> bool:
        return self.mass is not None

    def full_dof(self, q_index: int) -> int:
        """A dof (of the full vector) that the reduced unknown q_index drives, or -1."""
        rows = self._t.getcol(q_index).tocoo().row
        return int(rows[0]) if rows.size else -1

    def reduce(self, z: np.ndarray) -> np.ndarray:
        """The reduced unknowns q (nq,) of a full dof vector z (N,) (a group's mean for tied dofs)."""
        return (self._tt @ z) / self._counts

    def initial_term_states(self) -> dict[str, TermState]:
        return {t.name: t.initial_state() for t in self.terms}

    def tangent_data(self, z: np.ndarray, ctx: StepContext, preps: list, values: list) -> np.ndarray:
        """The full tangent's values (nnz,) in the fixed pattern, the terms' parts summed at their point."""
        data = np.zeros(self.indices.size)
        for term, prep, value in zip(self.terms, preps, values, strict=True):
            part = term.tangent_data(z, ctx, prep, value)
            if part is None:
                continue
            where = self._maps[term.name]
            if self._identity[term.name]:
                data += part  # the term's structure is the pattern itself
            elif self._distinct[term.name]:
                data[where] += part  # one indexed addition (the body's, when other terms add entries)
            else:
                np.add.at(data, where, part)  # repeated entries summed
        return data

    def assemble(self, z: np.ndarray, ctx: StepContext, preps: list, values: list) -> sp.csr_matrix:
        """The full tangent (N, N) of the terms at their evaluated point, in the fixed pattern."""
        n = self.body.size
        return sp.csr_matrix((self.tangent_data(z, ctx, preps, values), self.indices, self.indptr), shape=(n, n))

    # -- the step ------------------------------------------------------------------------
    def context(self, state: CoupledState, dt: float) -> StepContext:
        terms = state.terms or self.initial_term_states()
        return StepContext(state.time_s, state.time_s + dt, dt, state.z, state.v, state.a, state.store, terms,
                           state.last_dt)

    def step(self, state: CoupledState, dt: float) -> tuple[CoupledState, NewtonReport, BodyTerms]:
        """Advance ``state`` by ``dt`` seconds.

        Nothing is modified unless Newton converges; then the material-point store of
        ``state`` is committed in place and shared by the returned state.

        Raises :class:`~lmesim.solvers.newton.NewtonFailure` when Newton does not converge.
        """
        body = self.body
        ctx = self.context(state, dt)
        t1 = ctx.t1
        preps = [t.begin_step(ctx) for t in self.terms]
        g_masters = self.constraints.master_loads(t1)
        g1 = self.constraints.offset(t1)
        load_scale = max(float(np.abs(g_masters).max(initial=0.0)), body.force_floor)

        def evaluate(q: np.ndarray) -> Evaluation:
            z = self._t @ q + g1
            values = [t.evaluate(z, ctx, p) for t, p in zip(self.terms, preps, strict=True)]
            r = np.zeros(body.size)
            for v in values:
                if v.residual is not None:
                    r += v.residual

            def tangent():
                # the reduced, scaled matrix built straight into the solver's arrays and factorised there
                return self._reduced.factorize(self.tangent_data(z, ctx, preps, values))

            rq = self._tt @ r - g_masters
            fs = max(max(v.force_scale for v in values), load_scale)
            hs = max(max(v.heat_scale for v in values), body.heat_floor)
            return Evaluation(rq, tangent, self._q_mech, self._q_heat, fs, hs, payload=(z, values, r))

        # quasi-static: extrapolate the last step's motion (v = (z_n - z_n-1) / dt; 2 Newton
        # iterations instead of 7-25 on the tension test). Dynamic: start from z_n; the
        # Newmark velocity and acceleration oscillate after an impact and an extrapolation
        # with them costs more iterations and smaller steps (Taylor bar: 25 % more
        # iterations for 30 % less simulated time over 40 steps)
        guess = state.z if self.dynamic else state.z + dt * state.v
        q = self.reduce(guess)
        what = f"step to t = {t1:.6g} s"
        settings = self.newton_settings
        total = kept_total = refused_total = 0
        history: list = []
        # a kept factor serves the iterations of one step (its augmented-Lagrangian passes
        # included): each step starts from a fresh tangent, so a run does not depend on when
        # it was checkpointed and a restart repeats it exactly
        self.kept.drop()
        for _pass in range(MAX_AUGMENTATIONS + 1):
            try:
                q, ev, report = newton(evaluate, q, settings, self.solver, what=what, symmetric=self.symmetric,
                                       kept=self.kept)
            except NewtonFailure as exc:
                exc.report.iterations += total
                exc.report.kept_iterations += kept_total
                exc.report.kept_refused += refused_total
                raise
            total += report.iterations
            kept_total += report.kept_iterations
            refused_total += report.kept_refused
            history += report.history
            z1, values, r = ev.payload
            try:
                done = [t.augment(z1, ctx, p, v) for t, p, v in zip(self.terms, preps, values, strict=True)]
            except AugmentationFailed as exc:
                raise NewtonFailure(replace(report, reason="diverged", iterations=total,
                                            message=f"{what}: {exc}")) from None
            if all(done):
                break
            if total >= settings.max_iterations * 4:
                break
        if not all(done):
            report = replace(report, reason="diverged", iterations=total,
                             message=f"{what}: the augmented Lagrangian did not bring the penetration below its "
                                     f"tolerance in {total} Newton iterations")
            raise NewtonFailure(report)
        report = replace(report, iterations=total, history=history, kept_iterations=kept_total,
                         kept_refused=refused_total)
        return self._commit(state, ctx, preps, z1, values, r), report, self._body_terms(values)

    def _body_terms(self, values: list) -> BodyTerms:
        for term, v in zip(self.terms, values, strict=True):
            if term.name == "body":
                return v.extra["terms"]
        raise KeyError("body")

    def _commit(self, state: CoupledState, ctx: StepContext, preps: list, z1: np.ndarray, values: list,
                r: np.ndarray) -> CoupledState:
        body, dt = self.body, ctx.dt
        u_mask = self._u_mask
        e = dict(state.energy) or dict.fromkeys(ENERGY_KEYS, 0.0)
        new_terms: dict[str, TermState] = {}
        force = np.zeros(body.size)
        q_in = q_out = 0.0
        for term, prep, value in zip(self.terms, preps, values, strict=True):
            new_terms[term.name], increments = term.commit(z1, ctx, prep, value)
            for k, inc in increments.items():
                e[k] = e.get(k, 0.0) + inc
            if value.force is not None:
                force += value.force
            q_in += value.heat_in
            q_out += value.heat_out
        if self.dynamic:
            a1 = np.where(u_mask, 4.0 / dt**2 * (z1 - state.z - dt * state.v) - state.a, 0.0)
            v1 = np.where(u_mask, state.v + 0.5 * dt * (state.a + a1), 0.0)
        else:
            a1 = np.zeros(body.size)
            v1 = np.where(u_mask, (z1 - state.z) / dt, 0.0)
        reaction = np.where(self._constrained, r, 0.0)
        boundary_force = np.where(u_mask, force + reaction, 0.0)
        # the initial state (no step before it) is at rest: only the forces of its terms at t_0 act
        prev_force = state.boundary_force if state.boundary_force is not None else self.initial_force(state)
        du = np.where(u_mask, z1 - state.z, 0.0)
        e["external_work_J"] += 0.5 * float(np.dot(prev_force + boundary_force, du))
        # heat through prescribed temperatures: -T_n r_a on the fixed T dofs (the thermal residual is
        # the heat balance divided by T_n and scaled by -dt)
        T_n = state.z[body.T_dofs]
        fixed_heat = -T_n * reaction[body.T_dofs]
        e["heat_in_J"] += dt * q_in + float(fixed_heat[fixed_heat > 0].sum())
        e["heat_out_J"] += dt * q_out - float(fixed_heat[fixed_heat < 0].sum())
        return CoupledState(z1, v1, a1, ctx.t1, state.store, e, boundary_force, reaction, dt, new_terms)

    def initial_force(self, state: CoupledState) -> np.ndarray:
        """(N,) forces the terms apply to the body's u dofs in ``state`` at its time (the dead loads at t_0)."""
        ctx = self.context(state, 1.0)
        ctx = replace(ctx, t1=state.time_s)
        out = np.zeros(self.body.size)
        for term in self.terms:
            if not term.applies_force:
                continue
            value = term.evaluate(state.z, ctx, term.begin_step(ctx))
            if value.force is not None:
                out += value.force
        return np.where(self._u_mask, out, 0.0)

    @property
    def n_free(self) -> int:
        """Unknowns of the reduced Newton system (the coupled dofs left by the constraints)."""
        return int(self._t.shape[1])

    @property
    def linear_solver_name(self) -> str:
        """The solver that factorises this problem's tangent ("superlu" or "pardiso" for "direct")."""
        return self._reduced.backend

    def initial_acceleration(self, state: CoupledState) -> np.ndarray:
        """``a_0`` (N,) from ``M a_0 = f_ext(0) - f_int(u_0)`` on the free displacement dofs (dynamics)."""
        body = self.body
        if not self.dynamic:
            return np.zeros(body.size)
        terms = body.evaluate(state.store, state.z, 1.0, None, tangent=False)
        rhs = np.zeros(body.size)
        rhs[body.u_dofs] = self.initial_force(state)[body.u_dofs] - terms.residual[body.u_dofs]
        massive = np.abs(self.mass).sum(axis=1).A1 > 0.0  # contact candidates' normal dofs carry none
        idx = np.flatnonzero(self._u_mask & ~self._constrained & massive)
        a = np.zeros(body.size)
        if idx.size and np.abs(rhs[idx]).max() > 0.0:
            m = self.mass[idx][:, idx].tocsc()
            a[idx] = sp.linalg.spsolve(m, rhs[idx])
        return a

    # -- checkpoints ---------------------------------------------------------------------
    def checkpoint(self, state: CoupledState) -> dict[str, Any]:
        """Everything a restart needs from ``state``: dofs, rates, energies, every material-point
        field and every term's state (named ``term.<term>.<key>``), by construction. The factor
        kept for modified Newton iterations is not state: it serves one step only (:meth:`step`)."""
        out: dict[str, Any] = {"z": state.z, "v": state.v, "a": state.a, "time_s": float(state.time_s),
                               "last_dt_s": float(state.last_dt)}
        for name in state.store.names():
            out[f"mp.{name}"] = state.store[name]
        for k, v in state.energy.items():
            out[f"energy.{k}"] = float(v)
        if state.boundary_force is not None:
            out["boundary_force"] = state.boundary_force
            out["reaction"] = state.reaction
        for tname, ts in (state.terms or self.initial_term_states()).items():
            for k, v in ts.items():
                out[f"term.{tname}.{k}"] = v
        return out

    def restore(self, saved: dict[str, Any], template: CoupledState, what: str) -> CoupledState:
        """The state a :meth:`checkpoint` describes, checked against a fresh ``template`` state
        (the same fields and shapes); :class:`InputError` naming ``what`` when they differ."""

        def array(name: str, like: np.ndarray) -> np.ndarray:
            a = saved.get(name)
            if not isinstance(a, np.ndarray) or a.shape != np.shape(like) or not np.all(np.isfinite(a)):
                raise InputError(f"{what}: {name} is missing or not {np.shape(like)} finite values: run without "
                                 "--restart")
            return np.array(a, dtype=float)

        store = FieldStore(template.store.count)
        for name in template.store.names():
            store.add(name, array(f"mp.{name}", template.store[name]))
        terms: dict[str, TermState] = {}
        for tname, ts in self.initial_term_states().items():
            terms[tname] = {k: (array(f"term.{tname}.{k}", v) if isinstance(v, np.ndarray)
                                else float(saved.get(f"term.{tname}.{k}", v))) for k, v in ts.items()}
        energy = {k: float(saved.get(f"energy.{k}", 0.0)) for k in ENERGY_KEYS}
        for k, v in saved.items():
            if k.startswith("energy."):
                energy[k[len("energy."):]] = float(v)
        st = CoupledState(array("z", template.z), array("v", template.v), array("a", template.a),
                          float(saved["time_s"]), store, energy, last_dt=float(saved["last_dt_s"]), terms=terms)
        if "boundary_force" in saved:
            st.boundary_force = array("boundary_force", template.z)
            st.reaction = array("reaction", template.z)
        return st


def _solver_choice(solver: LinearSolver | None) -> LinearSolver | str:
    """"direct" (chosen by size in the reduction) for no solver or the size-chosen direct solver."""
    return "direct" if solver is None or solver.name == "direct" else solver
