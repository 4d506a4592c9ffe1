"""Gradient correction for integration consistency (beyond the thesis).

Material-point quadrature of the non-polynomial LME functions breaks the
divergence identity ``integral grad N_a dV = boundary integral N_a n dS``, and the
patch test fails on irregular node sets (Table 4.1, about 1e-3). Variationally
consistent integration (Chen, Hillman & Rueter 2013; formulation notes §1)
restores it by correcting the *test* gradients with one constant vector per node:

    grad~N_a(x_p) = grad N_a(x_p) + xi_a N_a(x_p),

with ``xi_a`` chosen so that, for every node ``a``,

    sum_p w_p grad~N_a(x_p) = sum_g w_g N_a(x_g) n_g - e_r sum_p (w_p / r_p) N_a(x_p),

where ``g`` runs over the boundary quadrature points and the last term is the
hoop contribution of axisymmetric bodies (zero in planar ones). Weighting the
constant by ``N_a`` keeps the correction local and smooth. The trial side keeps
the plain gradients (which reproduce linear fields exactly), so the scheme is
Petrov-Galerkin: the linear patch test then passes to round-off at any
material-point density, for the price of a non-symmetric stiffness.
"""

from __future__ import annotations

import numpy as np

from lmesim.basis.lme import ShapeFunctions


def integration_defect(
    sf: ShapeFunctions,
    grads: np.ndarray,
    weight: np.ndarray,
    boundary: ShapeFunctions,
    boundary_weight: np.ndarray,
    boundary_normal: np.ndarray,
    hoop_radius: np.ndarray | None = None,
) -> np.ndarray:
    """Per-node defect of the divergence identity, (n, d), in m^(d-1) (x 2 pi r if axisymmetric).

    Parameters
    ----------
    sf : shape functions at the material points (m points)
    grads : (nnz, d) the gradients to test (plain or corrected)
    weight : (m,) material-point weights
    boundary : shape function values at the g boundary quadrature points
    boundary_weight : (g,) boundary weights
    boundary_normal : (g, d) outward unit normals
    hoop_radius : (m,) radius of each material point for axisymmetric bodies, else None
    """
    d = sf.dim
    n = sf.n_nodes
    rows = sf.row_of_entry()
    volume_term = np.zeros((n, d))
    for k in range(d):
        volume_term[:, k] = np.bincount(sf.indices, grads[:, k] * weight[rows], minlength=n)
    surface = boundary.matrix().T @ (boundary_weight[:, None] * boundary_normal)  # (n, d)
    if hoop_radius is not None:
        surface[:, 0] -= np.bincount(sf.indices, sf.values * (weight / hoop_radius)[rows],
                                     minlength=n)
    return surface - volume_term


def corrected_gradients(
    sf: ShapeFunctions,
    weight: np.ndarray,
    boundary: ShapeFunctions,
    boundary_weight: np.ndarray,
    boundary_normal: np.ndarray,
    hoop_radius: np.ndarray | None = None,
) -> np.ndarray:
    """Test gradients ``grad~N_a(x_p)`` (nnz, d) that satisfy the divergence identity exactly.

    See the module docstring for the equations; arguments as in
    :func:`integration_defect`.
    """
    n = sf.n_nodes
    rows = sf.row_of_entry()
    defect = integration_defect(sf, sf.grads, weight, boundary, boundary_weight,
                                boundary_normal, hoop_radius)
    node_mass = np.bincount(sf.indices, sf.values * weight[rows], minlength=n)  # (n,)
    xi = np.zeros_like(defect)
    has = node_mass > 0
    xi[has] = defect[has] / node_mass[has, None]
    return sf.grads + sf.values[:, None] * xi[sf.indices]
