"""Conduction term of the potential: Fourier flux, derivatives and the heat equation limit."""

import numpy as np

from lmesim.materials.conduction import conduction_terms

from .conftest import random_rotation


def test_derivatives_match_finite_differences_and_flux_is_fourier():
    rng = np.random.default_rng(0)
    m = 4
    F = np.eye(3) + 0.2 * rng.standard_normal((m, 3, 3))
    F[np.linalg.det(F) < 0] *= -1
    g = 1e3 * rng.standard_normal((m, 3))
    Tn = rng.uniform(300, 900, m)
    t = conduction_terms(g, F, Tn, 45.0, 0.1)
    h = 1e-3
    for j in range(3):
        gp, gm = g.copy(), g.copy()
        gp[:, j] += h
        gm[:, j] -= h
        tp, tm = conduction_terms(gp, F, Tn, 45.0, 0.1), conduction_terms(gm, F, Tn, 45.0, 0.1)
        np.testing.assert_allclose(t.gradient[:, j], (tp.value - tm.value) / (2 * h), rtol=1e-8)
        np.testing.assert_allclose(t.block[:, :, j], (tp.gradient - tm.gradient) / (2 * h), rtol=1e-8, atol=1e-12)
    # the pulled-back flux is the spatial Fourier flux q = -k grad_x T = -k F^-T grad0 T
    q = -45.0 * np.einsum("mji,mj->mi", np.linalg.inv(F), g)
    H_expected = np.linalg.det(F)[:, None] * np.einsum("mij,mj->mi", np.linalg.inv(F), q)
    np.testing.assert_allclose(t.flux, H_expected, rtol=1e-10)
    # the conduction block is negative definite (the potential is a maximum in T)
    assert np.all(np.linalg.eigvalsh(t.block) < 0)


def test_flux_is_objective_and_identity_at_rest():
    rng = np.random.default_rng(1)
    F = np.eye(3) + 0.1 * rng.standard_normal((2, 3, 3))
    g = rng.standard_normal((2, 3))
    R = random_rotation(rng)
    a = conduction_terms(g, F, np.full(2, 400.0), 10.0, 1.0)
    b = conduction_terms(g, np.einsum("ij,mjk->mik", R, F), np.full(2, 400.0), 10.0, 1.0)
    np.testing.assert_allclose(a.flux, b.flux, rtol=1e-12)
    rest = conduction_terms(g, np.broadcast_to(np.eye(3), (2, 3, 3)), np.full(2, 400.0), 10.0, 1.0)
    np.testing.assert_allclose(rest.flux, -10.0 * g, rtol=1e-14)


def test_the_update_returns_the_conduction_term_of_the_pointwise_potential():
    from lmesim.core.fields import FieldStore
    from lmesim.materials import ConstitutiveUpdate, preset

    mat = preset("P265GH_johnson_cook")
    update = ConstitutiveUpdate(mat)
    store = FieldStore(2)
    update.init_state(store, 500.0)
    g = np.array([[1e4, 0.0, 0.0], [0.0, -2e3, 0.0]])
    res = update.evaluate(store, np.broadcast_to(np.eye(3), (2, 3, 3)), np.full(2, 500.0), 0.1, grad_T=g)
    np.testing.assert_allclose(res.conduction.flux, -mat.conductivity_W_mK * g, rtol=1e-14)
    assert update.evaluate(store, np.broadcast_to(np.eye(3), (2, 3, 3)), np.full(2, 500.0), 0.1).conduction is None


def test_the_update_keeps_the_start_conductivity_only_while_the_step_start_is_unchanged():
    """ConstitutiveUpdate computes k(T_n) J C^-1 once a step; after the store's F_prev or T_prev
    change in place (a commit), the conduction terms are those of the new start, as
    conduction_terms gives them."""
    from lmesim.core.fields import FieldStore
    from lmesim.materials import ConstitutiveUpdate, preset

    update = ConstitutiveUpdate(preset("P265GH_johnson_cook_tables"))
    store = FieldStore(3)
    update.init_state(store, 600.0)
    rng = np.random.default_rng(4)
    F = np.eye(3) + 0.01 * rng.standard_normal((3, 3, 3))
    g = np.zeros((3, 3))
    g[:, :2] = rng.standard_normal((3, 2)) * 1e4
    first = update.evaluate(store, F, np.full(3, 601.0), 0.1, g).conduction
    store["F_prev"][:] = F  # committed in place: same arrays, new contents
    store["T_prev"][:] = [650.0, 700.0, 750.0]
    second = update.evaluate(store, F, np.full(3, 601.0), 0.1, g).conduction
    k = update.material.conductivity_W_mK
    expected = conduction_terms(g, store["F_prev"], store["T_prev"], k, 0.1)
    np.testing.assert_allclose(second.block, expected.block, rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(second.value, expected.value, rtol=1e-14, atol=0.0)
    assert np.abs(second.block - first.block).max() > 1e-3 * np.abs(first.block).max()
