"""Static small-strain linear elasticity (plane strain, axisymmetric, 3D)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis
from lmesim.physics.conditions import NodalValue, Traction, evaluate
from lmesim.physics.conduction import boundary_load
from lmesim.physics.elasticity import stiffness_matrix
from lmesim.solvers.linear import DirichletSystem


@dataclass
class ElasticProblem:
    """Linear elastic body: ``K u = f_traction`` with nodal displacement conditions.

    Parameters
    ----------
    bb : the body's basis
    young : Pa; poisson : dimensionless (scalars or (m,))
    displacements : prescribed displacement components (m)
    tractions : surface tractions (Pa)
    """

    bb: BodyBasis
    young: float | np.ndarray
    poisson: float | np.ndarray
    displacements: Sequence[NodalValue] = ()
    tractions: Sequence[Traction] = ()

    def __post_init__(self):
        d = self.bb.disc.dim
        self.pattern = SparsityPattern(self.bb.sf, d)
        self.k = stiffness_matrix(self.bb, self.pattern, self.young, self.poisson)
        self.fixed = np.zeros((self.bb.disc.n_nodes, d), dtype=bool)
        for bc in self.displacements:
            self.fixed[bc.nodes, bc.component] = True
        self.system = DirichletSystem(self.k, self.fixed.ravel())

    def fixed_values(self, t: float) -> np.ndarray:
        """Prescribed displacement values on the fixed dofs at time t, m."""
        values = np.zeros(self.fixed.shape)
        for bc in self.displacements:
            values[bc.nodes, bc.component] = evaluate(bc.value, self.bb.disc.nodes[bc.nodes], t)
        return values.ravel()[self.fixed.ravel()]

    def load(self, t: float) -> np.ndarray:
        """Nodal forces from the tractions, (n, d), N (axisymmetric: whole ring)."""
        qx = self.bb.disc.boundary.qx
        d = self.bb.disc.dim
        density = np.zeros((qx.shape[0], d))
        for tr in self.tractions:
            for i, comp in enumerate(tr.components):
                density[tr.points, i] += evaluate(comp, qx[tr.points], t)
        return boundary_load(self.bb, density)

    def solve(self, t: float = 0.0) -> np.ndarray:
        """Displacement coefficients (n, d), m."""
        u = self.system.solve(self.load(t).ravel(), self.fixed_values(t))
        return u.reshape(-1, self.bb.disc.dim)

    def reactions(self, u: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Nodal reaction forces (n, d), N: ``K u - f`` (non-zero on fixed dofs)."""
        return (self.k @ u.ravel()).reshape(u.shape) - self.load(t)
