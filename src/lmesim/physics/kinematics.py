"""Finite-strain kinematics on the LME basis: F at the material points, internal forces, tangent.

Total Lagrangian (eq. 2.62a): the unknowns are the current nodal positions ``x_a``,
``F = sum_a x_a (x) grad N_a`` at the material points, embedded in 3x3:

* plane strain (2D planar): ``F_33 = 1``;
* axisymmetric (columns r, z): ``F_33 = r / R`` with ``r = sum_a N_a x_a,r`` and R the
  reference radius of the point (the hoop stretch);
* 3D: the full 3x3.

With the energy ``E(x) = sum_p w_p W(F_p(x))`` the internal forces are
``f_ai = sum_p w_p [P_iK G_aK + (axisymmetric, i = r) P_33 N_a / R]`` (eq. 2.69a) and the
tangent is assembled by :meth:`SparsityPattern.vector_form` from ``w_p dP/dF``. The forces
are the exact gradient of E only when the test gradients equal the trial ones: no gradient
correction, or the symmetric one (``docs/basis.md``). Units: m, Pa, N (per metre of depth
in plane strain, per full turn in axisymmetry).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from lmesim.assembly.pattern import SparsityPattern
from lmesim.assembly.scatter import scatter_point_stress
from lmesim.basis.body import BodyBasis
from lmesim.core.jit import use_numba


def deformation_gradient(bb: BodyBasis, positions: np.ndarray) -> np.ndarray:
    """F (m, 3, 3) at the material points from the current nodal positions (n, d), m."""
    sf = bb.sf
    d = sf.dim
    m = sf.n_points
    F = np.zeros((m, 3, 3))
    F[:, :d, :d] = sf.gradient(np.asarray(positions, dtype=float))  # (m, d, d): dx_i / dX_K
    if d < 3:
        F[:, 2, 2] = 1.0
    if bb.disc.kind == "axisymmetric":
        F[:, 2, 2] = sf.interpolate(positions[:, 0]) / bb.disc.points.x[:, 0]
    return F


def internal_force(bb: BodyBasis, P: np.ndarray, compiled: bool | None = None) -> np.ndarray:
    """Nodal internal forces (n, d), N, from the first Piola-Kirchhoff stress P (m, 3, 3), Pa.

    compiled : the numba kernel (True) or its numpy twin (False); None: as :func:`use_numba`
        chooses by size (a caller whose pattern chose numba passes its choice, as the coupled
        body does: it evaluates the forces every iteration)
    """
    sf = bb.sf
    d = sf.dim
    if use_numba(sf.indices.size) if compiled is None else compiled:
        return scatter_point_stress(sf.offsets, sf.indices, np.ascontiguousarray(bb.test_grads), bb.hoop,
                                    np.ascontiguousarray(P, dtype=float), bb.disc.points.weight, sf.n_nodes, d,
                                    bb.disc.kind == "axisymmetric")
    rows = sf.row_of_entry()
    w = bb.disc.points.weight[rows]
    out = np.zeros((sf.n_nodes, d))
    for i in range(d):
        contrib = np.einsum("ek,ek->e", P[rows, i, :d], bb.test_grads)
        if i == 0 and bb.disc.kind == "axisymmetric":
            contrib = contrib + P[rows, 2, 2] * bb.hoop
        out[:, i] = np.bincount(sf.indices, w * contrib, minlength=sf.n_nodes)
    return out


def tangent_stiffness(bb: BodyBasis, pattern: SparsityPattern, A: np.ndarray) -> sp.csr_matrix:
    """Tangent ``d f / d x`` (n d, n d), N/m, from ``dP/dF`` (m, 3, 3, 3, 3) at the points."""
    weighted = np.ascontiguousarray(bb.disc.points.weight[:, None, None, None, None] * A)
    return pattern.vector_form(bb.sf, bb.test_grads, bb.sf.grads, bb.hoop, bb.hoop, weighted)
