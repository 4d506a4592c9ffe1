"""Small-strain linear elasticity (plane strain, axisymmetric, 3D).

The displacement gradient is embedded in a 3x3 tensor: in plane strain
``H_22 = 0``; in axisymmetry (r, z, theta) ``H_22 = u_r / r`` (hoop strain).
The stiffness is ``K = sum_p w_p B~^T C B`` with the isotropic tensor
``C_ijkl = lambda d_ij d_kl + mu (d_ik d_jl + d_il d_jk)``, assembled by the
same kernel that will take ``dP/dF`` at finite strain. Units: Pa, m, N.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis


def lame_parameters(young: float, poisson: float) -> tuple[float, float]:
    """(lambda, mu) in Pa from Young's modulus (Pa) and Poisson's ratio."""
    lam = young * poisson / ((1.0 + poisson) * (1.0 - 2.0 * poisson))
    mu = young / (2.0 * (1.0 + poisson))
    return lam, mu


def isotropic_tensor(young: float, poisson: float) -> np.ndarray:
    """Isotropic elasticity tensor C (3, 3, 3, 3), Pa."""
    lam, mu = lame_parameters(young, poisson)
    eye = np.eye(3)
    return (lam * np.einsum("ij,kl->ijkl", eye, eye)
            + mu * (np.einsum("ik,jl->ijkl", eye, eye) + np.einsum("il,jk->ijkl", eye, eye)))


def stiffness_matrix(bb: BodyBasis, pattern: SparsityPattern, young: np.ndarray | float,
                     poisson: np.ndarray | float) -> sp.csr_matrix:
    """Stiffness K (N/m) for per-point (m,) or uniform moduli."""
    sf = bb.sf
    m = sf.n_points
    young = np.broadcast_to(np.asarray(young, dtype=float), (m,))
    poisson = np.broadcast_to(np.asarray(poisson, dtype=float), (m,))
    w = bb.disc.points.weight
    if np.all(young == young[0]) and np.all(poisson == poisson[0]):
        tangent = w[:, None, None, None, None] * isotropic_tensor(young[0], poisson[0])
    else:
        tangent = np.stack([wi * isotropic_tensor(e, n) for wi, e, n in zip(w, young, poisson,
                                                                           strict=True)])
    return pattern.vector_form(sf, bb.test_grads, sf.grads, bb.hoop, bb.hoop, np.ascontiguousarray(tangent))


def displacement_gradient(bb: BodyBasis, displacement: np.ndarray) -> np.ndarray:
    """3x3 displacement gradient at the material points, (m, 3, 3).

    displacement : (n, d) nodal displacement coefficients, metres.
    """
    sf = bb.sf
    d = sf.dim
    grad = sf.gradient(displacement)  # (m, d, d)
    out = np.zeros((sf.n_points, 3, 3))
    out[:, :d, :d] = grad
    if bb.disc.kind == "axisymmetric":
        out[:, 2, 2] = sf.interpolate(displacement[:, 0]) / bb.disc.points.x[:, 0]
    return out


def stress(grad_u: np.ndarray, young: float, poisson: float) -> np.ndarray:
    """Cauchy stress (m, 3, 3), Pa, from the displacement gradient (m, 3, 3)."""
    lam, mu = lame_parameters(young, poisson)
    eps = 0.5 * (grad_u + np.transpose(grad_u, (0, 2, 1)))
    tr = np.trace(eps, axis1=1, axis2=2)
    return lam * tr[:, None, None] * np.eye(3) + 2.0 * mu * eps


def von_mises(sigma: np.ndarray) -> np.ndarray:
    """Von Mises equivalent stress (m,), Pa."""
    dev = sigma - np.trace(sigma, axis1=1, axis2=2)[:, None, None] * np.eye(3) / 3.0
    return np.sqrt(1.5 * np.einsum("mij,mij->m", dev, dev))
