"""Classic Taylor-Quinney heating (``Material.heating = "taylor_quinney"``) against the variational split.

Classic form (explicit codes): heat = beta_TQ * tau_Mises * dp, the whole plastic work of the
step. Variational form: heat = beta * (rate-independent work) + (rate work). The expected
values are computed from the recorded stress and plastic-strain histories with typed
constants, or from the laws typed from their sources.
"""

import dataclasses
import math
import zlib

import numpy as np
import pytest

from lmesim.core.fields import FieldStore
from lmesim.materials import ConstitutiveUpdate, Material, MaterialError, preset, single_law
from lmesim.materials.checks import probe_state, reference_materials, tangent_errors
from lmesim.materials.driver import Loading, run_material_point

RHO, C_P = 7850.0, 470.0
RHO_C = RHO * C_P
NO_EXPANSION = dict(density_kg_m3=RHO, young_Pa=200e9, poisson=0.29, heat_capacity_J_kgK=C_P,
                    conductivity_W_mK=52.0)
T0 = 293.15
S0, H = 300e6, 800e6


def _linear(beta=1.0):
    return single_law("linear", beta, yield_stress_Pa=S0, hardening_modulus_Pa=H)


def _table_4_3(beta):
    """Table 4.3's law, (360 MPa + 280 MPa p)(1 + 0.05 ln(pdot / 0.05 /s)), with the given fraction."""
    flow = preset("P265GH_table_4_3").flow
    return dataclasses.replace(flow, domains=tuple(dataclasses.replace(d, dissipated_fraction=beta)
                                                    for d in flow.domains))


def _tq(law, beta_tq=0.9):
    return Material("tq", flow=law, heating="taylor_quinney", taylor_quinney_coefficient=beta_tq, **NO_EXPANSION)


def _adiabatic(mat, rate, end_strain=0.5, steps=600):
    hist = run_material_point(mat, Loading("uniaxial_strain_rate", "adiabatic", lambda t: T0, rate=lambda t: rate),
                              end_strain / rate, end_strain / rate / steps)
    assert hist.status == "completed", hist.message
    return hist


def _work_increments(hist):
    """tau_Mises dp per step from the recorded histories (Kirchhoff Mises at the end of each step)."""
    return hist["mises_kirchhoff_Pa"][1:] * np.diff(hist["p"])


# ------------------------------------------------------------------------------------------ options

def test_defaults_are_variational_heating_and_the_classic_coefficient():
    mat = Material("m", flow=_linear(), **NO_EXPANSION)
    assert mat.heating == "variational" and mat.taylor_quinney_coefficient == 0.9
    assert not ConstitutiveUpdate(mat).explicit_heating
    assert ConstitutiveUpdate(_tq(_linear())).explicit_heating


@pytest.mark.parametrize(("options", "named"), [
    (dict(heating="classic"), "heating"),
    (dict(taylor_quinney_coefficient=1.2), "taylor_quinney_coefficient"),
    (dict(taylor_quinney_coefficient=-0.1), "taylor_quinney_coefficient"),
    (dict(taylor_quinney_coefficient=math.nan), "taylor_quinney_coefficient"),
    (dict(taylor_quinney_coefficient="0.9"), "taylor_quinney_coefficient"),
])
def test_bad_heating_options_are_refused_naming_the_parameter(options, named):
    with pytest.raises(MaterialError, match=named):
        Material("m", flow=_linear(), **options, **NO_EXPANSION)


def test_taylor_quinney_needs_a_fully_dissipative_law():
    with pytest.raises(MaterialError, match="dissipated_fraction = 0.9 must be 1 with heating = 'taylor_quinney'"):
        _tq(_linear(0.9))
    for beta in (0.0, 1.0):  # the bounds are allowed
        _tq(_linear(), beta)


# --------------------------------------------------------------------------------- adiabatic heating

