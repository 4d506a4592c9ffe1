"""Properties tabulated against temperature: ``{temperatures_K = [...], values = [...]}``.

A :class:`TemperatureTable` holds knots ``(T_i, y_i)`` with strictly increasing
temperatures (K, > 0); it is constant beyond its end knots. Two interpolations are used,
each where its smoothness is needed:

* **piecewise linear** (:meth:`TemperatureTable.__call__`) for the heat capacity, the
  conductivity and the convection coefficient: their potentials need the integrals
  ``int c dT``, ``int c / T dT`` (heat-capacity energy), ``int h dT`` and ``int h T dT``
  (convection), all in closed form on linear pieces, and at most one derivative;
* **monotone piecewise cubic** (Fritsch & Carlson 1980, the slopes of Fritsch & Butland
  1984 as in scipy's ``PchipInterpolator``, zero slope at the end knots so that it joins
  the constant extrapolation with a continuous slope) for Young's modulus, the expansion
  coefficient and the flow-stress factor, whose second temperature derivatives enter the
  tangent: C1 everywhere, no overshoot between knots (a positive table stays positive).

The constitutive kernel reads tables from the packed elastic vector
(:meth:`lmesim.materials.material.Material.pack`): a block at offset ``o`` is
``[n, T_0..T_n-1, y_0..y_n-1, d_0..d_n-1, I_0..I_n-1]``, with ``d`` the cubic's slopes and
``I`` the cumulative integral of the cubic from ``T_0`` (:func:`cubic_block`), or for the
heat capacity ``[n, T, y, C0, C1]`` with the cumulative integrals of ``y`` and ``y / T``
of the linear pieces (:func:`capacity_block`).

:class:`Tabulated` is a float carrying its table: the value at the material's reference
temperature, so that code that needs one number (a scale, a penalty, a linear analysis)
keeps working, while the update and the conduction term use the table. SI units.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lmesim.core.jit import njit

#: the keys of a temperature table in a case file
TABLE_KEYS = ("temperatures_K", "values")


def table_problem(value: Any, sign: str = "positive") -> str | None:
    """Why ``value`` is not a valid temperature table (None when it is, or when it is a number).

    sign : "positive" (values > 0), "non_negative" (>= 0) or "any" (finite)
    """
    if not isinstance(value, Mapping):
        return None
    if set(value) != set(TABLE_KEYS):
        return "must be a number or a table with exactly the keys temperatures_K and values"
    temps, vals = value["temperatures_K"], value["values"]
    for name, seq in (("temperatures_K", temps), ("values", vals)):
        if not isinstance(seq, list) or not all(isinstance(v, int | float) and not isinstance(v, bool)
                                                for v in seq):
            return f"{name} must be a list of numbers"
        if not all(math.isfinite(v) for v in seq):
            return f"{name} must be finite numbers"
    if len(temps) < 2:
        return "needs at least two temperatures (give a number for a constant)"
    if len(temps) != len(vals):
        return f"temperatures_K and values differ in length ({len(temps)} and {len(vals)})"
    if not temps[0] > 0.0:
        return "temperatures_K must be > 0 (kelvin)"
    if any(b <= a for a, b in zip(temps, temps[1:], strict=False)):
        return "temperatures_K must increase strictly"
    if sign == "positive" and not all(v > 0.0 for v in vals):
        return "values must be > 0"
    if sign == "non_negative" and not all(v >= 0.0 for v in vals):
        return "values must be >= 0"
    return None


def number_or_table(sign: str = "positive"):
    """A :class:`~lmesim.core.schema.Key` check for a number or a temperature table."""

    def check(value: Any) -> str | None:
        if isinstance(value, Mapping):
            return table_problem(value, sign)
        if isinstance(value, int | float) and not isinstance(value, bool):
            if sign == "positive" and not value > 0:
                return "must be > 0"
            if sign == "non_negative" and not value >= 0:
                return "must be >= 0"
        return None

    return check


@dataclass(frozen=True)
class TemperatureTable:
    """Knots ``(T_i, y_i)``, temperatures strictly increasing, K; constant beyond the ends.

    Parameters
    ----------
    temperatures_K : (n,) knot temperatures, K (n >= 2)
    values : (n,) values at the knots (the unit of the property)
    """

    temperatures_K: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        problem = table_problem({"temperatures_K": list(self.temperatures_K), "values": list(self.values)}, "any")
        if problem:
            raise ValueError(problem)

    @classmethod
    def from_value(cls, value: Mapping[str, Any] | TemperatureTable, sign: str = "any") -> TemperatureTable:
        """A table from a case-file mapping ``{temperatures_K, values}`` (ValueError naming the problem)."""
        if isinstance(value, TemperatureTable):
            value = value.as_dict()
        problem = table_problem(value, sign) if isinstance(value, Mapping) else "must be a table"
        if problem:
            raise ValueError(problem)
        return cls(tuple(float(v) for v in value["temperatures_K"]), tuple(float(v) for v in value["values"]))

    def as_dict(self) -> dict[str, list[float]]:
        return {"temperatures_K": list(self.temperatures_K), "values": list(self.values)}

    @property
    def T(self) -> np.ndarray:
        return np.asarray(self.temperatures_K, dtype=float)

    @property
    def y(self) -> np.ndarray:
        return np.asarray(self.values, dtype=float)

    # -- piecewise linear ----------------------------------------------------------------
    def __call__(self, T: np.ndarray | float) -> np.ndarray:
        """Piecewise-linear value at T (K), constant beyond the end knots."""
        return np.interp(np.asarray(T, dtype=float), self.T, self.y)

    def slope(self, T: np.ndarray | float) -> np.ndarray:
        """d/dT of the piecewise-linear value (0 beyond the ends; the right slope at a knot)."""
        T = np.asarray(T, dtype=float)
        k, y = self.T, self.y
        i = np.clip(np.searchsorted(k, T, side="right") - 1, 0, k.size - 2)
        b = (y[i + 1] - y[i]) / (k[i + 1] - k[i])
        return np.where((T < k[0]) | (T >= k[-1]), 0.0, b)

    def antiderivatives(self, T: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """``(int_{T_0}^T y ds, int_{T_0}^T (s - T_0) y ds)`` of the piecewise-linear value (exact).

        The moment is taken about the first knot ``T_0`` to keep its magnitude (and round-off) small.
        """
        T = np.asarray(T, dtype=float)
        k, y = self.T, self.y
        h = np.diff(k)
        b = np.diff(y) / h
        c = k - k[0]  # knots about T_0
        a0 = np.concatenate([[0.0], np.cumsum(y[:-1] * h + 0.5 * b * h * h)])
        a1 = np.concatenate([[0.0], np.cumsum(c[:-1] * y[:-1] * h + (c[:-1] * b + y[:-1]) * h * h / 2
                                              + b * h**3 / 3)])
        i = np.clip(np.searchsorted(k, T, side="right") - 1, 0, k.size - 2)
        tau = np.clip(T, k[0], k[-1]) - k[i]
        A0 = a0[i] + y[i] * tau + 0.5 * b[i] * tau * tau
        A1 = a1[i] + c[i] * y[i] * tau + (c[i] * b[i] + y[i]) * tau * tau / 2 + b[i] * tau**3 / 3
        below, above = T < k[0], T > k[-1]
        lo, hi = T - k[0], T - k[-1]
        A0 = np.where(below, y[0] * lo, np.where(above, a0[-1] + y[-1] * hi, A0))
        A1 = np.where(below, y[0] * lo * lo / 2, np.where(above, a1[-1] + y[-1] * (hi * c[-1] + hi * hi / 2), A1))
        return A0, A1

    # -- monotone cubic --------------------------------------------------------------------
    def cubic(self, T: np.ndarray | float, order: int = 0) -> np.ndarray:
        """The monotone cubic at T (K): the interpolation of E, alpha and the flow-stress factor.

        order : 0 value, 1 and 2 its derivatives, -1 its integral from the first knot (numpy
        twin of :func:`cubic_eval`)
        """
        return cubic_values(cubic_block(self), T)[{0: 0, 1: 1, 2: 2, -1: 3}[order]]


class Tabulated(float):
    """A temperature-dependent property: the float is its value at ``at_K`` (the material's reference
    temperature), ``table`` the :class:`TemperatureTable` the physics uses.

    Two Tabulated values are equal when their tables are; a Tabulated is never equal to a plain number.
    """

    table: TemperatureTable
    at_K: float
    cubic: bool

    def __new__(cls, table: TemperatureTable, at_K: float, cubic: bool = False) -> Tabulated:
        value = float(table.cubic(at_K)) if cubic else float(table(at_K))
        obj = super().__new__(cls, value)
        obj.table, obj.at_K, obj.cubic = table, float(at_K), bool(cubic)
        return obj

    def __reduce__(self):
        return (Tabulated, (self.table, self.at_K, self.cubic))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Tabulated) and self.table == other.table and float(self) == float(other)

    def __ne__(self, other: object) -> bool:
        return not self.__eq__(other)

    def __hash__(self) -> int:
        return hash((float(self), self.table))

    def __repr__(self) -> str:
        return f"Tabulated({self.table.as_dict()!r})"


def table_of(value: Any) -> TemperatureTable | None:
    """The table of a property (None for a plain number)."""
    return value.table if isinstance(value, Tabulated) else None


# -- packed blocks for the numba kernels -------------------------------------------------------
def pchip_slopes(T: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Fritsch-Butland slopes of the monotone cubic through (T, y), zero at the end knots."""
    h = np.diff(T)
    delta = np.diff(y) / h
    d = np.zeros_like(y)
    for i in range(1, y.size - 1):
        if delta[i - 1] * delta[i] > 0.0:
            w1, w2 = 2.0 * h[i] + h[i - 1], h[i] + 2.0 * h[i - 1]
            d[i] = (w1 + w2) / (w1 / delta[i - 1] + w2 / delta[i])
    return d


