"""The cell-list neighbour search against the scipy KD-tree reference: same sets per point."""

import numpy as np
import pytest

from lmesim.basis.cells import build_cells
from lmesim.basis.lme import LMEBasis
from lmesim.basis.neighbours import (
    SMALL_POINTS,
    find_neighbours,
    find_neighbours_cells,
    find_neighbours_kdtree,
    support_radius,
)
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import grid_nodes

DIVISIONS = {1: [40], 2: [14, 11], 3: [6, 5, 4]}


def _graded(nodes: np.ndarray) -> np.ndarray:
    """Grade the unit box toward the origin: x -> x^2 (spacings from 1/n^2 to 2/n)."""
    return nodes**2


def _node_set(dim: int, kind: str) -> np.ndarray:
    nodes = grid_nodes([0.0] * dim, [1.0] * dim, DIVISIONS[dim], 0.3 if kind != "regular" else 0.0, 7)
    return _graded(nodes) if kind == "graded" else nodes


def _as_sets(offsets: np.ndarray, indices: np.ndarray) -> list[set]:
    return [set(indices[offsets[q]:offsets[q + 1]].tolist()) for q in range(offsets.shape[0] - 1)]


def _assert_same(nodes, points, radius, required=None):
    off, idx = find_neighbours_cells(nodes, points, radius, required)
    ref_off, ref_idx = find_neighbours_kdtree(nodes, points, radius, required)
    assert off.dtype == np.int64 and idx.dtype == np.int64
    assert np.array_equal(off, ref_off)
    assert _as_sets(off, idx) == _as_sets(ref_off, ref_idx)
    # no node twice in a row
    assert all(len(s) == off[q + 1] - off[q] for q, s in enumerate(_as_sets(off, idx)))
    return off, idx


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("kind", ["regular", "perturbed", "graded"])
def test_material_points_same_sets_as_kdtree(dim, kind):
    nodes = _node_set(dim, kind)
    disc = Discretization.build(nodes, points_per_simplex=3 if dim < 3 else 4)
    mp = disc.points
    radius = support_radius(mp.h, 1.8, 1e-10)
    required = disc.simplices[mp.simplex]
    off, idx = _assert_same(nodes, mp.x, radius, required)
    _assert_same(nodes, mp.x, radius)  # without required nodes
    # every host vertex is in its point's neighbourhood
    sets = _as_sets(off, idx)
    assert all(set(required[q].tolist()) <= sets[q] for q in range(len(sets)))
    if kind == "graded":  # the graded sets really have a spread of h
        assert mp.h.max() > 5 * mp.h.min()


@pytest.mark.parametrize("dim", [2, 3])
def test_random_points_with_different_h(dim):
    rng = np.random.default_rng(3)
    nodes = _node_set(dim, "perturbed")
    points = rng.uniform(-0.1, 1.1, (500, dim))  # some outside the nodes' box
    h = 10.0 ** rng.uniform(-2.5, -0.3, 500)  # radii from far below to above the spacing
    radius = support_radius(h, rng.uniform(0.8, 9.5, 500), 1e-10)
    required = rng.integers(-1, len(nodes), (500, dim + 1))
    required[:, 1] = required[:, 0]  # a repeated required node is kept once
    off, _ = _assert_same(nodes, points, radius, required)
    assert np.diff(off).max() > 50 and np.diff(off).min() <= dim + 1


def test_given_grid_and_coarse_cells():
    # A cell grid given explicitly, with cells much larger or smaller than the radii.
    nodes = _node_set(2, "graded")
    points = np.random.default_rng(5).random((300, 2))
    radius = np.full(300, 0.08)
    for cell in (0.005, 0.03, 0.5, 10.0):
        off, idx = find_neighbours(build_cells(nodes, cell), points, radius)
        ref = find_neighbours_kdtree(nodes, points, radius)
        assert _as_sets(off, idx) == _as_sets(*ref)


def test_cell_count_is_bounded():
    # Tiny cells for a few nodes: the edge grows until there are at most 4 n + 64 cells.
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    grid = build_cells(nodes, 1e-6)
    assert grid.start.size - 1 <= 4 * 4 + 64
    off, idx = find_neighbours(grid, np.array([[0.5, 0.5]]), np.array([0.8]))
    assert sorted(idx.tolist()) == [0, 1, 2, 3]


@pytest.mark.parametrize("search", [find_neighbours_cells, find_neighbours_kdtree])
def test_empty_and_isolated(search):
    nodes = _node_set(2, "regular")
    off, idx = search(nodes, np.zeros((0, 2)), np.zeros(0))
    assert off.tolist() == [0] and idx.size == 0
    off, idx = search(nodes, np.array([[5.0, 5.0]]), np.array([0.1]), np.array([[3, -1, 3]]))
    assert off.tolist() == [0, 1] and idx.tolist() == [3]


def test_the_search_in_use_is_chosen_by_size(monkeypatch):
    """``auto``: the KD-tree (rows sorted by distance) below SMALL_POINTS, the cell list above."""
    nodes = _node_set(2, "perturbed")
    rng = np.random.default_rng(3)
    points = rng.uniform(0.1, 0.9, (40, 2))
    radius = np.full(40, 0.2)
    monkeypatch.delenv("LMESIM_KERNELS", raising=False)
    small = find_neighbours(nodes, points, radius)
    assert np.array_equal(small[1], find_neighbours_kdtree(nodes, points, radius)[1])
    monkeypatch.setattr("lmesim.basis.neighbours.SMALL_POINTS", 40)
    big = find_neighbours(nodes, points, radius)
    assert np.array_equal(big[1], find_neighbours_cells(nodes, points, radius)[1])
    assert not np.array_equal(small[1], big[1]) and _as_sets(*small) == _as_sets(*big)
    monkeypatch.setenv("LMESIM_KERNELS", "numpy")
    assert np.array_equal(find_neighbours(nodes, points, radius)[1], small[1])
    assert 40 < SMALL_POINTS


def test_basis_uses_cell_search():
    # LMEBasis.neighbourhoods (cell list) and the KD-tree give the same sets on a graded 3D set.
    nodes = _node_set(3, "graded")
    disc = Discretization.build(nodes, points_per_simplex=4)
    mp = disc.points
    basis = LMEBasis(nodes, 2.5)
    off, idx = basis.neighbourhoods(mp.x, mp.h, disc.simplices[mp.simplex])
    ref = find_neighbours_kdtree(basis.tree, mp.x, support_radius(mp.h, 2.5, basis.support_tol),
                                 disc.simplices[mp.simplex])
    assert _as_sets(off, idx) == _as_sets(*ref)


def test_merge_required_appends_each_missing_node_once_in_column_order():
    from lmesim.basis.neighbours import merge_required

    offsets = np.array([0, 2, 2, 5])
    indices = np.array([4, 1, 7, 3, 9])
    required = np.array([[1, 6, 6, -1], [5, -1, 2, 5], [9, 8, 3, 0]])
    new_off, new_idx = merge_required(offsets, indices, required)
    assert new_off.tolist() == [0, 3, 5, 10]
    assert new_idx.tolist() == [4, 1, 6, 5, 2, 7, 3, 9, 8, 0]
    assert new_idx.dtype == np.int64
    off, idx = merge_required(offsets, indices, np.full((3, 2), -1))
    assert off.tolist() == offsets.tolist() and idx.tolist() == indices.tolist()
