"""Linear heat conduction operators (Fourier conduction, section 4.4).

Weak form of ``rho c dT/dt = div(k grad T)`` with boundary flux ``q_n`` (W/m^2,
positive into the body) and convection ``h (T - T_air)`` (heat leaving the body):

    M dT/dt + (K + H) T = f + H_air,

``M_ab = int rho c N_a N_b dV`` (J/K), ``K_ab = int k grad~N_a . grad N_b dV`` (W/K),
``H_ab = int_S h N_a N_b dS`` (W/K), ``f_a = int_S q_n N_a dS`` (W),
``H_air_a = int_S h T_air N_a dS`` (W). SI units throughout; temperatures in K.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis


def conductivity_matrix(bb: BodyBasis, pattern: SparsityPattern,
                        conductivity: np.ndarray) -> sp.csr_matrix:
    """Conduction matrix K (W/K) with conductivity (m,) W/(m K) per material point.

    The conductivity is isotropic, so the scalar-coefficient form assembles
    ``sum_p w_p k_p grad~N_a . grad N_b`` without the (d, d) tensor per point.
    """
    sf = bb.sf
    w = bb.disc.points.weight * np.broadcast_to(conductivity, (sf.n_points,))
    return pattern.isotropic_form(sf, bb.test_grads, sf.grads, w)


def capacity_matrix(bb: BodyBasis, pattern: SparsityPattern,
                    volumetric_heat_capacity: np.ndarray) -> sp.csr_matrix:
    """Consistent capacity matrix M (J/K) with rho c (m,) J/(m^3 K) per material point."""
    sf = bb.sf
    w = bb.disc.points.weight * np.broadcast_to(volumetric_heat_capacity, (sf.n_points,))
    vals = sf.values[:, None]
    return pattern.scalar_form(sf, vals, vals, np.ascontiguousarray(w[:, None, None]))


def boundary_mass(bb: BodyBasis, coefficient: np.ndarray) -> sp.csr_matrix:
    """``int_S c N_a N_b dS`` (n, n) with c (g,) per boundary quadrature point."""
    nb = bb.boundary.matrix()
    w = bb.disc.boundary.qweight * coefficient
    return (nb.T @ sp.diags(w) @ nb).tocsr()


def boundary_load(bb: BodyBasis, density: np.ndarray) -> np.ndarray:
    """``int_S s N_a dS`` (n,) or (n, c) with s (g,) or (g, c) per boundary quadrature point."""
    nb = bb.boundary.matrix()
    w = bb.disc.boundary.qweight
    density = np.asarray(density, dtype=float)
    return nb.T @ (w[:, None] * density if density.ndim == 2 else w * density)


def heat_flux(bb: BodyBasis, temperature: np.ndarray, conductivity: np.ndarray) -> np.ndarray:
    """Fourier heat flux ``-k grad T`` at the material points, (m, d) W/m^2."""
    return -np.asarray(conductivity)[..., None] * bb.sf.gradient(temperature)