def cubic_block(table: TemperatureTable, scale: float = 1.0) -> np.ndarray:
    """``[n, T, y, d, I]`` of the monotone cubic through the knots (values times ``scale``)."""
    T, y = table.T, table.y * scale
    d = pchip_slopes(T, y)
    h = np.diff(T)
    I = np.concatenate([[0.0], np.cumsum(h * (0.5 * (y[:-1] + y[1:]) + h * (d[:-1] - d[1:]) / 12.0))])
    return np.concatenate([[float(T.size)], T, y, d, I])


def capacity_block(table: TemperatureTable, scale: float = 1.0) -> np.ndarray:
    """``[n, T, y, C0, C1]``: the piecewise-linear ``y`` (values times ``scale``) with the cumulative
    integrals ``C0 = int_{T_0} y dT`` and ``C1 = int_{T_0} y / T dT`` at the knots (exact)."""
    T, y = table.T, table.y * scale
    h = np.diff(T)
    b = np.diff(y) / h
    x = h / T[:-1]
    L = np.log1p(x)
    C0 = np.concatenate([[0.0], np.cumsum(0.5 * (y[:-1] + y[1:]) * h)])
    # int (y_i + b (s - T_i)) / s ds = y_i log(T/T_i) + b T_i (x - log(1 + x)), x = (T - T_i) / T_i: no
    # cancellation between a large intercept and slope on a steep piece
    C1 = np.concatenate([[0.0], np.cumsum(y[:-1] * L + b * T[:-1] * (x - L))])
    return np.concatenate([[float(T.size)], T, y, C0, C1])


