"""One monolithic thermo-mechanical step: body, boundary terms, inertia, constraints, Newton.

The step ``n -> n+1`` solves the stationarity of the incremental potential
(formulation notes section 2) in the nodal displacements and temperatures at once:

* body: :class:`~lmesim.physics.thermomechanics.CoupledBody` (internal forces, thermal
  residual, exact symmetric tangent);
* dead loads: tractions and pressures on the reference boundary and body forces,
  ``- f_ext . u`` in the potential;
* heat through the boundary: an imposed flux ``q`` (W/m^2, into the body) adds
  ``+ dt q (T - T_n) / T_n`` per area, convection ``- dt h (T - T_air)^2 / (2 T_n)``,
  so that the thermal residual is the heat equation divided by ``T_n`` (J/K);
* inertia (implicit dynamics): Newmark's average-acceleration (trapezoidal) rule,
  ``a = 4 (u - u_n - dt v_n) / dt^2 - a_n``, the term ``M a`` in the mechanical residual
  and ``4 M / dt^2`` in the tangent; it conserves the energy of a linear elastic body
  exactly and keeps the tangent symmetric;
* constraints ``z = T q + g(t)`` (:class:`~lmesim.solvers.constraints.Constraints`):
  prescribed displacement components and temperatures, and rigid platens (tied groups
  driven by a force or a displacement).

Units: SI; axisymmetric forces and heat flows are those of the whole ring.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from lmesim.core.fields import FieldStore
from lmesim.core.timefunctions import evaluate as evaluate_value
from lmesim.physics.conditions import BoundaryFlux, Convection
from lmesim.physics.thermomechanics import BodyTerms, CoupledBody
from lmesim.solvers.constraints import Constraints
from lmesim.solvers.linear import LinearSolver, direct_solver
from lmesim.solvers.newton import Evaluation, NewtonReport, NewtonSettings, newton


@dataclass
class CoupledState:
    """The state at the end of a committed step.

    z : (N,) dofs (u in m, T in K); v, a : (N,) velocity m/s and acceleration m/s^2
    (zero on the T dofs and in quasi-static runs); time_s; store : material points;
    energy : running energy-balance terms (J), see :meth:`CoupledProblem.energy_terms`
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


ENERGY_KEYS = ("external_work_J", "heat_in_J", "heat_out_J", "plastic_work_J", "dissipated_J")