def test_adiabatic_temperature_rise_is_beta_times_the_plastic_work():
    beta = 0.9
    hist = _adiabatic(_tq(_linear(), beta), rate=1.0)
    T = hist["T_K"]
    work = _work_increments(hist)
    assert hist["p"][-1] > 0.45
    # the discrete heat equation, rho0 c T_n log(T_{n+1} / T_n) = beta tau_Mises dp, replayed
    replay = [T0]
    for w in work:
        replay.append(replay[-1] * math.exp(beta * w / (RHO_C * replay[-1])))
    np.testing.assert_allclose(T - T0, np.array(replay) - T0, rtol=1e-9, atol=1e-9)
    # rho0 c dT = beta sigma_eq dp integrated: the time discretisation is first order (dT / 2T per step)
    rise = T[-1] - T0
    assert abs(rise / (beta * work.sum() / RHO_C) - 1.0) < 5e-4
    p = hist["p"][-1]
    assert abs(rise / (beta * (S0 * p + 0.5 * H * p * p) / RHO_C) - 1.0) < 1e-3
    # the energy columns: heat = beta W, stored (cold work) = (1 - beta) W
    cum = np.concatenate([[0.0], np.cumsum(work)])
    np.testing.assert_allclose(hist["plastic_work_J_m3"], cum, rtol=1e-9, atol=1e-3)
    np.testing.assert_allclose(hist["dissipated_J_m3"], beta * hist["plastic_work_J_m3"], rtol=1e-12)
    np.testing.assert_allclose(hist["stored_J_m3"], (1 - beta) * hist["plastic_work_J_m3"], rtol=1e-9, atol=1e-3)


@pytest.mark.parametrize("beta", [0.0, 0.5])
def test_the_coefficient_scales_the_heating(beta):
    hist = _adiabatic(_tq(_linear(), beta), rate=1.0, end_strain=0.2, steps=200)
    rise = hist["T_K"][-1] - T0
    if beta == 0.0:
        assert rise == 0.0
    else:
        assert abs(rise / (beta * _work_increments(hist).sum() / RHO_C) - 1.0) < 5e-4


def test_rate_independent_law_heats_alike_in_both_forms():
    """beta 0.9 of the plastic work either way: the variational split (dissipated_fraction 0.9) and
    the classic coefficient 0.9 agree when the law has no rate part."""
    var = _adiabatic(Material("var", flow=_linear(0.9), **NO_EXPANSION), rate=1.0)
    tq = _adiabatic(_tq(_linear(), 0.9), rate=1.0)
    rise_var, rise_tq = var["T_K"][-1] - T0, tq["T_K"][-1] - T0
    assert rise_tq > 55.0
    assert abs(rise_var / rise_tq - 1.0) < 1e-3
    np.testing.assert_allclose(var["stress_xx_Pa"], tq["stress_xx_Pa"], rtol=1e-3)


def test_rate_dependent_law_heats_more_with_the_variational_split():
    """Table 4.3's Johnson-Cook law at 100 /s (rate factor 1 + 0.05 ln 2000 = 1.38): the variational
    split dissipates all of the rate work, the classic form 90 % of it. Difference:
    0.1 int (360 MPa + 280 MPa p) 0.05 ln(pdot / 0.05) dp / (rho0 c)."""
    rate = 100.0
    var = _adiabatic(Material("var", flow=_table_4_3(0.9), **NO_EXPANSION), rate)
    tq = _adiabatic(_tq(_table_4_3(1.0), 0.9), rate)
    rise_var, rise_tq = var["T_K"][-1] - T0, tq["T_K"][-1] - T0
    assert abs(rise_tq / (0.9 * _work_increments(tq).sum() / RHO_C) - 1.0) < 5e-4
    # typed law along the recorded path: rate-independent and rate parts
    p, dp = var["p"][1:], np.diff(var["p"])
    g = 360e6 + 280e6 * p
    rate_part = g * 0.05 * np.log(np.maximum(var["pdot_1_s"][1:] / 0.05, 1.0))
    assert abs(rise_var / (np.sum((0.9 * g + rate_part) * dp) / RHO_C) - 1.0) < 1e-3
    expected_gap = 0.1 * np.sum(rate_part * dp) / RHO_C
    assert expected_gap > 2.0  # K: a 3 % difference, not round-off
    assert abs((rise_var - rise_tq) / expected_gap - 1.0) < 0.015
    # same stress-strain curve: only the heating differs
    np.testing.assert_allclose(var["stress_xx_Pa"], tq["stress_xx_Pa"], rtol=2e-3)