def cubic_values(block: np.ndarray, T: np.ndarray | float) -> tuple[np.ndarray, ...]:
    """numpy twin of :func:`cubic_eval` for a block at offset 0: (y, y', y'', int_{T_0}^T y) at T (K)."""
    T = np.asarray(T, dtype=float)
    n = int(block[0])
    k, y, d, cum = block[1:1 + n], block[1 + n:1 + 2 * n], block[1 + 2 * n:1 + 3 * n], block[1 + 3 * n:1 + 4 * n]
    i = np.clip(np.searchsorted(k, T, side="right") - 1, 0, n - 2)
    h = k[i + 1] - k[i]
    t = (np.clip(T, k[0], k[-1]) - k[i]) / h
    yi, yj, di, dj = y[i], y[i + 1], d[i] * h, d[i + 1] * h
    t2, t3 = t * t, t * t * t
    v = (2 * t3 - 3 * t2 + 1) * yi + (t3 - 2 * t2 + t) * di + (-2 * t3 + 3 * t2) * yj + (t3 - t2) * dj
    v1 = ((6 * t2 - 6 * t) * yi + (3 * t2 - 4 * t + 1) * di + (-6 * t2 + 6 * t) * yj + (3 * t2 - 2 * t) * dj) / h
    v2 = ((12 * t - 6) * yi + (6 * t - 4) * di + (-12 * t + 6) * yj + (6 * t - 2) * dj) / (h * h)
    t4 = t3 * t
    integral = cum[i] + h * ((0.5 * t4 - t3 + t) * yi + (0.25 * t4 - 2 * t3 / 3 + 0.5 * t2) * di
                             + (-0.5 * t4 + t3) * yj + (0.25 * t4 - t3 / 3) * dj)
    outside = (T <= k[0]) | (T >= k[-1])
    v = np.where(T <= k[0], y[0], np.where(T >= k[-1], y[-1], v))
    v1, v2 = np.where(outside, 0.0, v1), np.where(outside, 0.0, v2)
    integral = np.where(T <= k[0], y[0] * (T - k[0]), np.where(T >= k[-1], cum[-1] + y[-1] * (T - k[-1]),
                                                                 integral))
    return v, v1, v2, integral