@dataclass
class CoupledProblem:
    """The coupled problem of one body; :meth:`step` advances a :class:`CoupledState` by dt.

    Parameters
    ----------
    body : the body's discrete operators
    constraints : prescribed dofs and tied groups on the coupled dof vector (N,)
    dead_load : t -> (N,) nodal dead forces (tractions, pressures, body forces) on the u dofs, N
    fluxes : imposed boundary heat fluxes (W/m^2 into the body)
    convection : convective boundary conditions
    mass : (N, N) mass matrix (kg) for implicit dynamics, None for a quasi-static problem
    newton_settings : tolerances of the Newton solve
    solver : linear solver of the (symmetric indefinite) tangent
    """

    body: CoupledBody
    constraints: Constraints
    dead_load: Callable[[float], np.ndarray]
    fluxes: Sequence[BoundaryFlux] = ()
    convection: Sequence[Convection] = ()
    mass: sp.csr_matrix | None = None
    newton_settings: NewtonSettings = field(default_factory=NewtonSettings)
    solver: LinearSolver | None = None

    def __post_init__(self):
        self._t = self.constraints.matrix()
        self._tt = self._t.T.tocsr()
        counts = np.asarray(self._t.sum(axis=0)).ravel()
        self._counts = np.maximum(counts, 1.0)
        is_T = np.zeros(self.body.size, dtype=bool)
        is_T[self.body.T_dofs] = True
        self._q_heat = (self._tt @ is_T.astype(float)) > 0
        self._q_mech = ~self._q_heat
        self._constrained = np.asarray(self._t.sum(axis=1)).ravel() == 0  # fixed dofs
        for grp in self.constraints.groups:
            self._constrained[grp.dofs] = True
        bnd = self.body.bb.boundary
        self._nb = bnd.matrix()  # (g, n) boundary values
        self._qw = self.body.bb.disc.boundary.qweight
        self._qx = self.body.bb.disc.boundary.qx
        self._h = np.zeros(self._qw.size)
        for c in self.convection:
            self._h[c.points] += c.coefficient
        self._u_mask = np.zeros(self.body.size, dtype=bool)  # (N,) the displacement dofs
        self._u_mask[self.body.u_dofs] = True
        # every temperature prescribed (isothermal runs): the u-T and T-T blocks drop out of the reduction
        self.body.thermal_blocks = bool(self._q_heat.any())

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

    # -- boundary heat -------------------------------------------------------------------
    def _boundary_setup(self, z_n: np.ndarray, t: float, dt: float) -> dict:
        """What the boundary heat terms of a step need, computed once per step (not per iterate)."""
        if not self.fluxes and not self.convection:
            return {"active": False, "matrix": None}
        nb, w = self._nb, self._qw
        _, T_n = self.body.split(z_n)
        Tnq = nb @ T_n
        q_in = np.zeros(w.size)
        for f in self.fluxes:
            q_in[f.points] += evaluate_value(f.value, self._qx[f.points], t)
        air = np.zeros(w.size)
        for c in self.convection:
            air[c.points] = evaluate_value(c.air_temperature, self._qx[c.points], t)
        matrix = None
        if self.convection:
            matrix = _embed(-dt * (nb.T @ sp.diags(w * self._h / Tnq) @ nb), self.body)  # negative: max in T
        return {"active": True, "matrix": matrix, "q_in": q_in, "air": air, "scale": dt * w / Tnq}

    def _boundary_heat(self, z: np.ndarray, setup: dict) -> tuple[np.ndarray, float, float]:
        """Thermal residual of the boundary terms (n,), J/K, and the heat flows in and out (W)."""
        if not setup["active"]:
            return np.zeros(self.body.n_nodes), 0.0, 0.0
        _, T = self.body.split(z)
        nb = self._nb
        flux = setup["q_in"] - self._h * (nb @ T - setup["air"])  # W/m^2 into the body
        r = nb.T @ (setup["scale"] * flux)  # + dt q / T_n per area: the heat equation divided by T_n
        flow = self._qw * flux
        return r, float(flow[flow > 0].sum()), float(-flow[flow < 0].sum())

    # -- the step ------------------------------------------------------------------------
    def step(self, state: CoupledState, dt: float) -> tuple[CoupledState, NewtonReport, BodyTerms]:
        """Advance ``state`` by ``dt`` seconds.

        Nothing is modified unless Newton converges; then the material-point store of
        ``state`` is committed in place and shared by the returned state.

        Raises :class:`~lmesim.solvers.newton.NewtonFailure` when Newton does not converge.
        """
        body = self.body
        t1 = state.time_s + dt
        z_n = state.z
        heat = body.conduction_entropy_heat(state.store, z_n, dt)
        if body.update.explicit_heating:
            # lagged explicit Taylor-Quinney heat, J/m^3: the heat the previous step released, whole
            # (not its rate times this dt), so that no heat is created or lost when dt changes
            heat = state.store["heat_rate"] * state.last_dt + (0.0 if heat is None else heat)
        f_ext = self.dead_load(t1)
        g_masters = self.constraints.master_loads(t1)
        u_mask = self._u_mask
        # constant within the step: computed once, not at every Newton iterate and line-search trial
        f_ext_u = np.where(u_mask, f_ext, 0.0)
        g1 = self.constraints.offset(t1)
        load_scale = max(float(np.abs(f_ext).max(initial=0.0)), float(np.abs(g_masters).max(initial=0.0)),
                         body.force_floor)
        c_mass = 4.0 / dt**2
        inert_base = None
        if self.dynamic:
            inert_base = z_n + dt * state.v + 0.25 * dt**2 * state.a  # u-part of the Newmark predictor

        r_fixed = self._boundary_setup(z_n, t1, dt)

        def evaluate(q: np.ndarray) -> Evaluation:
            z = self._t @ q + g1
            terms = body.evaluate(state.store, z, dt, heat, tangent=False)
            r = terms.residual - f_ext_u
            r_b, q_in, q_out = self._boundary_heat(z, r_fixed)
            r[body.T_dofs] += r_b
            inertia = np.zeros(0)
            if self.dynamic:
                inertia = self.mass @ (c_mass * np.where(u_mask, z - inert_base, 0.0))
                r += inertia

            def tangent() -> sp.csr_matrix:
                k = body.pattern.matrix(body.tangent_data(terms))
                if r_fixed["matrix"] is not None:
                    k = k + r_fixed["matrix"]
                if self.dynamic:
                    k = k + c_mass * self.mass
                return (self._tt @ k @ self._t).tocsc()

            rq = self._tt @ r - g_masters
            fs = max(terms.force_scale, load_scale, float(np.abs(inertia).max(initial=0.0)))
            hs = max(terms.heat_scale, body.heat_floor)
            return Evaluation(rq, tangent, self._q_mech, self._q_heat, fs, hs, payload=(z, terms, r, (q_in, q_out)))

        # quasi-static: extrapolate the last step's motion (v = (z_n - z_n-1) / dt; 2 Newton
        # iterations instead of 7-25 on the tension test). Dynamic: start from z_n; the
        # Newmark velocity and acceleration oscillate after an impact and an extrapolation
        # with them costs more iterations and smaller steps (Taylor bar: 25 % more
        # iterations for 30 % less simulated time over 40 steps)
        guess = z_n if self.dynamic else z_n + dt * state.v
        q0 = self.reduce(guess)
        q, ev, report = newton(evaluate, q0, self.newton_settings, self.solver, what=f"step to t = {t1:.6g} s")
        z1, terms, r, (q_in, q_out) = ev.payload
        return self._commit(state, dt, z1, terms, r, f_ext, q_in, q_out), report, terms

    def _commit(self, state: CoupledState, dt: float, z1: np.ndarray, terms: BodyTerms, r: np.ndarray,
                f_ext: np.ndarray, q_in: float, q_out: float) -> CoupledState:
        body = self.body
        store = state.store  # committed in place: a rejected step never reaches here
        res = terms.update
        body.update.commit(store, terms.F, terms.T, res)
        u_mask = self._u_mask
        if self.dynamic:
            a1 = np.where(u_mask, 4.0 / dt**2 * (z1 - state.z - dt * state.v) - state.a, 0.0)
            v1 = np.where(u_mask, state.v + 0.5 * dt * (state.a + a1), 0.0)
        else:
            a1 = np.zeros(body.size)
            v1 = np.where(u_mask, (z1 - state.z) / dt, 0.0)
        reaction = np.where(self._constrained, r, 0.0)
        boundary_force = np.where(u_mask, f_ext + reaction, 0.0)
        # the initial state (no step before it) is at rest and unstressed: only its dead loads act
        prev_force = (state.boundary_force if state.boundary_force is not None
                      else np.where(u_mask, self.dead_load(state.time_s), 0.0))
        du = np.where(u_mask, z1 - state.z, 0.0)
        e = dict(state.energy) or dict.fromkeys(ENERGY_KEYS, 0.0)
        e["external_work_J"] += 0.5 * float(np.dot(prev_force + boundary_force, du))
        # heat through prescribed temperatures: -T_n r_a on the fixed T dofs (the thermal residual is
        # the heat balance divided by T_n and scaled by -dt)
        T_n = state.z[body.T_dofs]
        fixed_heat = -T_n * reaction[body.T_dofs]
        e["heat_in_J"] += dt * q_in + float(fixed_heat[fixed_heat > 0].sum())
        e["heat_out_J"] += dt * q_out - float(fixed_heat[fixed_heat < 0].sum())
        w = body.weight
        e["plastic_work_J"] += float(np.dot(w, res.plastic_work))
        e["dissipated_J"] += float(np.dot(w, res.heat_source))
        return CoupledState(z1, v1, a1, state.time_s + dt, store, e, boundary_force, reaction, dt)

    @property
    def n_free(self) -> int:
        """Unknowns of the reduced Newton system (the coupled dofs left by the constraints)."""
        return int(self._t.shape[1])

    @property
    def linear_solver_name(self) -> str:
        """The solver that factorises this problem's tangent ("superlu" or "pardiso" for "direct")."""
        solver = self.solver or direct_solver(None, symmetric=True, definite=False)
        if solver.name == "direct":
            return direct_solver(self.n_free, symmetric=True, definite=False).name
        return solver.name

    def initial_acceleration(self, state: CoupledState) -> np.ndarray:
        """``a_0`` (N,) from ``M a_0 = f_ext(0) - f_int(u_0)`` on the free displacement dofs (dynamics)."""
        body = self.body
        if not self.dynamic:
            return np.zeros(body.size)
        terms = body.evaluate(state.store, state.z, 1.0, None, tangent=False)
        rhs = np.zeros(body.size)
        rhs[body.u_dofs] = self.dead_load(state.time_s)[body.u_dofs] - terms.residual[body.u_dofs]
        idx = np.flatnonzero(self._u_mask & ~self._constrained)
        a = np.zeros(body.size)
        if idx.size and np.abs(rhs[idx]).max() > 0.0:
            m = self.mass[idx][:, idx].tocsc()
            a[idx] = sp.linalg.spsolve(m, rhs[idx])
        return a


def _embed(thermal: sp.spmatrix, body: CoupledBody) -> sp.csr_matrix:
    """A nodal (n, n) matrix placed on the T dofs of the coupled system (N, N)."""
    coo = thermal.tocoo()
    t = body.T_dofs
    return sp.csr_matrix((coo.data, (t[coo.row], t[coo.col])), shape=(body.size, body.size))

