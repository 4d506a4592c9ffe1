"""The parallel symmetric-correction kernels against the first (serial) implementation."""

import numpy as np
import pytest
from numba import njit

from lmesim.basis.body import BodyBasis
from lmesim.basis.correction import integration_defect
from lmesim.geometry.discretization import Discretization

# --- reference: the serial kernels of the first symmetric implementation ---------------

@njit(cache=False)
def _reference_system(indptr, indices, offsets, nbr, values, nodes, xp, weight):  # pragma: no cover
    """Serial ``L`` data and ``M_p^-1`` exactly as first written (docs/basis.md)."""
    m = offsets.shape[0] - 1
    d = nodes.shape[1]
    data = np.zeros(indices.shape[0])
    minv = np.zeros((m, d, d))
    for p in range(m):
        o0, o1 = offsets[p], offsets[p + 1]
        M = np.zeros((d, d))
        for e in range(o0, o1):
            for i in range(d):
                yi = nodes[nbr[e], i] - xp[p, i]
                for j in range(d):
                    M[i, j] += values[e] * yi * (nodes[nbr[e], j] - xp[p, j])
        mi = np.linalg.inv(M)
        minv[p] = mi
        w = weight[p]
        for ea in range(o0, o1):
            a = nbr[ea]
            for eb in range(o0, o1):
                b = nbr[eb]
                q = 0.0
                for i in range(d):
                    for j in range(d):
                        q += (nodes[a, i] - xp[p, i]) * mi[i, j] * (nodes[b, j] - xp[p, j])
                v = -values[ea] * values[eb] * (1.0 + q)
                if a == b:
                    v += values[ea]
                lo, hi = indptr[a], indptr[a + 1] - 1
                while indices[lo + (hi - lo) // 2] != b:
                    mid = lo + (hi - lo) // 2
                    if indices[mid] < b:
                        lo = mid + 1
                    else:
                        hi = mid - 1
                data[lo + (hi - lo) // 2] += w * v
    return data, minv


@njit(cache=False)
def _reference_apply(offsets, nbr, values, grads, nodes, xp, minv, xi):  # pragma: no cover
    out = grads.copy()
    d = nodes.shape[1]
    for p in range(offsets.shape[0] - 1):
        o0, o1 = offsets[p], offsets[p + 1]
        xbar = np.zeros(d)
        S = np.zeros((d, d))
        for e in range(o0, o1):
            a = nbr[e]
            for i in range(d):
                xbar[i] += values[e] * xi[a, i]
                for j in range(d):
                    S[i, j] += values[e] * xi[a, i] * (nodes[a, j] - xp[p, j])
        D = S @ minv[p]
        for e in range(o0, o1):
            a = nbr[e]
            for i in range(d):
                dy = 0.0
                for j in range(d):
                    dy += D[i, j] * (nodes[a, j] - xp[p, j])
                out[e, i] += values[e] * (xi[a, i] - xbar[i] - dy)
    return out


@pytest.mark.parametrize("dim,kind", [(2, "planar"), (2, "axisymmetric"), (3, "planar")])
def test_parallel_symmetric_correction_matches_the_serial_reference(dim, kind, kernels):
    from lmesim.assembly.pattern import SparsityPattern
    from lmesim.basis.correction import _solve_consistency, consistency_system, symmetric_gradients
    from lmesim.geometry.nodesets import grid_nodes

    size, div = ([1.0, 0.8, 0.6][:dim], [9, 7, 4][:dim]) if dim == 3 else ([1.0, 0.8], [9, 7])
    nodes = grid_nodes([0.3] + [0.0] * (dim - 1), size, div, 0.3, 5)
    disc = Discretization.build(nodes, kind=kind, points_per_simplex=dim + 1)
    plain = BodyBasis.build(disc, 1.8, correction=False)
    sf, mp, bnd = plain.sf, disc.points, disc.boundary
    radius = mp.x[:, 0] if kind == "axisymmetric" else None
    # the nodal matrix: new pattern and row-parallel assembly against the serial kernel
    pattern = SparsityPattern(sf, 1)
    ref_data, ref_minv = _reference_system(pattern.indptr, pattern.indices, sf.offsets, sf.indices, sf.values,
                                           disc.nodes, mp.x, mp.weight)
    ref_l = pattern.matrix(ref_data)
    new_l, new_minv = consistency_system(sf, disc.nodes, mp.x, mp.weight)
    np.testing.assert_array_equal(new_l.indptr, ref_l.indptr)
    np.testing.assert_array_equal(new_l.indices, ref_l.indices)
    # the numpy twins sum the ~100 terms of an entry in another order than the serial kernel
    roundoff = 1e-14 if kernels == "numba" else 1e-13
    assert np.abs(new_l.data - ref_l.data).max() < roundoff * np.abs(ref_l.data).max()
    if kernels == "numba":
        np.testing.assert_allclose(new_minv, ref_minv, rtol=1e-13, atol=0)
    else:  # LAPACK's inverse: round-off relative to each M_p^-1's largest entry, not to each entry
        peak = np.abs(ref_minv).max(axis=(1, 2), keepdims=True)
        assert np.all(np.abs(new_minv - ref_minv) <= 1e-13 * peak)
    # the gradients: reference solve and serial application
    defect = integration_defect(sf, sf.grads, mp.weight, plain.boundary, bnd.qweight, bnd.normals[bnd.qfacet],
                                radius)
    xi = _solve_consistency(ref_l.tocsr(), defect, disc.nodes)
    ref = _reference_apply(sf.offsets, sf.indices, sf.values, sf.grads, disc.nodes, mp.x, ref_minv, xi)
    new = symmetric_gradients(sf, disc.nodes, mp.x, mp.weight, plain.boundary, bnd.qweight,
                              bnd.normals[bnd.qfacet], radius)
    scale = np.abs(sf.grads).max()
    assert np.abs(new - ref).max() < 1e-12 * scale
    assert np.abs(new - sf.grads).max() > 1e-6 * scale  # the correction is not trivially zero
