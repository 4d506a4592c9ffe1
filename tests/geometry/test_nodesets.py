"""Node-set generators: counts, coordinates, perturbation, seeds and argument checks."""

from __future__ import annotations

import numpy as np
import pytest

from lmesim.geometry.nodesets import grid_nodes, rectangle_nodes, rz_section_nodes, segment_nodes


def test_segment_nodes_typed():
    nodes = segment_nodes(-0.5, 2.0, 4)
    assert nodes.shape == (5, 1)
    np.testing.assert_allclose(nodes[:, 0], [-0.5, 0.0, 0.5, 1.0, 1.5])


def test_rectangle_nodes_typed():
    nodes = rectangle_nodes([0.1, 0.2], [0.3, 0.7], [3, 2])
    assert nodes.shape == (12, 2)
    np.testing.assert_allclose(np.unique(nodes[:, 0]), [0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(np.unique(nodes[:, 1]), [0.2, 0.55, 0.9])
    assert len({tuple(p) for p in np.round(nodes, 12)}) == 12


def test_grid_nodes_3d_counts_and_bounds():
    nodes = grid_nodes([0.1, 0.2, 0.3], [1.0, 0.7, 0.4], [4, 3, 2])
    assert nodes.shape == (5 * 4 * 3, 3)
    np.testing.assert_allclose(nodes.min(axis=0), [0.1, 0.2, 0.3])
    np.testing.assert_allclose(nodes.max(axis=0), [1.1, 0.9, 0.7])
    np.testing.assert_allclose(np.unique(nodes[:, 2]), [0.3, 0.5, 0.7])


def test_rz_section_nodes_typed():
    nodes = rz_section_nodes(0.02, 0.05, -0.1, 0.3, [3, 3])
    assert nodes.shape == (16, 2)
    np.testing.assert_allclose(np.unique(nodes[:, 0]), [0.02, 0.03, 0.04, 0.05])
    np.testing.assert_allclose(np.unique(nodes[:, 1]), [-0.1, 0.0, 0.1, 0.2], atol=1e-15)
    solid = rz_section_nodes(0.0, 0.05, 0.0, 0.3, [5, 6])
    assert solid[:, 0].min() == 0.0 and solid[:, 0].max() == pytest.approx(0.05)


CASES = [
    ([0.0], [2.0], [8]),
    ([0.1, 0.2], [0.3, 0.7], [5, 7]),
    ([0.1, 0.2, 0.3], [1.0, 0.7, 0.4], [4, 3, 2]),
]


@pytest.mark.parametrize("origin,size,divisions", CASES)
@pytest.mark.parametrize("perturbation", [0.1, 0.3, 0.49])
def test_perturbation_bounds_and_boundary(origin, size, divisions, perturbation):
    lo, sz = np.array(origin), np.array(size)
    hi = lo + sz
    spacing = sz / np.array(divisions)
    regular = grid_nodes(origin, size, divisions)
    moved = grid_nodes(origin, size, divisions, perturbation=perturbation, seed=11)
    assert moved.shape == regular.shape
    # within bounds, and each coordinate moved by at most perturbation * spacing
    assert np.all(moved >= lo - 1e-15) and np.all(moved <= hi + 1e-15)
    assert np.all(np.abs(moved - regular) <= perturbation * spacing + 1e-15)
    # a coordinate on a boundary plane stays exactly there (edge nodes slide along their edge)
    on_plane = np.isclose(regular, lo) | np.isclose(regular, hi)
    np.testing.assert_array_equal(moved[on_plane], regular[on_plane])
    # corners do not move
    corner = on_plane.all(axis=1)
    assert corner.sum() == 2 ** len(origin)
    np.testing.assert_array_equal(moved[corner], regular[corner])
    # interior coordinates do move
    assert np.all(moved[~on_plane] != regular[~on_plane])
    # the min/max along each axis (the bounding box) is unchanged
    np.testing.assert_array_equal(moved.min(axis=0), regular.min(axis=0))
    np.testing.assert_array_equal(moved.max(axis=0), regular.max(axis=0))


def test_edge_nodes_move_along_their_edge():
    regular = rectangle_nodes([0.0, 0.0], [1.0, 1.0], [4, 4])
    moved = rectangle_nodes([0.0, 0.0], [1.0, 1.0], [4, 4], perturbation=0.4, seed=2)
    bottom = (regular[:, 1] == 0.0) & (regular[:, 0] > 0) & (regular[:, 0] < 1)
    assert bottom.sum() == 3
    assert np.all(moved[bottom, 1] == 0.0)  # still on y = 0
    assert np.all(moved[bottom, 0] != regular[bottom, 0])  # but moved along it
    assert np.all((moved[bottom, 0] > 0) & (moved[bottom, 0] < 1))


def test_seed_reproducible():
    a = grid_nodes([0, 0, 0], [1, 1, 1], [3, 3, 3], perturbation=0.3, seed=42)
    b = grid_nodes([0, 0, 0], [1, 1, 1], [3, 3, 3], perturbation=0.3, seed=42)
    c = grid_nodes([0, 0, 0], [1, 1, 1], [3, 3, 3], perturbation=0.3, seed=43)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    np.testing.assert_array_equal(
        rz_section_nodes(0.01, 0.05, 0.0, 0.2, [4, 6], 0.2, seed=7),
        rz_section_nodes(0.01, 0.05, 0.0, 0.2, [4, 6], 0.2, seed=7),
    )


def test_zero_perturbation_ignores_seed():
    np.testing.assert_array_equal(
        rectangle_nodes([0, 0], [1, 2], [3, 4], 0.0, seed=1), rectangle_nodes([0, 0], [1, 2], [3, 4], 0.0, seed=2)
    )


@pytest.mark.parametrize(
    "args,match",
    [
        (([0, 0], [1, 1], [0, 2]), "divisions must be >= 1, got 0"),
        (([0, 0], [1, -1], [2, 2]), "size must be positive, got -1"),
        (([0, 0], [1, 0.0], [2, 2]), "size must be positive"),
        (([0, 0], [1, float("nan")], [2, 2]), "size must be positive"),
        (([0, 0], [1, 1], [2, 2], 0.5), r"perturbation must be in \[0, 0.5\), got 0.5"),
        (([0, 0], [1, 1], [2, 2], -0.1), "perturbation must be in"),
        (([0, 0], [1, 1, 1], [2, 2]), "same length"),
        (([0, 0, 0, 0], [1] * 4, [2] * 4), "1 to 3"),
        (([], [], []), "1 to 3"),
    ],
)
def test_grid_bad_arguments(args, match):
    with pytest.raises(ValueError, match=match):
        grid_nodes(*args)


@pytest.mark.parametrize("r_inner,r_outer", [(-0.01, 0.05), (0.05, 0.05), (0.06, 0.05)])
def test_rz_bad_radii(r_inner, r_outer):
    with pytest.raises(ValueError, match="0 <= r_inner < r_outer"):
        rz_section_nodes(r_inner, r_outer, 0.0, 1.0, [2, 2])


def test_segment_bad_arguments():
    with pytest.raises(ValueError, match="size must be positive"):
        segment_nodes(0.0, -1.0, 4)
    with pytest.raises(ValueError, match="divisions"):
        segment_nodes(0.0, 1.0, 0)
