"""The fused 2D coupled tangent kernel equals the sum of the three forms it replaces.

Planar and axisymmetric bodies, a plastic, heated state with conduction: the fused data
agree with ``vector_data + scalar_data + mixed_data`` to round-off (1e-12 of the largest
entry); a swapped coefficient (u-T written with dP/dT transposed) fails the comparison.
"""

from __future__ import annotations

import numpy as np
import pytest

from lmesim.basis.body import BodyBasis
from lmesim.core.fields import FieldStore
from lmesim.core.jit import kernel_policy
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rz_section_nodes
from lmesim.materials.presets import p265gh_convection_test
from lmesim.materials.state import ConstitutiveUpdate
from lmesim.physics.thermomechanics import CoupledBody


@pytest.mark.parametrize("kind", ["axisymmetric", "planar"])
def test_fused_equals_the_three_forms(kind):
    with kernel_policy("numba"):
        disc = Discretization.build(rz_section_nodes(0.0, 0.01, 0.0, 0.02, [6, 10], 0.2, 3), kind=kind,
                                    points_per_simplex=1)
        bb = BodyBasis.build(disc, 1.8)
        update = ConstitutiveUpdate(p265gh_convection_test())
        body = CoupledBody(bb, update, conduction=True)
    store = FieldStore(disc.points.count)
    update.init_state(store, 293.15)
    X = body.reference
    rng = np.random.default_rng(0)
    u = np.column_stack([-0.004 * X[:, 0], 0.008 * X[:, 1]]) + 1e-6 * rng.standard_normal(X.shape)
    z = body.join(u, 300.0 + 50.0 * rng.uniform(size=disc.n_nodes))
    terms = body.evaluate(store, z, 0.1, tangent=False)
    assert terms.update.dp.max() > 0  # plastic: dP/dT and the u-u tangent are not elastic ones
    fused = body.tangent_data(terms)
    body.fused = False
    forms = body.tangent_data(terms)
    pat = body.pattern
    row_T = np.repeat(np.arange(pat.size) % 3 == 2, np.diff(pat.indptr))  # (nnz,) entry in a T row
    col_T = pat.indices % 3 == 2
    blocks = {"u-u": ~row_T & ~col_T, "u-T": ~row_T & col_T, "T-u": row_T & ~col_T, "T-T": row_T & col_T}

    def compare(data):  # each block against its own scale (they differ by 8 orders of magnitude)
        return {name: float(np.abs(data[m] - forms[m]).max() / np.abs(forms[m]).max()) for name, m in blocks.items()}

    assert max(compare(fused).values()) < 1e-12
    # the comparison sees a wrong coupling block: dP/dT transposed
    res = terms.update
    res.dPdT = np.ascontiguousarray(np.transpose(res.dPdT, (0, 2, 1)))
    body.fused = True
    wrong = compare(body.tangent_data(terms))
    assert wrong["u-T"] > 1e-6 and wrong["T-u"] > 1e-6
