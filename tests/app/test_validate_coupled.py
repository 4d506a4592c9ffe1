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
    assert checkerboard_index(_points(ref, p)) < 0.05


def test_checkerboard_pressure_has_an_index_of_order_one():
    ref, parity = _grid()
    smooth = 1e8 * (1.0 + 0.2 * ref[:, 1] / ref[:, 1].max())
    p = smooth + 1e8 * (2 * parity - 1)  # point-to-point oscillation as large as the mean
    assert checkerboard_index(_points(ref, p)) > 0.4
    assert checkerboard_index(_points(ref, smooth)) < 0.01  # the same field without it


def test_uniform_zero_pressure_is_zero():
    ref, _ = _grid(6)
    assert checkerboard_index(_points(ref, np.zeros(len(ref)))) == 0.0
