"""What adds to the coupled incremental potential: one small interface, and the simple terms.

The coupled problem (:mod:`lmesim.solvers.coupled`) is a sum of terms. Each term adds to
the step's potential ``Phi(z)`` (z: the (N,) nodal u and T dofs), its residual ``dPhi/dz``
and its tangent ``d2Phi/dz2``, and keeps its own committed state (checkpointed by the
problem with every other term's, by construction). A term declares

* ``name``: unique within a problem; it prefixes the term's state in checkpoints;
* ``symmetric``: whether its tangent block is symmetric (the linear solver is told);
* :meth:`Term.structure`: the (rows, cols) of the tangent entries it writes, fixed for the
  run, so that the problem builds one sparsity pattern and a map into it once;
* :meth:`Term.begin_step`: what is constant within a step (loads at ``t_{n+1}``, lagged
  sources, the step's multipliers), computed once, not at every Newton iterate;
* :meth:`Term.evaluate`: energy, residual (N,) and the scales of its contributions;
* :meth:`Term.tangent_data`: its tangent values in the order of :meth:`Term.structure`;
* :meth:`Term.commit`: its new state and energy-balance increments after a converged step.

Sign convention: the residual is the gradient of the potential, with the external forces
entering as ``- f``; the mechanical residual is in N, the thermal one in J/K (the heat
balance divided by ``T_n`` and scaled by ``-dt``: formulation notes section 2). The
``force`` a term reports is the force it applies to the body on the u dofs (N), used for
the work in the energy balance. SI units; axisymmetric forces and heat flows are those of
the whole ring.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sp

from lmesim.core.fields import FieldStore
from lmesim.core.timefunctions import evaluate as evaluate_value
from lmesim.physics.conditions import BoundaryFlux, Convection, Radiation

#: a term's committed state: named arrays (or floats), replaced, never mutated, at each commit
TermState = dict[str, Any]


@dataclass
class StepContext:
    """What every term sees in one step ``n -> n+1`` (constant within the step).

    t0, t1, dt : start, end and size of the step, s; z_n, v_n, a_n : (N,) dofs, velocity and
    acceleration at the start; store : the material points at the start (not modified);
    state : each term's committed state at the start, by term name; last_dt : the size of the
    previous step, s (0 for the first)
    """

    t0: float
    t1: float
    dt: float
    z_n: np.ndarray
    v_n: np.ndarray
    a_n: np.ndarray
    store: FieldStore
    state: dict[str, TermState]
    last_dt: float = 0.0


@dataclass
class TermValue:
    """A term at a trial point: energy (J, its part of the step potential), residual (N,),
    force (N,) it applies to the body's u dofs (N; None for none), the scales of its
    contributions (N and J/K, for the convergence tests), and anything it needs later."""

    energy: float
    residual: np.ndarray | None
    force: np.ndarray | None = None
    force_scale: float = 0.0
    heat_scale: float = 0.0
    heat_in: float = 0.0  # W, heat flowing into the body through this term at the trial point
    heat_out: float = 0.0  # W, heat flowing out
    extra: dict[str, Any] = field(default_factory=dict)


class AugmentationFailed(Exception):
    """A term's augmented-Lagrangian updates reached their limit without satisfying it (the step fails)."""


