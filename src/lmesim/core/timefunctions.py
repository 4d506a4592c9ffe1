"""Values that vary in time and space (SI units).

A value is a number, a :class:`TimeFunction` (piecewise linear in time), or a
callable ``f(x, t)`` of the positions ``x`` (k, d) in metres and the time ``t``
in seconds that returns (k,) values. Callables serve analytic tests and scripts;
case files use numbers and tables.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TimeFunction:
    """Piecewise-linear function of time, constant beyond its ends.

    Parameters
    ----------
    times : (k,) increasing times, s
    values : (k,) values at those times (the unit of the quantity it scales)
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self):
        t = np.asarray(self.times, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.size < 1 or t.size != v.size:
            raise ValueError("times_s and values must be non-empty lists of the same length")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ValueError("times_s and values must be finite numbers")
        if np.any(np.diff(t) <= 0):
            raise ValueError("times_s must be strictly increasing")

    @classmethod
    def from_lists(cls, times: Sequence[float], values: Sequence[float]) -> TimeFunction:
        if isinstance(times, str | bytes) or isinstance(values, str | bytes):
            raise TypeError("times_s and values must be lists of numbers")
        for v in (*times, *values):
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise TypeError(f"times_s and values must be lists of numbers (got {v!r})")
        return cls(tuple(float(v) for v in times), tuple(float(v) for v in values))

    def __call__(self, t: float) -> float:
        return float(np.interp(t, self.times, self.values))


#: A number, a TimeFunction, or a callable f(x (k, d), t) -> (k,).
Value = float | TimeFunction | Callable[[np.ndarray, float], np.ndarray]


def evaluate(value: Value, x: np.ndarray, t: float) -> np.ndarray:
    """Value at positions ``x`` (k, d) and time ``t``, as (k,)."""
    k = x.shape[0]
    if callable(value) and not isinstance(value, TimeFunction):
        return np.broadcast_to(np.asarray(value(x, t), dtype=float), (k,)).copy()
    if isinstance(value, TimeFunction):
        return np.full(k, value(t))
    return np.full(k, float(value))


def is_constant(value: Value) -> bool:
    """True for a plain number (the value is the same at every time and place)."""
    return not callable(value)
