"""Steady and transient (backward Euler) linear heat conduction.

Transient: ``(M/dt + K + H) T_{n+1} = M/dt T_n + f_{n+1} + H_air_{n+1}``, with the
system factorised once per distinct time step. SI units; temperatures in K.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis
from lmesim.physics.conditions import BoundaryFlux, Convection, NodalValue, evaluate
from lmesim.physics.conduction import (
    boundary_load,
    boundary_mass,
    capacity_matrix,
    conductivity_matrix,
)
from lmesim.solvers.linear import DirichletSystem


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
    """

    bb: BodyBasis
    density: float | np.ndarray
    heat_capacity: float | np.ndarray
    conductivity: float | np.ndarray
    temperatures: Sequence[NodalValue] = ()
    fluxes: Sequence[BoundaryFlux] = ()
    convections: Sequence[Convection] = ()
    lumped_capacity: bool = False
    _systems: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self.pattern = SparsityPattern(self.bb.sf, 1)
        self.k = conductivity_matrix(self.bb, self.pattern, np.asarray(self.conductivity, float))
        rho_c = np.asarray(self.density, float) * np.asarray(self.heat_capacity, float)
        self.m = capacity_matrix(self.bb, self.pattern, rho_c)
        if self.lumped_capacity:
            self.m = sp.diags(np.asarray(self.m.sum(axis=1)).ravel()).tocsr()
        g = self.bb.disc.boundary.qx.shape[0]
        h = np.zeros(g)
        for conv in self.convections:
            h[conv.points] += conv.coefficient
        self.h = boundary_mass(self.bb, h)
        self.fixed = np.zeros(self.bb.disc.n_nodes, dtype=bool)
        for bc in self.temperatures:
            self.fixed |= bc.nodes

    def fixed_values(self, t: float) -> np.ndarray:
        """Prescribed temperatures (K) on the fixed nodes at time t (later conditions win)."""
        values = np.zeros(self.bb.disc.n_nodes)
        for bc in self.temperatures:
            values[bc.nodes] = evaluate(bc.value, self.bb.disc.nodes[bc.nodes], t)
        return values[self.fixed]

    def load(self, t: float) -> np.ndarray:
        """Boundary heat input f + H_air (W) at time t, (n,)."""
        qx = self.bb.disc.boundary.qx
        density = np.zeros(qx.shape[0])
        for bc in self.fluxes:
            density[bc.points] += evaluate(bc.value, qx[bc.points], t)
        for conv in self.convections:
            density[conv.points] += conv.coefficient * evaluate(conv.air_temperature,
                                                                qx[conv.points], t)
        return boundary_load(self.bb, density)

    def steady(self, t: float = 0.0) -> np.ndarray:
        """Steady temperature coefficients (n,), K."""
        system = DirichletSystem(self.k + self.h, self.fixed)
        return system.solve(self.load(t), self.fixed_values(t))

    def transient(self, initial: np.ndarray, times: np.ndarray) -> Iterator[tuple[float, np.ndarray]]:
        """Backward-Euler steps; yields ``(t, T)`` at each of ``times[1:]``.

        initial : (n,) temperature coefficients at ``times[0]`` (K)
        """
        temp = np.array(initial, dtype=float)
        for t0, t1 in zip(times[:-1], times[1:], strict=True):
            dt = float(t1 - t0)
            key = round(dt, 12)
            if key not in self._systems:
                self._systems[key] = DirichletSystem(self.m / dt + self.k + self.h, self.fixed)
            rhs = self.m @ temp / dt + self.load(t1)
            temp = self._systems[key].solve(rhs, self.fixed_values(t1))
            yield float(t1), temp
