"""The row-parallel assembly kernels reproduce the serial ones exactly (same sums per entry)."""

import numpy as np

from lmesim.assembly.pattern import SparsityPattern, assemble_scalar_form, assemble_vector_form
from lmesim.basis.body import BodyBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes, rz_section_nodes


def _basis(kind):
    if kind == "axisymmetric":
        disc = Discretization.build(rz_section_nodes(0.1, 0.2, 0.0, 0.1, [8, 8], 0.2, 3), kind="axisymmetric")
    else:
        disc = Discretization.build(rectangle_nodes([0, 0], [1, 1], [9, 7], 0.2, 3))
    return BodyBasis.build(disc, 1.8)


def test_row_parallel_scalar_and_vector_forms_match_the_serial_kernels():
    rng = np.random.default_rng(0)
    for kind in ("planar", "axisymmetric"):
        bb = _basis(kind)
        sf = bb.sf
        m, d = sf.n_points, sf.dim
        p1 = SparsityPattern(sf, 1)
        coef = rng.standard_normal((m, d, d))
        serial = assemble_scalar_form(p1.indptr, p1.indices, sf.offsets, sf.indices, bb.test_grads, sf.grads, coef)
        parallel = p1.scalar_form(sf, bb.test_grads, sf.grads, coef)
        np.testing.assert_allclose(parallel.data, serial, rtol=1e-12, atol=1e-12 * np.abs(serial).max())
        p2 = SparsityPattern(sf, d)
        tangent = rng.standard_normal((m, 3, 3, 3, 3))
        serial = assemble_vector_form(p2.indptr, p2.indices, sf.offsets, sf.indices, bb.test_grads, sf.grads,
                                      bb.hoop, bb.hoop, tangent)
        parallel = p2.vector_form(sf, bb.test_grads, sf.grads, bb.hoop, bb.hoop, tangent)
        np.testing.assert_allclose(parallel.data, serial, rtol=1e-12, atol=1e-12 * np.abs(serial).max())
