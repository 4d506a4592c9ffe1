"""Flow-stress laws: energies against their flow stresses, splits, blends, the rate floor."""

import numpy as np
import pytest

from lmesim.materials import FlowStress, preset
from lmesim.materials.checks import probe_temperature

from .conftest import model_materials

LAWS = {name: mat.flow for name, mat in model_materials().items()}



@pytest.mark.parametrize("name", list(LAWS))
def test_energies_integrate_the_flow_stress(name):
    """d(W^p + D)/dp + d psi_v/d pdot = sigma_y: the split adds up to the law (eqs 2.72-2.82)."""
    law = LAWS[name]
    T = probe_temperature(name)
    for p, pdot in ((0.05, 0.3), (0.3, 20.0), (1.0, 2e3)):
        W = law.stored_energy(p, T)
        psi = law.dissipation_potential(pdot, p, T)
        np.testing.assert_allclose(W[1] + psi[1], law.flow_stress(p, pdot, T), rtol=1e-12)
        h = 1e-6 * p
        Wp, Wm = law.stored_energy(p + h, T), law.stored_energy(p - h, T)
        np.testing.assert_allclose(W[1], (Wp[0] - Wm[0]) / (2 * h), rtol=1e-6, atol=1e-3)
        np.testing.assert_allclose(W[2], (Wp[1] - Wm[1]) / (2 * h), rtol=1e-5, atol=1e-3)
        hT = 1e-3
        Tp, Tm = law.stored_energy(p, T + hT), law.stored_energy(p, T - hT)
        np.testing.assert_allclose(W[3], (Tp[0] - Tm[0]) / (2 * hT), rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(W[5], (Tp[3] - Tm[3]) / (2 * hT), rtol=1e-5, atol=1e-6)
        hq = 1e-6 * pdot
        qp, qm = law.dissipation_potential(pdot + hq, p, T), law.dissipation_potential(pdot - hq, p, T)
        np.testing.assert_allclose(psi[1], (qp[0] - qm[0]) / (2 * hq), rtol=1e-6)
        np.testing.assert_allclose(psi[2], (qp[1] - qm[1]) / (2 * hq), rtol=1e-5, atol=1e-9)
        assert psi[0] >= 0.0 and psi[2] >= 0.0  # convex, non-negative dissipation potential


def test_johnson_cook_rate_factor_is_floored_at_the_reference_rate():
    law = preset("P265GH_johnson_cook").flow
    T = 1000.0  # high domain only, C = 0.18, reference rate 0.05 /s
    slow = law.flow_stress(0.2, [1e-6, 1e-3, 0.05], T)
    np.testing.assert_allclose(slow, slow[-1], rtol=1e-14)
    fast = law.flow_stress(0.2, 5.0, T)
    np.testing.assert_allclose(fast / slow[-1], 1 + 0.18 * np.log(100.0), rtol=1e-12)


def test_blend_is_continuous_and_reaches_each_domain_outside_its_band():
    law = preset("P265GH_johnson_cook").flow
    low, high = (FlowStress((d,)) for d in law.domains)
    for T in (600.0, 852.0):
        np.testing.assert_allclose(law.flow_stress(0.1, 1.0, T), low.flow_stress(0.1, 1.0, T), rtol=1e-14)
    for T in (894.0, 1200.0):
        np.testing.assert_allclose(law.flow_stress(0.1, 1.0, T), high.flow_stress(0.1, 1.0, T), rtol=1e-14)
    T = np.linspace(850.0, 896.0, 4601)
    s = law.flow_stress(0.1, 1.0, T)
    away = np.abs(T[:-1] - 873.15) > 0.5
    assert np.abs(np.diff(s))[away].max() < 1e-3 * s.max()  # no jump in the band (the raw jump: 13 %)
    # at 873.15 K the high domain's T*^0.36 has an unbounded slope: continuous, not Lipschitz
    jumps = [abs(law.flow_stress(0.1, 1.0, 873.15 + e) - law.flow_stress(0.1, 1.0, 873.15 - e)) for e in
             (1e-2, 1e-4, 1e-6, 1e-8)]
    assert all(a > b for a, b in zip(jumps, jumps[1:], strict=False)) and jumps[-1] < 1e-3 * s.max()


def test_johnson_cook_reads_the_thesis_table_in_standard_form():
    """Table 5.2 prints p^(1/n) with n = 2.632 and T*^(1/m) with m = 0.714 (low domain)."""
    law = preset("P265GH_johnson_cook").flow.domains[0].law()
    p, T = 0.3, 573.15 + 0.5 * 1200.0
    thesis = (330e6 + 280e6 * p ** (1 / 2.632)) * (1 - 0.5 ** (1 / 0.714))
    np.testing.assert_allclose(law.flow_stress(p, 0.05, T), thesis, rtol=1e-12)


def test_johnson_cook_onset_quintic_joins_the_power_with_value_slope_and_curvature():
    from lmesim.materials.flow_stress import JC_ONSET, JOHNSON_COOK, thermal_factors

    for m in (0.36, 1.1, 1.4, 2.778):
        par = np.zeros(16)
        par[5], par[6], par[7], par[8] = 300.0, 1300.0, m, 1.0
        T_join = 300.0 + JC_ONSET * 1000.0
        below = np.array(thermal_factors(JOHNSON_COOK, par, T_join - 1e-9)[:3])
        above = np.array(thermal_factors(JOHNSON_COOK, par, T_join + 1e-9)[:3])
        np.testing.assert_allclose(below, above, rtol=1e-6)
        at_T0 = thermal_factors(JOHNSON_COOK, par, 300.0 + 1e-12)
        assert abs(at_T0[0] - 1.0) < 1e-12 and abs(at_T0[1]) < 1e-9 and abs(at_T0[2]) < 1e-3
        # monotone softening across the window
        h = [thermal_factors(JOHNSON_COOK, par, 300.0 + x)[0] for x in np.linspace(0.0, 2.0, 201)]
        assert np.all(np.diff(h) <= 0.0)
