"""The coupled tangent is the finite-difference derivative of the coupled residual, block by block.

The residual itself is checked against a finite difference of the potential, so that
forces, thermal residual and tangent are one consistent discrete potential (the
formulation's requirement: an exact, symmetric Hessian), on an elastic and a plastic
state, in plane strain and in axisymmetry, with conduction and with the lagged
Taylor-Quinney source.
"""

import dataclasses

import numpy as np
import pytest

from lmesim.basis.body import BodyBasis
from lmesim.core.fields import FieldStore
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes, rz_section_nodes
from lmesim.materials.presets import copper_taylor_bar
from lmesim.materials.state import ConstitutiveUpdate
from lmesim.physics.thermomechanics import CoupledBody


def _body(kind, heating="variational", conduction=True):
    if kind == "axisymmetric":
        disc = Discretization.build(rz_section_nodes(0.0, 0.01, 0.0, 0.02, [3, 4], 0.2, 1), kind="axisymmetric",
                                    points_per_simplex=1)
    else:
        disc = Discretization.build(rectangle_nodes([0, 0], [0.01, 0.02], [3, 4], 0.2, 1), points_per_simplex=1)
    bb = BodyBasis.build(disc, 1.8)
    mat = copper_taylor_bar()
    if heating == "taylor_quinney":  # the cold work is then 1 - beta: the variational split must be off
        flow = dataclasses.replace(mat.flow, domains=tuple(dataclasses.replace(d, dissipated_fraction=1.0)
                                                           for d in mat.flow.domains))
        mat = dataclasses.replace(mat, flow=flow, heating=heating)
    update = ConstitutiveUpdate(mat)
    store = FieldStore(disc.points.count)
    update.init_state(store, 300.0)
    return CoupledBody(bb, update, conduction), store


def _trial(body, strain):
    rng = np.random.default_rng(3)
    X = body.reference
    u = strain * np.column_stack([0.3 * X[:, 0] + 0.5 * X[:, 1], -0.8 * X[:, 1] + 0.2 * X[:, 0]])
    u += 1e-2 * strain * 0.01 * rng.standard_normal(u.shape)
    if body.bb.disc.kind == "axisymmetric":
        u[:, 0] = strain * 0.3 * X[:, 0]
    T = 300.0 + 20.0 * X[:, 1] / 0.02 + rng.uniform(-1, 1, X.shape[0])
    return body.join(u, T)


@pytest.mark.parametrize("kind", ["planar", "axisymmetric"])
@pytest.mark.parametrize("strain", [1e-4, 0.05])  # elastic, plastic (yield strain of the copper is 3.4e-3)
@pytest.mark.parametrize("heating", ["variational", "taylor_quinney"])
def test_tangent_is_the_derivative_of_the_residual_in_every_block(kind, strain, heating):
    body, store = _body(kind, heating)
    z = _trial(body, strain)
    dt = 1e-4
    heat = np.full(store.count, 1e5) if heating == "taylor_quinney" else None
    t0 = body.evaluate(store, z, dt, heat)
    if strain > 0.01:
        assert np.max(t0.update.dp) > 0.0  # the state really is plastic
    k = body.pattern.matrix(t0.data).toarray()
    np.testing.assert_allclose(k, k.T, atol=1e-10 * np.abs(k).max())
    n = body.size
    fd = np.zeros((n, n))
    steps = np.where(np.isin(np.arange(n), body.T_dofs), 1e-4, 1e-9)  # K, m
    for j in range(n):
        e = np.zeros(n)
        e[j] = steps[j]
        rp = body.evaluate(store, z + e, dt, heat, tangent=False).residual
        rm = body.evaluate(store, z - e, dt, heat, tangent=False).residual
        fd[:, j] = (rp - rm) / (2 * steps[j])
    u, t = body.u_dofs.ravel(), body.T_dofs
    for rows, cols, name in ((u, u, "u-u"), (u, t, "u-T"), (t, u, "T-u"), (t, t, "T-T")):
        block, ref = k[np.ix_(rows, cols)], fd[np.ix_(rows, cols)]
        scale = np.abs(ref).max()
        assert scale > 0, name
        err = np.abs(block - ref).max() / scale
        assert err < 2e-5, f"{name}: relative error {err:.2e}"


@pytest.mark.parametrize("kind", ["planar", "axisymmetric"])
def test_residual_is_the_derivative_of_the_potential(kind):
    body, store = _body(kind)
    z = _trial(body, 0.05)
    dt = 1e-4
    r = body.evaluate(store, z, dt, tangent=False).residual
    rng = np.random.default_rng(5)
    direction = rng.standard_normal(body.size)
    direction[body.u_dofs] *= 1e-6  # m
    direction[body.T_dofs] *= 1e-2  # K
    h = 1e-3
    ep = body.evaluate(store, z + h * direction, dt, tangent=False).energy
    em = body.evaluate(store, z - h * direction, dt, tangent=False).energy
    fd = (ep - em) / (2 * h)
    exact = float(r @ direction)
    assert abs(fd - exact) <= 1e-6 * abs(exact)


def test_wrong_coupling_sign_is_detected():
    """The check can fail: flipping the u-T block makes it disagree with the finite differences."""
    body, store = _body("planar")
    z = _trial(body, 0.05)
    dt = 1e-4
    t0 = body.evaluate(store, z, dt)
    res = t0.update
    res.dPdT[:] *= -1.0
    data = body._tangent_data(res, body.weight)
    k = body.pattern.matrix(data).toarray()
    j = int(body.T_dofs[3])
    e = np.zeros(body.size)
    e[j] = 1e-4
    fd = (body.evaluate(store, z + e, dt, tangent=False).residual
          - body.evaluate(store, z - e, dt, tangent=False).residual) / 2e-4
    u = body.u_dofs.ravel()
    assert np.abs(k[u, j] - fd[u]).max() > 0.5 * np.abs(fd[u]).max()


def test_the_test_side_correction_is_refused():
    disc = Discretization.build(rectangle_nodes([0, 0], [1, 1], [3, 3], 0.2, 1))
    bb = BodyBasis.build(disc, 1.8, correction=True)
    with pytest.raises(ValueError, match="one gradient on both sides"):
        CoupledBody(bb, ConstitutiveUpdate(copper_taylor_bar()))
