"""Boundary conditions and time functions (SI units).

A value is a number, a :class:`TimeFunction` (piecewise linear in time), or a
callable ``f(x, t)`` of the positions ``x`` (k, d) in metres and the time ``t``
in seconds that returns (k,) values. Callables serve analytic tests and scripts;
case files use numbers and tables.

Surface losses (convection, radiation) give the heat flux they take out of the body at
the surface temperature ``T`` with its derivative and its integral from the step-start
temperature (:meth:`Convection.loss`, :meth:`Radiation.loss`): what the boundary term of
the coupled potential needs (:class:`lmesim.physics.terms.BoundaryHeat`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lmesim.core.timefunctions import TimeFunction, Value, evaluate
from lmesim.materials.tables import TemperatureTable

__all__ = ["STEFAN_BOLTZMANN", "BoundaryFlux", "Convection", "NodalValue", "Radiation", "TimeFunction", "Traction",
           "Value", "evaluate"]

#: Stefan-Boltzmann constant, W/(m^2 K^4) (CODATA 2018, exact)
STEFAN_BOLTZMANN = 5.670374419e-8


@dataclass
class NodalValue:
    """Prescribed nodal value (temperature in K, or a displacement component in m).

    nodes : (n,) boolean mask; component : displacement component (0 for scalars)
    """

    nodes: np.ndarray
    value: Value
    component: int = 0


@dataclass
class BoundaryFlux:
    """Heat flux into the body (W/m^2) on boundary quadrature points ``points`` (g,) mask."""

    points: np.ndarray
    value: Value


@dataclass
class Convection:
    """Convective loss ``h (T - T_air)``: h in W/(m^2 K), T_air in K.

    coefficient : a number, or a :class:`~lmesim.materials.tables.TemperatureTable` of h against
        the surface temperature T (piecewise linear, constant beyond its ends; the coupled
        analysis only: the linear thermal solver needs a number)
    """

    points: np.ndarray
    coefficient: float | TemperatureTable
    air_temperature: Value

    @property
    def active(self) -> bool:
        """False for a constant zero coefficient (no loss, no tangent entries)."""
        return isinstance(self.coefficient, TemperatureTable) or self.coefficient != 0.0

    def loss(self, T: np.ndarray, T_n: np.ndarray, T_air: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, dq/dT, int_{T_n}^T q dT) of the loss ``q = h(T) (T - T_air)``, W/m^2, W/(m^2 K), W K/m^2.

        With a table, ``dq/dT = h'(T) (T - T_air) + h(T)`` and the integral is exact on the
        linear pieces (``int h dT`` and ``int h T dT`` in closed form).
        """
        h = self.coefficient
        if not isinstance(h, TemperatureTable):
            return (h * (T - T_air), np.full_like(T, h),
                    0.5 * h * ((T - T_air) ** 2 - (T_n - T_air) ** 2))
        hT = h(T)
        A0, A1 = h.antiderivatives(T)
        B0, B1 = h.antiderivatives(T_n)
        c = h.temperatures_K[0]  # the moment is about the first knot: int h (s - T_air) = A1 + (c - T_air) A0
        return hT * (T - T_air), h.slope(T) * (T - T_air) + hT, (A1 - B1) + (c - T_air) * (A0 - B0)


@dataclass
class Radiation:
    """Radiation to ambient ``q = eps sigma (T^4 - T_a^4)`` (grey body seeing surroundings at T_a).

    emissivity : eps in [0, 1]; ambient_temperature : T_a in K (a number or a TimeFunction)
    """

    points: np.ndarray
    emissivity: float
    ambient_temperature: Value

    @property
    def active(self) -> bool:
        return self.emissivity != 0.0

    def loss(self, T: np.ndarray, T_n: np.ndarray, T_a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, dq/dT = 4 eps sigma T^3, int_{T_n}^T q dT) of the radiative loss, W/m^2, W/(m^2 K), W K/m^2."""
        c = self.emissivity * STEFAN_BOLTZMANN
        Ta4 = T_a**4
        # (T^5 - T_n^5) / 5 factorised: no cancellation when T is close to T_n
        fifth = (T**4 + T**3 * T_n + T**2 * T_n**2 + T * T_n**3 + T_n**4) / 5.0
        return c * (T**4 - Ta4), 4.0 * c * T**3, c * (T - T_n) * (fifth - Ta4)


@dataclass
class Traction:
    """Surface traction (Pa) on boundary points; ``components`` (d,) values, each a Value."""

    points: np.ndarray
    components: Sequence[Value]
