"""Steady and transient (backward Euler) linear heat conduction.

Transient: ``(M/dt + K + H) T_{n+1} = M/dt T_n + f_{n+1} + H_air_{n+1}`` (section 4.4),
with one factorisation per distinct time step, of which the last
:data:`MAX_FACTORIZATIONS` used are kept (least recently used dropped first): a graded
grid (44 distinct steps for the conduction plate) grows its step monotonically, so each
factorisation is needed only while its step lasts, and memory stays bounded. Constant
boundary loads and constant prescribed temperatures (numbers, not tables) are computed
once, not at every step (:class:`~lmesim.solvers.system.ConstrainedSystem`). Nothing is
assembled before the first solve, so building the problem is cheap (``lmesim check``
builds it). SI units; K.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis
from lmesim.core.timefunctions import evaluate, is_constant
from lmesim.physics.conditions import BoundaryFlux, Convection, NodalValue
from lmesim.physics.conduction import boundary_load, boundary_mass, capacity_matrix, conductivity_matrix
from lmesim.solvers.constraints import Constraints
from lmesim.solvers.linear import AMG_TOL, LinearSolver, make_solver
from lmesim.solvers.system import ConstrainedSystem

#: Transient systems (one per distinct time step) kept at once by default.
MAX_FACTORIZATIONS = 4


@dataclass
class ThermalProblem:
    """Linear conduction in a body.

    Parameters
    ----------
    bb : the body's basis
    density : kg/m^3; heat_capacity : J/(kg K); conductivity : W/(m K)
        (scalars or (m,) per material point)
    temperatures, fluxes, convections : boundary conditions
    lumped_capacity : use the row-sum (lumped) capacity matrix instead of the consistent
        one; LME shape functions are positive, so the lumped capacities are too. It damps
        the undershoot the consistent matrix shows next to a suddenly imposed temperature,
        at the price of a larger error in the first steps.
    linear_solver : "auto" | "direct" | "amg" (:func:`~lmesim.solvers.linear.make_solver`)
    amg_tol : relative residual of the AMG iteration
    max_factorizations : transient systems (factorisations or AMG hierarchies, one per
        distinct step size) kept at once, least recently used dropped first; >= 1
    """

    bb: BodyBasis
    density: float | np.ndarray
    heat_capacity: float | np.ndarray
    conductivity: float | np.ndarray
    temperatures: Sequence[NodalValue] = ()
    fluxes: Sequence[BoundaryFlux] = ()
    convections: Sequence[Convection] = ()
    lumped_capacity: bool = False
    linear_solver: str = "auto"
    amg_tol: float = AMG_TOL
    max_factorizations: int = MAX_FACTORIZATIONS
    _systems: dict = field(default_factory=dict, repr=False)
    _transient: OrderedDict = field(default_factory=OrderedDict, repr=False)
    _operators: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        n = self.bb.disc.n_nodes
        self.fixed = np.zeros(n, dtype=bool)
        for bc in self.temperatures:
            self.fixed |= bc.nodes
        self.constraints = Constraints(n)
        for bc in self.temperatures:
            self.constraints.fix(bc.nodes, self._nodal_value(bc))
        if self.max_factorizations < 1:
            raise ValueError(f"max_factorizations = {self.max_factorizations} must be >= 1")
        self._constant_load = all(is_constant(b.value) for b in self.fluxes) and all(
            is_constant(c.air_temperature) for c in self.convections)

    def _nodal_value(self, bc: NodalValue):
        x = self.bb.disc.nodes[bc.nodes]
        if is_constant(bc.value):  # a number: the constraints (and the load they make) are computed once
            return float(bc.value)
        return lambda t: evaluate(bc.value, x, t)

    def _assemble(self) -> None:
        if self._operators:
            return
        pattern = SparsityPattern(self.bb.sf, 1)
        k = conductivity_matrix(self.bb, pattern, np.asarray(self.conductivity, float))
        rho_c = np.asarray(self.density, float) * np.asarray(self.heat_capacity, float)
        m = capacity_matrix(self.bb, pattern, rho_c)
        if self.lumped_capacity:
            m = sp.diags(np.asarray(m.sum(axis=1)).ravel()).tocsr()
        h = np.zeros(self.bb.disc.boundary.qx.shape[0])
        for conv in self.convections:
            h[conv.points] += conv.coefficient
        self._operators.update(k=k, m=m, h=boundary_mass(self.bb, h))

    @property
    def k(self) -> sp.csr_matrix:
        """Conduction matrix K (W/K)."""
        self._assemble()
        return self._operators["k"]

    @property
    def m(self) -> sp.csr_matrix:
        """Capacity matrix M (J/K), consistent or lumped."""
        self._assemble()
        return self._operators["m"]

    @property
    def h(self) -> sp.csr_matrix:
        """Convection matrix H (W/K)."""
        self._assemble()
        return self._operators["h"]

    def fixed_values(self, t: float) -> np.ndarray:
        """Prescribed temperatures (K) on the fixed nodes at time t (later conditions win)."""
        return self.constraints.offset(t)[self.fixed]

    def load(self, t: float) -> np.ndarray:
        """Boundary heat input f + H_air (W) at time t, (n,)."""
        if self._constant_load and "load" in self._operators:
            return self._operators["load"]
        qx = self.bb.disc.boundary.qx
        density = np.zeros(qx.shape[0])
        for bc in self.fluxes:
            density[bc.points] += evaluate(bc.value, qx[bc.points], t)
        for conv in self.convections:
            density[conv.points] += conv.coefficient * evaluate(conv.air_temperature, qx[conv.points], t)
        load = boundary_load(self.bb, density)
        if self._constant_load:
            self._operators["load"] = load
        return load

    def uniform_mode(self) -> dict[str, np.ndarray]:
        """The null mode of K: a uniform temperature (undetermined without T or convection)."""
        return {"the temperature level (a uniform temperature: no temperature condition, no convection)":
                np.ones(self.bb.disc.n_nodes)}

    def _solver(self, n_unknowns: int, reused: bool = False) -> LinearSolver:
        # the test-side correction (Petrov-Galerkin) makes K non-symmetric; K + H and M are SPD otherwise
        return make_solver(self.linear_solver, n_unknowns, symmetric=self.bb.correction is not True,
                           tol=self.amg_tol, reused=reused)

    def steady_system(self) -> ConstrainedSystem:
        if "steady" not in self._systems:
            self._systems["steady"] = ConstrainedSystem(
                self.k + self.h, self.constraints, "steady conduction", self.uniform_mode(), solver=self._solver,
                advice="add a temperature condition or convection somewhere on the boundary")
        return self._systems["steady"]

    def transient_system(self, dt: float) -> ConstrainedSystem:
        """The system ``M/dt + K + H`` of a step of ``dt`` s, from the bounded cache."""
        key = round(dt, 12)
        if key in self._transient:
            self._transient.move_to_end(key)
        else:
            while len(self._transient) >= self.max_factorizations:
                self._transient.popitem(last=False)  # dropped before the new one is built: peak memory
            self._transient[key] = ConstrainedSystem(self.m / dt + self.k + self.h, self.constraints,
                                                     "transient conduction",
                                                     solver=lambda n: self._solver(n, reused=True))
        return self._transient[key]

    def steady(self, t: float = 0.0) -> np.ndarray:
        """Steady temperature coefficients (n,), K."""
        return self.steady_system().solve(self.load(t), t)

    def transient(self, initial: np.ndarray, times: np.ndarray,
                  first_step: int = 1) -> Iterator[tuple[float, np.ndarray]]:
        """Backward-Euler steps; yields ``(t, T)`` at each of ``times[1:]``.

        initial : (n,) temperature coefficients at ``times[0]`` (K)
        first_step : number of the step to ``times[1]`` in messages (a restart continues the count)
        """
        temp = np.array(initial, dtype=float)
        for step, (t0, t1) in enumerate(zip(times[:-1], times[1:], strict=True), start=first_step):
            dt = float(t1 - t0)
            system = self.transient_system(dt)
            system.what = f"transient conduction, step {step} (t = {t1:.6g} s)"
            rhs = self.m @ temp / dt + self.load(t1)
            temp = system.solve(rhs, float(t1))
            yield float(t1), temp