@njit(cache=True, inline="always")
def _interval(block, o, n, T):
    """Index i of the piece [T_i, T_i+1] that holds T (T inside the knots)."""
    lo, hi = 0, n - 2
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if block[o + 1 + mid] <= T:
            lo = mid
        else:
            hi = mid - 1
    return lo


@njit(cache=True)
def cubic_eval(block, o, T):
    """(y, y', y'', int_{T_0}^T y) of the monotone cubic block at offset o, at T (K)."""
    n = int(block[o])
    t0, tn = block[o + 1], block[o + n]
    if T <= t0:
        y0 = block[o + 1 + n]
        return y0, 0.0, 0.0, y0 * (T - t0)
    if T >= tn:
        yn = block[o + 2 * n]
        return yn, 0.0, 0.0, block[o + 4 * n] + yn * (T - tn)
    i = _interval(block, o, n, T)
    Ti, h = block[o + 1 + i], block[o + 2 + i] - block[o + 1 + i]
    yi, yj = block[o + 1 + n + i], block[o + 2 + n + i]
    di, dj = block[o + 1 + 2 * n + i] * h, block[o + 2 + 2 * n + i] * h
    t = (T - Ti) / h
    t2 = t * t
    t3 = t2 * t
    y = (2 * t3 - 3 * t2 + 1) * yi + (t3 - 2 * t2 + t) * di + (-2 * t3 + 3 * t2) * yj + (t3 - t2) * dj
    y1 = ((6 * t2 - 6 * t) * yi + (3 * t2 - 4 * t + 1) * di + (-6 * t2 + 6 * t) * yj + (3 * t2 - 2 * t) * dj) / h
    y2 = ((12 * t - 6) * yi + (6 * t - 4) * di + (-12 * t + 6) * yj + (6 * t - 2) * dj) / (h * h)
    t4 = t3 * t
    integral = block[o + 1 + 3 * n + i] + h * ((0.5 * t4 - t3 + t) * yi + (0.25 * t4 - 2 * t3 / 3 + 0.5 * t2) * di
                                               + (-0.5 * t4 + t3) * yj + (0.25 * t4 - t3 / 3) * dj)
    return y, y1, y2, integral


@njit(cache=True)
def capacity_eval(block, o, T):
    """(y, int_{T_0}^T y, int_{T_0}^T y / T) of the piecewise-linear capacity block at offset o, T > 0 (K)."""
    n = int(block[o])
    t0, tn = block[o + 1], block[o + n]
    if T <= t0:
        y0 = block[o + 1 + n]
        return y0, y0 * (T - t0), y0 * math.log(T / t0)
    if T >= tn:
        yn = block[o + 2 * n]
        return yn, block[o + 3 * n] + yn * (T - tn), block[o + 4 * n] + yn * math.log(T / tn)
    i = _interval(block, o, n, T)
    Ti, Tj = block[o + 1 + i], block[o + 2 + i]
    yi, yj = block[o + 1 + n + i], block[o + 2 + n + i]
    b = (yj - yi) / (Tj - Ti)
    tau = T - Ti
    y = yi + b * tau
    x = tau / Ti
    L = math.log1p(x)
    c0 = block[o + 1 + 2 * n + i] + yi * tau + 0.5 * b * tau * tau
    c1 = block[o + 1 + 3 * n + i] + yi * L + b * Ti * (x - L)  # as in capacity_block: no cancellation
    return y, c0, c1
