"""The locking study's checkerboard index: small for smooth pressure, of order one for a checkerboard."""

import numpy as np

from lmesim.app.validate_coupled import FinalPoints, checkerboard_index


def _grid(n=24):
    x, y = np.meshgrid(np.arange(n) + 0.5, np.arange(2 * n) + 0.5, indexing="ij")
    ref = np.column_stack([x.ravel(), y.ravel()]) * 1e-4
    return ref, (x.ravel().astype(int) + y.ravel().astype(int)) % 2


def _points(ref, p):
    return FinalPoints(ref, ref, np.full(len(p), 1e-9), {"pressure_Pa": p})


def test_smooth_pressure_has_a_small_index():
    ref, _ = _grid()
    p = 1e8 * (1.0 + np.sin(ref[:, 0] * 2e3) * np.cos(ref[:, 1] * 1e3))  # a few waves over the body
    assert checkerboard_index(_points(ref, p)) < 0.1  # (the grid's edges bias the neighbour means)


def test_checkerboard_pressure_has_an_index_of_order_one():
    ref, parity = _grid()
    smooth = 1e8 * (1.0 + 0.2 * ref[:, 1] / ref[:, 1].max())
    p = smooth + 2e7 * (2 * parity - 1)  # point-to-point oscillation as large as the smooth variation
    assert checkerboard_index(_points(ref, p)) > 1.0
    assert checkerboard_index(_points(ref, smooth)) < 0.05  # the same field without it


def test_a_uniform_offset_leaves_the_index_unchanged():
    ref, parity = _grid()
    p = 1e8 * (np.sin(ref[:, 0] * 2e3) + 0.5 * (2 * parity - 1))
    a = checkerboard_index(_points(ref, p))
    assert abs(checkerboard_index(_points(ref, p + 1e9)) - a) < 1e-9 * a


def test_a_few_points_do_not_fail():
    ref, _ = _grid(2)
    assert np.isfinite(checkerboard_index(_points(ref[:3], np.array([1.0, 2.0, 4.0]))))


def test_uniform_zero_pressure_is_zero():
    ref, _ = _grid(6)
    assert checkerboard_index(_points(ref, np.zeros(len(ref)))) == 0.0
