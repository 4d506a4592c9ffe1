"""Fourier conduction in the incremental potential (formulation notes section 2).

The conduction term of the pointwise potential is ``-dt chi(G)`` with ``G = -grad0 T / T_n``
and ``chi(G) = 1/2 k T_n G . K G``, ``K = J C^-1`` the pull-back of the spatial isotropic
conductivity to the reference configuration. Then the nominal heat flux is
``H = d chi / d G = -k K grad0 T`` (Fourier's law in the current configuration,
``q = -k grad_x T``, pulled back). ``K`` is evaluated at the start of the step (``F_n``):
the conduction block stays purely thermal and the global tangent symmetric, at the cost
of a one-step lag in the geometric update of the conductivity.

A conductivity tabulated against temperature (:class:`~lmesim.materials.tables.Tabulated`) is
evaluated at each point's step-start temperature, ``k = k(T_n)``: it is then a constant of the
step, ``chi`` stays quadratic in ``G`` and the tangent symmetric, and the heat equation is
``div(k(T_n) grad T)``, first order in ``dt``, exact at a steady state (``T = T_n``). The lagged
entropy production of conduction (:func:`entropy_heat`) must use the same ``k(T_n)``: with any
other value the steady state is off by ``(k(T_n) - k') |grad T|^2 / T`` in the heat balance.

Units: W/(m K), K, K/m, s; potential J/m^3, flux W/m^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lmesim.materials.tables import table_of


@dataclass
class ConductionTerms:
    """Per point: value (m,) J/m^3, gradient d/d(grad0 T) (m, 3) J/(m^2 K), flux H (m, 3) W/m^2,
    block d2/d(grad0 T)2 (m, 3, 3) J/(m K^2)."""

    value: np.ndarray
    gradient: np.ndarray
    flux: np.ndarray
    block: np.ndarray


def conductivity_at(conductivity: float | np.ndarray, T: np.ndarray | float) -> np.ndarray:
    """k (W/(m K)) at temperatures T (K): a table's piecewise-linear value, or the number broadcast to T."""
    T = np.asarray(T, dtype=float)
    table = table_of(conductivity)
    if table is not None:
        return table(T)
    return np.broadcast_to(np.asarray(conductivity, dtype=float), T.shape).astype(float)


def entropy_heat(grad_T_n: np.ndarray, F_n: np.ndarray, T_n: np.ndarray, conductivity: float | np.ndarray,
                 dt: float) -> np.ndarray:
    """Lagged entropy production of conduction as a heat (m,) J/m^3: ``dt k(T_n) grad T_n . K grad T_n / T_n``.

    grad_T_n : (m, 3) reference gradient at the step start, K/m; F_n, T_n : the step start; the
    conductivity a number or a table (taken at ``T_n``, as in :func:`conduction_terms`).
    """
    K = pulled_back_conductivity(F_n) * conductivity_at(conductivity, T_n)[:, None, None]
    return dt * np.einsum("mi,mij,mj->m", grad_T_n, K, grad_T_n) / T_n


def pulled_back_conductivity(F_n: np.ndarray) -> np.ndarray:
    """``K = J C^-1`` (m, 3, 3) from F_n (m, 3, 3); identity for F_n = I."""
    C = np.einsum("mkI,mkJ->mIJ", F_n, F_n)
    return np.linalg.det(F_n)[:, None, None] * np.linalg.inv(C)


def conduction_terms(grad_T: np.ndarray, F_n: np.ndarray, T_n: np.ndarray, conductivity: float | np.ndarray,
                     dt: float) -> ConductionTerms:
    """``-dt chi`` and its derivatives with respect to the reference temperature gradient.

    Parameters
    ----------
    grad_T : (m, 3) reference gradient of the trial temperature, K/m (zero third
        component in plane strain and axisymmetry)
    F_n : (m, 3, 3) deformation gradient at the start of the step
    T_n : (m,) temperature at the start of the step, K
    conductivity : k, W/(m K): a number, (m,), or a table (:class:`~lmesim.materials.tables.Tabulated`),
        then evaluated at T_n
    dt : step, s
    """
    return conduction_terms_at(grad_T, start_conductivity(F_n, T_n, conductivity), T_n, dt)


def start_conductivity(F_n: np.ndarray, T_n: np.ndarray, conductivity: float | np.ndarray) -> np.ndarray:
    """``k(T_n) J C^-1`` (m, 3, 3), W/(m K), at the start of the step: the pulled-back conductivity
    of :func:`conduction_terms`, constant through a step's iterations."""
    k = conductivity_at(conductivity, T_n) if table_of(conductivity) is not None else conductivity
    return pulled_back_conductivity(F_n) * np.asarray(k, dtype=float).reshape(-1, 1, 1)


def conduction_terms_at(grad_T: np.ndarray, K: np.ndarray, T_n: np.ndarray, dt: float) -> ConductionTerms:
    """:func:`conduction_terms` with the start-of-step conductivity ``K`` (m, 3, 3) of
    :func:`start_conductivity` given."""
    KgT = np.einsum("mij,mj->mi", K, grad_T)
    value = -0.5 * dt * np.einsum("mi,mi->m", grad_T, KgT) / T_n
    return ConductionTerms(value=value, gradient=-dt * KgT / T_n[:, None], flux=-KgT,
                           block=-dt * K / T_n[:, None, None])