def test_purely_dissipative_norton_hoff_heats_a_tenth_less_with_the_classic_form():
    law = single_law("norton_hoff", 1.0, A_Pa=100e6, m=0.2, reference_strain_rate_1_s=1e-3, n=0.1, p0=1e-3)
    var = _adiabatic(Material("var", flow=law, **NO_EXPANSION), 10.0)
    tq = _adiabatic(_tq(law, 0.9), 10.0)
    ratio = (tq["T_K"][-1] - T0) / (var["T_K"][-1] - T0)
    assert abs(ratio - 0.9) < 3e-3


# ---------------------------------------------------------------------------------- update / state

def test_heat_source_of_the_update_and_the_lagged_rate_in_the_store():
    mat = _tq(_table_4_3(1.0), 0.9)
    update = ConstitutiveUpdate(mat)
    store = FieldStore(2)
    update.init_state(store, T0)
    F = np.broadcast_to(np.diag([1.004, 0.998, 0.998]), (2, 3, 3)).copy()
    F[1] = np.diag([1.0005, 1.0, 1.0])  # elastic point
    dt = 1e-3
    res = update.evaluate(store, F, np.array([T0, T0]), dt)
    assert res.dp[0] > 0.0 and res.dp[1] == 0.0
    np.testing.assert_allclose(res.plastic_work, res.mises_kirchhoff * res.dp, rtol=1e-15)
    np.testing.assert_allclose(res.heat_source, 0.9 * res.mises_kirchhoff * res.dp, rtol=1e-15)
    assert res.heat_source[1] == 0.0
    # the thermal residual holds no plastic heat: at T = T_n only the (zero, alpha = 0) thermo-elastic part
    assert abs(res.dWdT[0]) < 1e-9 * RHO_C / T0
    update.commit(store, F, np.array([T0, T0]), res)
    np.testing.assert_allclose(store["heat_rate"], res.heat_source / dt, rtol=1e-15)
    np.testing.assert_allclose(store["dissipation"], res.heat_source, rtol=1e-15)
    # variational heating: the heat source is the dissipation, inside dW/dT
    var = ConstitutiveUpdate(Material("var", flow=_table_4_3(1.0), **NO_EXPANSION))
    vstore = FieldStore(2)
    var.init_state(vstore, T0)
    vres = var.evaluate(vstore, F, np.array([T0, T0]), dt)
    np.testing.assert_array_equal(vres.heat_source, vres.step_dissipation)
    np.testing.assert_allclose(vres.dWdT[0], vres.step_dissipation[0] / T0, rtol=1e-9)
    # at T = T_n both forms give the same mechanical step
    np.testing.assert_allclose(res.P, vres.P, rtol=1e-12, atol=1e-3)
    np.testing.assert_allclose(res.dp, vres.dp, rtol=1e-12)


@pytest.mark.parametrize("name", ["power_law", "johnson_cook", "zerilli_armstrong", "norton_hoff"])
def test_classic_heating_potential_keeps_exact_symmetric_tangents(name):
    base = reference_materials()[name]
    flow = dataclasses.replace(base.flow, domains=tuple(dataclasses.replace(d, dissipated_fraction=1.0)
                                                        for d in base.flow.domains))
    mat = dataclasses.replace(base, flow=flow, heating="taylor_quinney")
    update = ConstitutiveUpdate(mat)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    store, F, T = probe_state(update, "plastic", 450.0, rng)
    assert np.all(update.evaluate(store, F, T, 1e-3).dp > 0)
    for errors in tangent_errors(update, store, F, T, 1e-3):
        for block in ("P", "FF", "FT", "dWdT", "TT"):
            assert errors[block] < 1e-6, f"{block}: {errors[block]:.2e}"
        assert errors["symmetry"] < 1e-13
