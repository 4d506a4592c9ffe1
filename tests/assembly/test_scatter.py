"""The O(1)-scatter kernels against dense sums written here, and the pattern against scipy.

The neighbourhoods are random (varying sizes, nodes in no neighbourhood, nodes in a
random order), so the column map meets rows of every length and unsorted entries; the
operators and coefficients are random, and the hoop operators nonzero for the
axisymmetric cases. Every block is compared with a dense sum over the points written
from the formulas, for single fields and for several fields per node (stride, offsets).
"""

from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp

from lmesim.assembly.dofs import DofMap
from lmesim.assembly.pattern import SparsityPattern, assemble_scalar_form, assemble_vector_form
from lmesim.basis.body import BodyBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import grid_nodes


def _random_sf(rng, n=23, m=31, kmax=7):
    counts = rng.integers(1, kmax + 1, m)
    idx = [rng.choice(n - 2, k, replace=False) for k in counts]  # nodes n-2, n-1: in no neighbourhood
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return SimpleNamespace(offsets=offsets, indices=np.concatenate(idx).astype(np.int64), n_nodes=n, n_points=m)


def _dF(grad, hoop, e):
    """dF (3, 3) / du_(a i) for CSR entry e, stacked over the components i: (d, 3, 3)."""
    d = grad.shape[1]
    out = np.zeros((d, 3, 3))
    for i in range(d):
        out[i, i, :d] = grad[e]
    out[0, 2, 2] = hoop[e]
    return out


def _pairs(sf):
    for p in range(sf.n_points):
        for ea in range(sf.offsets[p], sf.offsets[p + 1]):
            for eb in range(sf.offsets[p], sf.offsets[p + 1]):
                yield p, ea, eb, sf.indices[ea], sf.indices[eb]


def _dense_scalar(sf, test, trial, coef):
    k = np.zeros((sf.n_nodes, sf.n_nodes))
    for p, ea, eb, a, b in _pairs(sf):
        k[a, b] += test[ea] @ coef[p] @ trial[eb]
    return k


def _dense_vector(sf, tg, rg, th, rh, tangent):
    n, d = sf.n_nodes, tg.shape[1]
    k = np.zeros((n * d, n * d))
    for p, ea, eb, a, b in _pairs(sf):
        k[a * d:(a + 1) * d, b * d:(b + 1) * d] += np.einsum("imn,mnrs,jrs->ij", _dF(tg, th, ea), tangent[p],
                                                             _dF(rg, rh, eb))
    return k


def _dense_mixed(sf, grad, hoop, sop, coef):
    n, d = sf.n_nodes, grad.shape[1]
    k = np.zeros((n * d, n))
    for p, ea, eb, a, b in _pairs(sf):
        k[a * d:(a + 1) * d, b] += np.einsum("imn,mnl,l->i", _dF(grad, hoop, ea), coef[p], sop[eb])
    return k


CASES = [(2, False), (2, True), (3, False)]  # (dimension, axisymmetric hoop terms)


@pytest.mark.parametrize(("d", "axi"), CASES)
def test_single_field_kernels_match_dense_sums(d, axi):
    rng = np.random.default_rng(10 * d + axi)
    sf = _random_sf(rng)
    m, nnz = sf.n_points, sf.indices.size
    tg, rg = rng.standard_normal((nnz, d)), rng.standard_normal((nnz, d))
    th = rng.standard_normal(nnz) if axi else np.zeros(nnz)
    rh = rng.standard_normal(nnz) if axi else np.zeros(nnz)
    coef = rng.standard_normal((m, d, d))
    c = rng.standard_normal(m)
    tangent = rng.standard_normal((m, 3, 3, 3, 3))
    p1 = SparsityPattern(sf, 1)
    ref = _dense_scalar(sf, tg, rg, coef)
    scale = np.abs(ref).max()
    np.testing.assert_allclose(p1.scalar_form(sf, tg, rg, coef).toarray(), ref, atol=1e-13 * scale)
    np.testing.assert_allclose(p1.isotropic_form(sf, tg, rg, c).toarray(),
                               _dense_scalar(sf, tg, rg, c[:, None, None] * np.eye(d)), atol=1e-13 * scale)
    values = rng.standard_normal(nnz)  # q = 1 (capacity-like), a (nnz,) operator
    np.testing.assert_allclose(p1.scalar_form(sf, values[:, None], values[:, None], c[:, None, None]).toarray(),
                               _dense_scalar(sf, values[:, None], values[:, None], c[:, None, None]), atol=1e-12)
    np.testing.assert_allclose(p1.isotropic_form(sf, values, values, c).toarray(),
                               _dense_scalar(sf, values[:, None], values[:, None], c[:, None, None]), atol=1e-12)
    # the serial reference kernel agrees on the pattern data
    np.testing.assert_allclose(p1.scalar_data(sf, tg, rg, coef),
                               assemble_scalar_form(p1.indptr, p1.indices, sf.offsets, sf.indices, tg, rg, coef),
                               atol=1e-13 * scale)
    pd = SparsityPattern(sf, d)
    ref = _dense_vector(sf, tg, rg, th, rh, tangent)
    scale = np.abs(ref).max()
    got = pd.vector_data(sf, tg, rg, th, rh, tangent)
    np.testing.assert_allclose(pd.matrix(got).toarray(), ref, atol=1e-13 * scale)
    np.testing.assert_allclose(got, assemble_vector_form(pd.indptr, pd.indices, sf.offsets, sf.indices, tg, rg, th,
                                                         rh, tangent), atol=1e-13 * scale)


