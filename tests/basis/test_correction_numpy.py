"""The numpy twins of the symmetric-correction kernels against the numba kernels.

Plain LME shape functions on perturbed node sets (a planar rectangle and an axisymmetric
r-z section with 1 and 3 points per triangle, a 3D block with 4 per tetrahedron), the
nodal vectors ``xi`` from the project's own consistency solve. Structure arrays must be
equal (int64), values equal to round-off: rtol 1e-12, with a floor of 1e-14 of the largest
entry for entries that cancel.
"""

from functools import cache
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp

from lmesim.assembly.graph import node_adjacency
from lmesim.basis import correction, correction_numpy
from lmesim.basis.body import BodyBasis
from tests.kernel_bodies import BODIES, small_discretization


@cache
def _body(kind: str, points: int) -> SimpleNamespace:
    axi = kind == "axisymmetric"
    disc = small_discretization(kind, points)
    bb = BodyBasis.build(disc, 1.8, correction=False)
    sf, mp, bnd = bb.sf, disc.points, disc.boundary
    defect = correction.integration_defect(sf, sf.grads, mp.weight, bb.boundary, bnd.qweight,
                                           bnd.normals[bnd.qfacet], mp.x[:, 0] if axi else None)
    lmat, _ = correction.consistency_system(sf, disc.nodes, mp.x, mp.weight)
    xi = np.ascontiguousarray(correction._solve_consistency(lmat, defect, disc.nodes))
    return SimpleNamespace(sf=sf, nodes=disc.nodes, x=mp.x, weight=mp.weight, xi=xi, boundary=bb.boundary,
                           qweight=bnd.qweight, normals=bnd.normals[bnd.qfacet], radius=mp.x[:, 0] if axi else None)


def _close(got: np.ndarray, ref: np.ndarray) -> None:
    assert got.shape == ref.shape and got.dtype == ref.dtype
    assert np.abs(ref).max() > 0
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14 * np.abs(ref).max())


def _moments(b: SimpleNamespace) -> tuple:
    sf = b.sf
    return correction._moments(sf.offsets, sf.indices, sf.values, b.nodes, b.x, b.weight)


@pytest.mark.parametrize(("kind", "points"), BODIES)
def test_moments(kind, points):
    b = _body(kind, points)
    sf = b.sf
    got = correction_numpy.moments(sf.offsets, sf.indices, sf.values, b.nodes, b.x, b.weight)
    for g, r in zip(got, _moments(b), strict=True):
        _close(g, r)


@pytest.mark.parametrize(("kind", "points"), BODIES)
def test_assemble_system_with_nodes_in_no_neighbourhood(kind, points):
    b = _body(kind, points)
    sf = b.sf
    trial, test, _ = _moments(b)
    n = sf.n_nodes + 2  # the last two nodes: empty rows
    args = (sf.offsets, sf.indices, sf.values, b.weight, trial, test, *node_adjacency(sf.offsets, sf.indices, n), n)
    ref = correction._assemble_system(*args)
    got = correction_numpy.assemble_system(*args)
    for g, r in zip(got[:2], ref[:2], strict=True):
        assert g.dtype == np.int64
        np.testing.assert_array_equal(g, r)
    assert ref[0][-1] == ref[0][-3]
    _close(got[2], ref[2])


@pytest.mark.parametrize(("kind", "points"), BODIES)
def test_apply_correction(kind, points):
    b = _body(kind, points)
    sf = b.sf
    args = (sf.offsets, sf.indices, sf.values, sf.grads, b.nodes, b.x, _moments(b)[2], b.xi)
    _close(correction_numpy.apply_correction(*args), correction._apply_correction(*args))


@pytest.mark.parametrize(("kind", "points"), [("planar", 3), ("axisymmetric", 1)])
def test_the_twins_reproduce_symmetric_gradients(kind, points):
    """moments -> assemble_system -> the project's solve -> apply_correction, against the numba pipeline."""
    b = _body(kind, points)
    sf = b.sf
    n = sf.n_nodes
    trial, test, minv = correction_numpy.moments(sf.offsets, sf.indices, sf.values, b.nodes, b.x, b.weight)
    indptr, indices, data = correction_numpy.assemble_system(sf.offsets, sf.indices, sf.values, b.weight, trial, test,
                                                             *node_adjacency(sf.offsets, sf.indices, n), n)
    defect = correction.integration_defect(sf, sf.grads, b.weight, b.boundary, b.qweight, b.normals, b.radius)
    xi = correction._solve_consistency(sp.csr_matrix((data, indices, indptr), shape=(n, n)), defect, b.nodes)
    got = correction_numpy.apply_correction(sf.offsets, sf.indices, sf.values, sf.grads, b.nodes, b.x, minv, xi)
    ref = correction.symmetric_gradients(sf, b.nodes, b.x, b.weight, b.boundary, b.qweight, b.normals, b.radius)
    # xi differs from the numba pipeline's along the null space of L (linear fields, about 1e-5
    # relative after the regularised solve), which does not change the gradients
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13 * np.abs(ref).max())


def test_an_empty_point():
    """A point with no neighbours: assemble_system and apply_correction accept it as the kernels do;
    moments refuses it (its M_p is singular; the numba kernel returns undefined values there)."""
    b = _body("planar", 3)
    sf = b.sf
    trial, test, minv = _moments(b)
    p = 5
    offsets = np.insert(sf.offsets, p, sf.offsets[p])
    weight = np.insert(b.weight, p, 1.0)
    x = np.insert(b.x, p, b.x[p], axis=0)
    minv = np.insert(minv, p, np.eye(2), axis=0)
    n = sf.n_nodes
    args = (offsets, sf.indices, sf.values, weight, trial, test, *node_adjacency(offsets, sf.indices, n), n)
    ref = correction._assemble_system(*args)
    got = correction_numpy.assemble_system(*args)
    np.testing.assert_array_equal(got[0], ref[0])
    np.testing.assert_array_equal(got[1], ref[1])
    _close(got[2], ref[2])
    args = (offsets, sf.indices, sf.values, sf.grads, b.nodes, x, minv, b.xi)
    _close(correction_numpy.apply_correction(*args), correction._apply_correction(*args))
    with pytest.raises(np.linalg.LinAlgError):
        correction_numpy.moments(offsets, sf.indices, sf.values, b.nodes, x, weight)
