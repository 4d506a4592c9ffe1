"""Variational update: consistent tangents, symmetry, objectivity, elastic domain."""

import numpy as np
import pytest
from scipy.linalg import expm

from lmesim.geometry.material_points import FieldStore
from lmesim.materials import ConstitutiveUpdate

from .conftest import model_materials, random_rotation

MODELS = list(model_materials())
DT = 1e-3


def _rel(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)


def _state(update, kind, T_prev, rng, m=3):
    """(store, F, T): 'plastic' has a previous plastic state and a large step; 'elastic' is near F = I."""
    store = FieldStore(m)
    update.init_state(store, T_prev)
    if kind == "plastic":
        for i in range(m):
            G = 0.05 * rng.standard_normal((3, 3))
            G = 0.5 * (G + G.T)
            store["Fp"][i] = expm(G - np.trace(G) / 3 * np.eye(3))
        store["p"][:] = rng.uniform(0.02, 0.4, m)
        F = np.eye(3) + 0.03 * rng.standard_normal((m, 3, 3))
    else:
        F = np.eye(3) + 5e-5 * rng.standard_normal((m, 3, 3))
    T = T_prev + rng.uniform(-3.0, 8.0, m)
    return store, F, T


def _temperature(name):
    # the P265GH blends are probed inside their 600 C band (853-893 K)
    return 875.0 if name.startswith("P265GH") else 450.0


@pytest.mark.parametrize("kind", ["elastic", "plastic"])
@pytest.mark.parametrize("name", MODELS)
def test_second_derivatives_match_finite_differences(materials, name, kind):
    update = ConstitutiveUpdate(materials[name])
    rng = np.random.default_rng(abs(hash((name, kind))) % 2**32)
    store, F, T = _state(update, kind, _temperature(name), rng)
    res = update.evaluate(store, F, T, DT)
    assert np.all(res.status == 0)
    if kind == "plastic":
        assert np.all(res.dp > 0)
    hF, hT = 1e-7, 1e-3
    for i in range(store.count):
        A_fd = np.zeros((3, 3, 3, 3))
        P_fd = np.zeros((3, 3))
        for k in range(3):
            for L in range(3):
                Fp, Fm = F.copy(), F.copy()
                Fp[i, k, L] += hF
                Fm[i, k, L] -= hF
                rp, rm = update.evaluate(store, Fp, T, DT), update.evaluate(store, Fm, T, DT)
                A_fd[:, :, k, L] = (rp.P[i] - rm.P[i]) / (2 * hF)
                P_fd[k, L] = (rp.value[i] - rm.value[i]) / (2 * hF)
        Tp, Tm = T.copy(), T.copy()
        Tp[i] += hT
        Tm[i] -= hT
        rp, rm = update.evaluate(store, F, Tp, DT), update.evaluate(store, F, Tm, DT)
        assert _rel(res.P[i], P_fd) < 1e-6, "P = dW/dF"
        assert _rel(res.A[i], A_fd) < 1e-6, "F-F block"
        assert _rel(res.dPdT[i], (rp.P[i] - rm.P[i]) / (2 * hT)) < 1e-6, "F-T block"
        assert _rel(res.dWdT[i], (rp.value[i] - rm.value[i]) / (2 * hT)) < 1e-6, "dW/dT"
        assert _rel(res.d2WdT2[i], (rp.dWdT[i] - rm.dWdT[i]) / (2 * hT)) < 1e-6, "T-T block"
        # the F-T block is one array used for both off-diagonal blocks; F-F symmetric to round-off
        assert _rel(res.A[i], res.A[i].transpose(2, 3, 0, 1)) < 1e-13


@pytest.mark.parametrize("name", MODELS)
def test_superposed_rotation_changes_nothing_it_should_not(materials, name):
    update = ConstitutiveUpdate(materials[name])
    rng = np.random.default_rng(7)
    store, F, T = _state(update, "plastic", _temperature(name), rng)
    R = random_rotation(rng)
    a = update.evaluate(store, F, T, DT)
    b = update.evaluate(store, np.einsum("ij,mjk->mik", R, F), T, DT)
    for field in ("value", "dWdT", "d2WdT2", "p", "rho_eta", "free_energy", "step_dissipation", "dp"):
        np.testing.assert_allclose(getattr(b, field), getattr(a, field), rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(b.Fp, a.Fp, atol=1e-12)  # F^p lives in the reference frame
    np.testing.assert_allclose(b.P, np.einsum("ij,mjK->miK", R, a.P), rtol=1e-10, atol=1e-3)
    np.testing.assert_allclose(b.cauchy(np.einsum("ij,mjk->mik", R, F)),
                               np.einsum("ij,mjk,lk->mil", R, a.cauchy(F), R), rtol=1e-10, atol=1e-3)


@pytest.mark.parametrize("name", [n for n in MODELS if "norton_hoff" not in n])
def test_no_plastic_flow_or_dissipation_inside_the_elastic_domain(materials, name):
    update = ConstitutiveUpdate(materials[name])
    rng = np.random.default_rng(3)
    store, F, T = _state(update, "elastic", _temperature(name), rng)
    res = update.evaluate(store, F, T, DT)
    assert np.all(res.dp == 0.0)
    assert np.all(res.step_dissipation == 0.0)
    np.testing.assert_array_equal(res.Fp, store["Fp"])


def test_norton_hoff_flows_at_any_stress(materials):
    update = ConstitutiveUpdate(materials["norton_hoff"])
    store, F, T = _state(update, "elastic", 450.0, np.random.default_rng(4))
    res = update.evaluate(store, F, T, DT)
    assert np.all(res.dp > 0.0) and np.all(res.step_dissipation > 0.0)


def test_reference_state_is_stress_free_and_thermal_stress_has_the_right_sign(materials):
    mat = materials["linear"]
    update = ConstitutiveUpdate(mat)
    store = FieldStore(2)
    update.init_state(store, mat.reference_temperature_K)
    F = np.broadcast_to(np.eye(3), (2, 3, 3))
    res = update.evaluate(store, F, np.array([mat.reference_temperature_K, mat.reference_temperature_K + 10.0]), DT)
    assert np.abs(res.P[0]).max() < 1e-6
    # heated at fixed shape: pressure 3 kappa alpha dT (compressive), exactly at small strain
    expected = -3.0 * mat.bulk_modulus_Pa * mat.expansion_1_K * 10.0
    np.testing.assert_allclose(np.diag(res.P[1]), expected, rtol=1e-12)