@pytest.mark.parametrize(("d", "axi"), CASES)
@pytest.mark.parametrize("layout", ["uT", "TuX"])
def test_several_fields_per_node_match_dense_sums(d, axi, layout):
    """u, T (offsets 0 and d), or T, u and a spare scalar (offsets 1 and 0, stride d + 2)."""
    rng = np.random.default_rng(100 + 10 * d + axi)
    sf = _random_sf(rng)
    m, n, nnz = sf.n_points, sf.n_nodes, sf.indices.size
    fields = (("u", d), ("T", 1)) if layout == "uT" else (("T", 1), ("u", d), ("X", 1))
    dm = DofMap(n, fields)
    pattern = SparsityPattern(sf, dm)
    grad = rng.standard_normal((nnz, d))
    hoop = rng.standard_normal(nnz) if axi else np.zeros(nnz)
    sop = np.column_stack([rng.standard_normal(nnz), rng.standard_normal((nnz, d))])  # [N, grad N]: q = d + 1
    tangent = rng.standard_normal((m, 3, 3, 3, 3))
    conduct = rng.standard_normal((m, d, d))
    c = rng.standard_normal(m)
    mixed = rng.standard_normal((m, 3, 3, d + 1))
    u, t = dm.dofs("u").ravel(), dm.dofs("T", 0)
    kuu = pattern.matrix(pattern.vector_data(sf, grad, grad, hoop, hoop, tangent, "u")).toarray()
    ref = _dense_vector(sf, grad, grad, hoop, hoop, tangent)
    scale = np.abs(ref).max()
    np.testing.assert_allclose(kuu[np.ix_(u, u)], ref, atol=1e-13 * scale)
    kuu[np.ix_(u, u)] = 0.0
    assert not kuu.any()  # nothing outside the u-u block
    ktt = pattern.matrix(pattern.scalar_data(sf, grad, grad, conduct, "T")
                         + pattern.isotropic_data(sf, grad, grad, c, "T")).toarray()
    ref = _dense_scalar(sf, grad, grad, conduct + c[:, None, None] * np.eye(d))
    np.testing.assert_allclose(ktt[np.ix_(t, t)], ref, atol=1e-13 * np.abs(ref).max())
    ktt[np.ix_(t, t)] = 0.0
    assert not ktt.any()
    for q in (1, d + 1):  # values only (the unrolled 2D path), and [N, grad N]
        k = pattern.matrix(pattern.mixed_data(sf, grad, hoop, sop[:, :q], mixed[..., :q], "u", "T")).toarray()
        ref = _dense_mixed(sf, grad, hoop, sop[:, :q], mixed[..., :q])
        scale = np.abs(ref).max()
        np.testing.assert_allclose(k[np.ix_(u, t)], ref, atol=1e-13 * scale)
        np.testing.assert_allclose(k[np.ix_(t, u)], ref.T, atol=1e-13 * scale)
        k[np.ix_(u, t)] = 0.0
        k[np.ix_(t, u)] = 0.0
        assert not k.any()
    # [N, grad N] on the thermal side: q = d + 1 (unrolled for 2D, the generic loop in 3D)
    tt = rng.standard_normal((m, d + 1, d + 1))
    ref = _dense_scalar(sf, sop, sop, tt)
    got = pattern.matrix(pattern.scalar_data(sf, sop, sop, tt, "T")).toarray()[np.ix_(t, t)]
    np.testing.assert_allclose(got, ref, atol=1e-13 * np.abs(ref).max())