class Term:
    """Base class of the terms of the coupled potential (see the module docstring)."""

    name: str = "term"
    symmetric: ClassVar[bool] = True
    #: whether :meth:`evaluate` reports a ``force`` on the body (a load whose work the balance counts)
    applies_force: ClassVar[bool] = False

    def structure(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(rows, cols) (k,), (k,) of the tangent entries the term writes, full dof indices; None: none."""
        return None

    def initial_state(self) -> TermState:
        """The state before the first step."""
        return {}

    def begin_step(self, ctx: StepContext) -> Any:
        """What the term needs in every evaluation of this step (computed once)."""
        return None

    def evaluate(self, z: np.ndarray, ctx: StepContext, prep: Any) -> TermValue:
        raise NotImplementedError

    def tangent_data(self, z: np.ndarray, ctx: StepContext, prep: Any, value: TermValue) -> np.ndarray | None:
        """Tangent values (k,) in the order of :meth:`structure` at the point of ``value``."""
        return None

    def commit(self, z: np.ndarray, ctx: StepContext, prep: Any, value: TermValue
               ) -> tuple[TermState, dict[str, float]]:
        """The term's state after the converged step and its energy-balance increments (J) by name
        (default: state unchanged, nothing)."""
        return ctx.state.get(self.name, {}), {}

    def augment(self, z: np.ndarray, ctx: StepContext, prep: Any, value: TermValue) -> bool:
        """Augmented-Lagrangian update after Newton converged; True when the term is satisfied, False
        after updating its multipliers in ``prep`` (another Newton pass follows); raises
        :class:`AugmentationFailed` when its updates are exhausted."""
        return True


class DeadLoad(Term):
    """Dead forces ``f(t)`` (N,) on the u dofs (tractions, pressures, body forces): ``- f . u``.

    load : t -> (N,) nodal forces at time t (s), N
    """

    name = "dead_load"
    applies_force = True

    def __init__(self, load: Callable[[float], np.ndarray], u_mask: np.ndarray):
        self.load = load
        self.u_mask = u_mask

    def begin_step(self, ctx: StepContext) -> np.ndarray:
        return np.where(self.u_mask, self.load(ctx.t1), 0.0)

    def evaluate(self, z: np.ndarray, ctx: StepContext, prep: np.ndarray) -> TermValue:
        return TermValue(-float(np.dot(prep, z - ctx.z_n)), -prep, force=prep,
                         force_scale=float(np.abs(prep).max(initial=0.0)))


class Inertia(Term):
    """Newmark's average-acceleration inertia: ``M a`` with ``a = 4 (u - u_n - dt v_n) / dt^2 - a_n``.

    The potential ``(2 / dt^2) (u - u*)^T M (u - u*)``, ``u* = u_n + dt v_n + dt^2 a_n / 4``,
    has the residual ``M (4 (u - u*) / dt^2)`` and the tangent ``4 M / dt^2``; it conserves the
    energy of a linear elastic body exactly and keeps the tangent symmetric.

    mass : (N, N) mass matrix, kg (zero rows on the T dofs)
    """

    name = "inertia"

    def __init__(self, mass: sp.csr_matrix, u_mask: np.ndarray):
        self.mass = sp.csr_matrix(mass)
        self.u_mask = u_mask
        coo = self.mass.tocoo()
        self._rows, self._cols, self._data = coo.row, coo.col, coo.data

    def structure(self) -> tuple[np.ndarray, np.ndarray]:
        return self._rows, self._cols

    def begin_step(self, ctx: StepContext) -> np.ndarray:
        return ctx.z_n + ctx.dt * ctx.v_n + 0.25 * ctx.dt**2 * ctx.a_n  # the Newmark predictor

    def evaluate(self, z: np.ndarray, ctx: StepContext, prep: np.ndarray) -> TermValue:
        c = 4.0 / ctx.dt**2
        du = np.where(self.u_mask, z - prep, 0.0)
        r = self.mass @ (c * du)
        return TermValue(0.5 * float(np.dot(du, r)), r, force_scale=float(np.abs(r).max(initial=0.0)))

    def tangent_data(self, z, ctx, prep, value) -> np.ndarray:
        return (4.0 / ctx.dt**2) * self._data


class BoundaryHeat(Term):
    """Heat through the boundary: imposed fluxes, convection and radiation (formulation notes section 2).

    An imposed flux ``q`` (W/m^2, into the body) adds ``+ dt q (T - T_n) / T_n`` per area, a
    surface loss ``q_out(T)`` (convection ``h (T - T_air)``, ``h`` a number or a table of T;
    radiation ``eps sigma (T^4 - T_a^4)``) adds ``- (dt / T_n) int_{T_n}^T q_out dT`` per area
    (constant ``h``: ``- dt h [(T - T_air)^2 - (T_n - T_air)^2] / (2 T_n)``), so that the thermal
    residual is the heat equation divided by ``T_n`` (J/K), with the sign of the body's, and
    the loss's tangent ``- dt q_out'(T) / T_n`` (``q_out' = h + h'(T) (T - T_air)``,
    ``4 eps sigma T^3``) is exact and symmetric (a maximum in T: negative). ``T_n`` is the
    boundary point's temperature at the step start, ``T_air``, ``T_a`` are taken at the step end.

    values : (g, n) boundary values; weight : (g,) m^2; x : (g, d) positions, m;
    T_dofs : (n,) the temperature dofs; convection, radiation : the losses (any number on any
    points: overlapping ones add)
    """

    name = "boundary_heat"

    def __init__(self, values: sp.csr_matrix, weight: np.ndarray, x: np.ndarray, T_dofs: np.ndarray,
                 fluxes: Sequence[BoundaryFlux] = (), convection: Sequence[Convection] = (),
                 radiation: Sequence[Radiation] = ()):
        self.nb = sp.csr_matrix(values)
        self.weight = weight
        self.x = x
        self.T_dofs = T_dofs
        self.fluxes = list(fluxes)
        self.convection = list(convection)
        self.radiation = list(radiation)
        self.losses: list[Convection | Radiation] = [c for c in (*self.convection, *self.radiation) if c.active]
        lossy = np.zeros(weight.size, dtype=bool)
        for c in self.losses:
            lossy[c.points] = True
        # the loss block sum_q (dt w q_out' / T_n)_q N_a N_b: per-point products kept once, summed per pair
        self._pair = np.zeros(0, dtype=np.int64)
        self._point = np.zeros(0, dtype=np.int64)
        self._product = np.zeros(0)
        self._rows = self._cols = np.zeros(0, dtype=np.int64)
        hot = np.flatnonzero(lossy)
        if hot.size:
            nb = self.nb
            pts, a, b, prod = [], [], [], []
            for q in hot:
                cols = nb.indices[nb.indptr[q]:nb.indptr[q + 1]]
                vals = nb.data[nb.indptr[q]:nb.indptr[q + 1]]
                pts.append(np.full(cols.size**2, q))
                a.append(np.repeat(cols, cols.size))
                b.append(np.tile(cols, cols.size))
                prod.append(np.outer(vals, vals).ravel())
            a, b = np.concatenate(a), np.concatenate(b)
            n = T_dofs.size
            keys, self._pair = np.unique(a * n + b, return_inverse=True)
            self._pair = self._pair.ravel()
            self._point, self._product = np.concatenate(pts), np.concatenate(prod)
            self._rows, self._cols = T_dofs[keys // n], T_dofs[keys % n]

    def structure(self):
        return (self._rows, self._cols) if self.convection or self.radiation else None

    def begin_step(self, ctx: StepContext) -> dict[str, Any]:
        T_n = ctx.z_n[self.T_dofs]
        Tnq = self.nb @ T_n
        q_in = np.zeros(self.weight.size)
        for f in self.fluxes:
            q_in[f.points] += evaluate_value(f.value, self.x[f.points], ctx.t1)
        ambient = [evaluate_value(c.air_temperature if isinstance(c, Convection) else c.ambient_temperature,
                                  self.x[c.points], ctx.t1) for c in self.losses]
        return {"q_in": q_in, "ambient": ambient, "Tnq": Tnq, "scale": ctx.dt * self.weight / Tnq}

    def evaluate(self, z: np.ndarray, ctx: StepContext, prep: dict) -> TermValue:
        T = z[self.T_dofs]
        Tq = self.nb @ T
        Tq_n = prep["Tnq"]
        flux = prep["q_in"].copy()  # W/m^2 into the body
        lost = np.zeros(Tq.size)  # int_{T_n}^T q_out dT per point, W K/m^2
        slope = np.zeros(Tq.size)  # d q_out / dT, W/(m^2 K)
        for c, ambient in zip(self.losses, prep["ambient"], strict=True):
            pts = c.points
            q, dq, integral = c.loss(Tq[pts], Tq_n[pts], ambient)
            flux[pts] -= q
            slope[pts] += dq
            lost[pts] += integral
        r = np.zeros(z.size)
        # + dt q / T_n per area (the gradient of the potential): the heat equation divided by T_n
        r[self.T_dofs] = self.nb.T @ (prep["scale"] * flux)
        energy = float(np.dot(prep["scale"], prep["q_in"] * (Tq - Tq_n) - lost))
        flow = self.weight * flux
        return TermValue(energy, r, heat_in=float(flow[flow > 0].sum()), heat_out=float(-flow[flow < 0].sum()),
                         heat_scale=float(np.abs(prep["scale"] * flux).max(initial=0.0)), extra={"slope": slope})

    def tangent_data(self, z, ctx, prep, value) -> np.ndarray | None:
        if not (self.convection or self.radiation):
            return None
        coef = prep["scale"] * value.extra["slope"]  # dt w q_out' / T_n per point
        # negative: the potential is a maximum in T
        return -np.bincount(self._pair, coef[self._point] * self._product, minlength=self._rows.size)
