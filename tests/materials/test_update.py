"""Variational update: consistent tangents, symmetry, objectivity, elastic domain."""

import zlib

import numpy as np
import pytest

from lmesim.core.fields import FieldStore
from lmesim.materials import ConstitutiveUpdate
from lmesim.materials.checks import probe_state, probe_temperature, tangent_errors

from .conftest import model_materials, random_rotation

MODELS = list(model_materials())
DT = 1e-3



@pytest.mark.parametrize("kind", ["elastic", "plastic"])
@pytest.mark.parametrize("name", MODELS)
def test_second_derivatives_match_finite_differences(materials, name, kind):
    update = ConstitutiveUpdate(materials[name])
    rng = np.random.default_rng(zlib.crc32(f"{name}:{kind}".encode()))
    store, F, T = probe_state(update, kind, probe_temperature(name), rng)
    res = update.evaluate(store, F, T, DT)
    assert np.all(res.status == 0)
    if kind == "plastic":
        assert np.all(res.dp > 0)
    for errors in tangent_errors(update, store, F, T, DT):
        for block in ("P", "FF", "FT", "dWdT", "TT"):
            assert errors[block] < 1e-6, f"{block}: {errors[block]:.2e}"
        # the F-T block is one array used for both off-diagonal blocks; F-F symmetric to round-off
        assert errors["symmetry"] < 1e-13


@pytest.mark.parametrize("name", MODELS)
def test_superposed_rotation_changes_nothing_it_should_not(materials, name):
    update = ConstitutiveUpdate(materials[name])
    rng = np.random.default_rng(7)
    store, F, T = probe_state(update, "plastic", probe_temperature(name), rng)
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
    store, F, T = probe_state(update, "elastic", probe_temperature(name), rng)
    res = update.evaluate(store, F, T, DT)
    assert np.all(res.dp == 0.0)
    assert np.all(res.step_dissipation == 0.0)
    np.testing.assert_array_equal(res.Fp, store["Fp"])


def test_norton_hoff_flows_at_any_stress(materials):
    update = ConstitutiveUpdate(materials["norton_hoff"])
    store, F, T = probe_state(update, "elastic", 450.0, np.random.default_rng(4))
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


def test_parallel_and_serial_kernels_agree_and_state_lives_on_the_material_points(materials):
    from lmesim.geometry.material_points import MaterialPoints
    from lmesim.materials.state import PARALLEL_THRESHOLD

    m = PARALLEL_THRESHOLD + 44
    update = ConstitutiveUpdate(materials["P265GH_johnson_cook"])
    points = MaterialPoints(np.zeros((m, 2)), np.ones(m), np.ones(m), np.zeros(m, dtype=np.int64))
    update.init_state(points, 600.0)
    rng = np.random.default_rng(5)
    F = np.eye(3) + 0.02 * rng.standard_normal((m, 3, 3))
    T = rng.uniform(590.0, 620.0, m)
    many = update.evaluate(points, F, T, DT)
    few = FieldStore(1)
    update.init_state(few, 600.0)
    for i in (0, 17, m - 1):
        one = update.evaluate(few, F[i : i + 1], T[i : i + 1], DT)
        np.testing.assert_array_equal(one.A[0], many.A[i])
        np.testing.assert_array_equal(one.value[0], many.value[i])
    update.commit(points, F, T, many)
    np.testing.assert_array_equal(points["p"], many.p)
    np.testing.assert_array_equal(points["T_prev"], T)
    assert {"Fp", "p", "rho_eta", "free_energy", "F_prev", "T_prev", "dissipation"} <= set(points)


def test_tangents_inside_the_c2_onset_window_of_johnson_cook(materials):
    """0.9 K above T0 = 873.15 K of P265GH's high domain, where T*^0.36 is replaced by its C2 quintic."""
    update = ConstitutiveUpdate(materials["P265GH_johnson_cook"])
    store, F, _ = probe_state(update, "plastic", 873.4, np.random.default_rng(8))
    T = np.array([873.3, 873.6, 873.9])
    for errors in tangent_errors(update, store, F, T, DT, h_T=1e-4):
        for block in ("P", "FF", "FT", "dWdT", "TT"):
            assert errors[block] < 1e-6, f"{block}: {errors[block]:.2e}"
