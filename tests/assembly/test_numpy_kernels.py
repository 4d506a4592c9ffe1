"""The numpy twins of the pattern and scatter kernels against the numba kernels.

Inputs come from the project's own code: LME shape functions on perturbed node sets (a
planar rectangle and an axisymmetric r-z section, 1 and 3 points per triangle, and a 3D
block), Petrov-Galerkin corrected test gradients (so that the test and trial operators
differ), and the patterns of a scalar field, a vector field and two multi-field dof maps
(u, T and T, u, X: strides d + 1 and d + 2 with nonzero offsets). Random neighbourhoods add
an empty point and nodes in no neighbourhood. Structure arrays must be equal (int64), the
data equal to round-off: rtol 1e-12, with a floor of 1e-14 of the largest entry for the
entries where the random coefficients cancel.
"""

from functools import cache
from types import SimpleNamespace

import numpy as np
import pytest

from lmesim.assembly import graph, numpy_kernels, scatter
from lmesim.assembly.dofs import DofMap
from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis
from tests.kernel_bodies import BODIES, small_discretization

LAYOUTS = ["scalar", "vector", "uT", "TuX"]


@cache
def _body(kind: str, points: int) -> SimpleNamespace:
    bb = BodyBasis.build(small_discretization(kind, points), 1.8, correction=True)
    sf = bb.sf
    return SimpleNamespace(offsets=sf.offsets, indices=sf.indices, n_nodes=sf.n_nodes, n_points=sf.n_points,
                           values=sf.values, grads=sf.grads, test=bb.test_grads, hoop=bb.hoop,
                           axi=kind == "axisymmetric")


def _random_body(d: int) -> SimpleNamespace:
    """Random neighbourhoods of varying size, point 3 empty, nodes n-2 and n-1 in none."""
    rng = np.random.default_rng(d)
    n, m = 30, 40
    counts = rng.integers(1, 9, m)
    counts[3] = 0
    idx = [rng.choice(n - 2, k, replace=False) for k in counts]
    nnz = counts.sum()
    return SimpleNamespace(offsets=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
                           indices=np.concatenate(idx).astype(np.int64), n_nodes=n, n_points=m,
                           values=rng.uniform(0.1, 1.0, nnz), grads=rng.standard_normal((nnz, d)),
                           test=rng.standard_normal((nnz, d)), hoop=rng.standard_normal(nnz), axi=d == 2)


def _inputs(kind: str, points: int) -> SimpleNamespace:
    return _random_body(points) if kind == "random" else _body(kind, points)


CASES = BODIES + [("random", 2), ("random", 3)]  # random: (kind, dimension)


def _dofmap(layout: str, n: int, d: int) -> DofMap:
    if layout == "scalar":
        return DofMap(n, (("T", 1),))
    if layout == "vector":
        return DofMap(n, (("u", d),))
    return DofMap(n, (("u", d), ("T", 1)) if layout == "uT" else (("T", 1), ("u", d), ("X", 1)))


def _equal(got: tuple, ref: tuple) -> None:
    assert len(got) == len(ref)
    for g, r in zip(got, ref, strict=True):
        assert g.dtype == np.int64 and r.dtype == np.int64
        np.testing.assert_array_equal(g, r)


def _close(got: np.ndarray, ref: np.ndarray) -> None:
    assert got.shape == ref.shape and got.dtype == ref.dtype
    assert np.abs(ref).max() > 0
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14 * np.abs(ref).max())


@pytest.mark.parametrize(("kind", "points"), CASES)
def test_graph_twins_equal_the_numba_kernels(kind, points):
    sf = _inputs(kind, points)
    n = sf.n_nodes
    adj = graph.node_adjacency(sf.offsets, sf.indices, n)
    _equal(numpy_kernels.node_adjacency(sf.offsets, sf.indices, n), adj)
    ref = graph.node_graph(sf.offsets, sf.indices, adj[0], adj[1], n)
    got = numpy_kernels.node_graph(sf.offsets, sf.indices, adj[0], adj[1], n)
    _equal(got, ref)
    assert all(np.all(np.diff(ref[1][ref[0][a]:ref[0][a + 1]]) > 0) for a in range(n))  # rows sorted
    for stride in (1, 2, 3, 4):
        _equal(numpy_kernels.expand_graph(*ref, stride), graph.expand_graph(*ref, stride))


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize(("kind", "points"), CASES)
def test_scatter_twins_match_the_numba_kernels(kind, points, layout):
    sf = _inputs(kind, points)
    n, m, d = sf.n_nodes, sf.n_points, sf.grads.shape[1]
    rng = np.random.default_rng(7)
    dm = _dofmap(layout, n, d)
    pattern = SparsityPattern(sf, dm)
    adj = pattern._adjacency(sf)
    s = dm.stride
    tg, rg = np.ascontiguousarray(sf.test), np.ascontiguousarray(sf.grads)
    hoop = sf.hoop if sf.axi else np.zeros(sf.indices.size)
    both = np.column_stack([sf.values, sf.grads])  # [N, grad N]: q = d + 1
    names = [name for name, _ in dm.fields]
    if "T" in names:
        off = dm.offset("T")
        for test_op, trial_op in ((tg, rg), (sf.values[:, None], sf.values[:, None]), (both, both)):
            q = test_op.shape[1]
            args = (*adj, test_op, trial_op, rng.standard_normal((m, q, q)), s, off)
            _close(numpy_kernels.scatter_scalar(*args), scatter.scatter_scalar(*args))
            args = (*adj, test_op, trial_op, rng.uniform(0.5, 1.5, m), s, off)
            _close(numpy_kernels.scatter_isotropic(*args), scatter.scatter_isotropic(*args))
    if "u" in names:
        off = dm.offset("u")
        tangent = rng.standard_normal((m, 3, 3, 3, 3))
        for with_hoop in (False, True) if sf.axi else (False,):
            args = (*adj, tg, rg, hoop, hoop[::-1].copy(), tangent, with_hoop, s, off)
            _close(numpy_kernels.scatter_vector(*args), scatter.scatter_vector(*args))
    if "u" in names and "T" in names:
        for scalar_op in (np.ascontiguousarray(sf.values[:, None]), both):
            q = scalar_op.shape[1]
            args = (*adj, tg, hoop, scalar_op, rng.standard_normal((m, 3, 3, q)), s, dm.offset("u"), dm.offset("T"))
            _close(numpy_kernels.scatter_mixed(*args), scatter.scatter_mixed(*args))


def test_the_twins_assemble_through_the_pattern():
    """The twins' data in the pattern give the same matrix as :meth:`SparsityPattern.vector_form`."""
    sf = _body("axisymmetric", 3)
    pattern = SparsityPattern(sf, 2)
    tangent = np.random.default_rng(1).standard_normal((sf.n_points, 3, 3, 3, 3))
    ref = pattern.vector_form(sf, sf.test, sf.grads, sf.hoop, sf.hoop, tangent)
    got = pattern.matrix(numpy_kernels.scatter_vector(*pattern._adjacency(sf), sf.test, sf.grads, sf.hoop, sf.hoop,
                                                      tangent, True, 2, 0))
    assert abs(got - ref).max() <= 1e-14 * abs(ref).max()
