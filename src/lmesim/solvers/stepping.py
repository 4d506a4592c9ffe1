"""Time grids for stepping analyses (SI units: seconds).

:func:`count_steps` predicts the length of a grid without building it, so that a case
asking for 1e12 steps is refused at input time instead of filling the memory.
"""

from __future__ import annotations

import math

import numpy as np


def count_steps(end: float, dt: float, dt_initial: float | None = None, growth: float = 1.0) -> int:
    """Number of steps :func:`time_grid` makes from 0 to ``end`` (s), without building it."""
    if dt_initial is None or dt_initial >= dt or growth == 1.0:
        first = dt if dt_initial is None else min(dt_initial, dt)
        if growth == 1.0 or first >= dt:
            return max(1, math.ceil(end / first - 1e-9))
    first = dt_initial
    # steps while growing: first * growth^k < dt
    n_grow = max(0, math.ceil(math.log(dt / first) / math.log(growth)))
    t_grow = first * (growth**n_grow - 1.0) / (growth - 1.0)
    if t_grow >= end:
        return max(1, math.ceil(math.log(1.0 + end * (growth - 1.0) / first) / math.log(growth) - 1e-9))
    return n_grow + max(1, math.ceil((end - t_grow) / dt - 1e-9))


def time_grid(end: float, dt: float, dt_initial: float | None = None, growth: float = 1.0,
              start: float = 0.0) -> np.ndarray:
    """Time instants from ``start`` to ``end`` (s).

    Steps start at ``dt_initial`` (default ``dt``) and grow by the factor
    ``growth`` up to ``dt``; the last step is shortened to land on ``end``.
    Graded steps resolve the initial jump of a suddenly imposed temperature.
    """
    if not end > start:
        raise ValueError(f"end time {end} must exceed the start time {start}")
    if not dt > 0 or (dt_initial is not None and not dt_initial > 0):
        raise ValueError("time steps must be positive")
    if growth < 1.0:
        raise ValueError(f"growth must be >= 1, got {growth}")
    step = dt if dt_initial is None else min(dt_initial, dt)
    times = [start]
    while times[-1] < end - 1e-12 * (end - start):
        times.append(min(times[-1] + step, end))
        step = min(step * growth, dt)
    return np.asarray(times)