@pytest.mark.parametrize("stride", [1, 2, 4])
def test_pattern_equals_the_scipy_node_graph_expanded_by_the_stride(stride):
    rng = np.random.default_rng(stride)
    sf = _random_sf(rng, n=40, m=60, kmax=9)
    ones = sp.csr_matrix((np.ones(sf.indices.size), sf.indices, sf.offsets), shape=(sf.n_points, sf.n_nodes))
    ref = sp.kron((ones.T @ ones).tocsr(), np.ones((stride, stride)), format="csr")
    ref.sort_indices()
    pattern = SparsityPattern(sf, stride)
    assert pattern.indptr.dtype == np.int64 and pattern.indices.dtype == np.int64
    np.testing.assert_array_equal(pattern.indptr, ref.indptr)
    np.testing.assert_array_equal(pattern.indices, ref.indices)
    assert pattern.size == sf.n_nodes * stride and pattern.nnz == ref.nnz
    # the node adjacency lists every (point, entry) of each node, in CSR order
    for a in range(sf.n_nodes):
        ent = pattern.node_entries[pattern.node_ptr[a]:pattern.node_ptr[a + 1]]
        np.testing.assert_array_equal(ent, np.flatnonzero(sf.indices == a))
        pts = np.searchsorted(sf.offsets, ent, side="right") - 1
        np.testing.assert_array_equal(pattern.node_points[pattern.node_ptr[a]:pattern.node_ptr[a + 1]], pts)


def test_3d_elastic_and_isotropic_conduction_on_a_real_basis():
    """A 3D LME basis (test-side gradients differ from the trial ones), against the dense sums."""
    disc = Discretization.build(grid_nodes([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2, 2, 2], 0.2, 3), points_per_simplex=4)
    bb = BodyBasis.build(disc, 1.8, correction=True)
    sf = bb.sf
    rng = np.random.default_rng(3)
    w = rng.uniform(0.5, 1.5, sf.n_points)
    ref = _dense_scalar(sf, bb.test_grads, sf.grads, w[:, None, None] * np.eye(3))
    got = SparsityPattern(sf, 1).isotropic_form(sf, bb.test_grads, sf.grads, w).toarray()
    np.testing.assert_allclose(got, ref, atol=1e-13 * np.abs(ref).max())
    tangent = rng.standard_normal((sf.n_points, 3, 3, 3, 3))
    zeros = np.zeros(sf.indices.size)
    ref = _dense_vector(sf, bb.test_grads, sf.grads, zeros, zeros, tangent)
    got = SparsityPattern(sf, 3).vector_form(sf, bb.test_grads, sf.grads, zeros, zeros, tangent).toarray()
    np.testing.assert_allclose(got, ref, atol=1e-13 * np.abs(ref).max())


def test_pattern_of_a_dense_cluster_in_a_sparse_node_set():
    """Rows far longer than the sampled mean (the buffer slice overflows and is redone)."""
    rng = np.random.default_rng(7)
    n = 3000
    sparse_pts = [rng.choice(n, 2, replace=False) for _ in range(1500)]
    dense_pts = [np.concatenate([np.arange(100, 140), rng.choice(n, 200, replace=False)]) for _ in range(30)]
    dense_pts = [np.unique(p) for p in dense_pts]
    pts = sparse_pts + dense_pts
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in pts])]).astype(np.int64)
    sf = SimpleNamespace(offsets=offsets, indices=np.concatenate(pts).astype(np.int64), n_nodes=n, n_points=len(pts))
    ones = sp.csr_matrix((np.ones(sf.indices.size), sf.indices, sf.offsets), shape=(sf.n_points, n))
    ref = (ones.T @ ones).tocsr()
    ref.sort_indices()
    pattern = SparsityPattern(sf, 1)
    np.testing.assert_array_equal(pattern.indptr, ref.indptr)
    np.testing.assert_array_equal(pattern.indices, ref.indices)
