"""Finite-strain chain basis -> F -> constitutive update -> forces and tangent, against FD.

With the symmetric gradient correction (or none) the internal force is the exact gradient
of the discrete energy sum_p w_p W_n(F_p), and the tangent its symmetric Hessian.
"""

import numpy as np
import pytest

from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis
from lmesim.core.fields import FieldStore
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes, rz_section_nodes
from lmesim.materials import ConstitutiveUpdate, preset
from lmesim.physics.kinematics import deformation_gradient, internal_force, tangent_stiffness

DT = 1e-3


def _body(kind, correction):
    if kind == "axisymmetric":
        disc = Discretization.build(rz_section_nodes(0.01, 0.02, 0.0, 0.01, [4, 4], 0.2, 2), kind="axisymmetric")
    else:
        disc = Discretization.build(rectangle_nodes([0, 0], [0.02, 0.01], [6, 3], 0.2, 2))
    return BodyBasis.build(disc, 1.8, correction=correction)


@pytest.mark.parametrize("kind", ["planar", "axisymmetric"])
@pytest.mark.parametrize("correction", [False, "symmetric"])
@pytest.mark.parametrize("compiled", [False, True], ids=["numpy", "numba"])
def test_forces_and_tangent_are_the_derivatives_of_the_discrete_energy(kind, correction, compiled):
    """Both internal-force kernels (the numba scatter the coupled body uses, and its numpy twin)."""
    bb = _body(kind, correction)
    disc = bb.disc
    update = ConstitutiveUpdate(preset("P265GH_johnson_cook"))
    store = FieldStore(disc.points.count)
    update.init_state(store, 700.0)
    rng = np.random.default_rng(1)
    store["p"][:] = rng.uniform(0.05, 0.3, disc.points.count)
    x = disc.nodes * np.array([1.004, 0.997]) + 2e-5 * rng.standard_normal(disc.nodes.shape)
    T = np.full(disc.points.count, 702.0)

    def energy_and_force(pos):
        res = update.evaluate(store, deformation_gradient(bb, pos), T, DT)
        assert np.all(res.status == 0)
        return float(disc.points.weight @ res.value), internal_force(bb, res.P, compiled), res

    E0, f, res = energy_and_force(x)
    assert np.mean(res.dp > 0) > 0.5  # mostly plastic points
    K = tangent_stiffness(bb, SparsityPattern(bb.sf, 2), res.A)
    assert abs(K - K.T).max() < 1e-12 * abs(K).max()
    h = 1e-9
    for dof in rng.choice(x.size, 6, replace=False):
        a, i = divmod(int(dof), 2)
        xp, xm = x.copy(), x.copy()
        xp[a, i] += h
        xm[a, i] -= h
        (Ep, fp, _), (Em, fm, _) = energy_and_force(xp), energy_and_force(xm)
        np.testing.assert_allclose(f[a, i], (Ep - Em) / (2 * h), rtol=1e-5, atol=1e-6 * np.abs(f).max())
        column = ((fp - fm) / (2 * h)).ravel()
        np.testing.assert_allclose(K[:, dof].toarray().ravel(), column, rtol=1e-5, atol=1e-5 * np.abs(column).max())


def test_reference_positions_give_the_identity():
    for kind in ("planar", "axisymmetric"):
        bb = _body(kind, "symmetric")
        F = deformation_gradient(bb, bb.disc.nodes)
        np.testing.assert_allclose(F, np.broadcast_to(np.eye(3), F.shape), atol=1e-12)


def test_the_test_side_correction_breaks_the_symmetry_the_variational_solver_needs():
    bb = _body("planar", True)
    update = ConstitutiveUpdate(preset("P265GH_johnson_cook"))
    store = FieldStore(bb.disc.points.count)
    update.init_state(store, 700.0)
    res = update.evaluate(store, deformation_gradient(bb, bb.disc.nodes * 1.003), np.full(store.count, 700.0), DT)
    K = tangent_stiffness(bb, SparsityPattern(bb.sf, 2), res.A)
    assert abs(K - K.T).max() > 1e-4 * abs(K).max()
