"""Boundary conditions and time functions (SI units).

A value is a number, a :class:`TimeFunction` (piecewise linear in time), or a
callable ``f(x, t)`` of the positions ``x`` (k, d) in metres and the time ``t``
in seconds that returns (k,) values. Callables serve analytic tests and scripts;
case files use numbers and tables.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lmesim.core.timefunctions import TimeFunction, Value, evaluate

__all__ = ["BoundaryFlux", "Convection", "NodalValue", "TimeFunction", "Traction", "Value", "evaluate"]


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
    """Convective loss ``h (T - T_air)``: h in W/(m^2 K), T_air in K."""

    points: np.ndarray
    coefficient: float
    air_temperature: Value


@dataclass
class Traction:
    """Surface traction (Pa) on boundary points; ``components`` (d,) values, each a Value."""

    points: np.ndarray
    components: Sequence[Value]
