"""The P265GH presets with tables of temperature (issue 16 item 3), against their sources typed here.

EN 1993-1-2:2005 section 3.4 (carbon steel, theta in deg C): thermal elongation (3.1a)
``1.2e-5 theta + 0.4e-8 theta^2 - 2.416e-4`` (20-750), ``1.1e-2`` (750-860), ``2e-5 theta - 6.2e-3``
(860-1200); specific heat (3.2) ``425 + 0.773 theta - 1.69e-3 theta^2 + 2.22e-6 theta^3`` (20-600),
``666 + 13002 / (738 - theta)`` (600-735), ``545 + 17820 / (theta - 731)`` (735-900), 650 (900-1200);
conductivity (3.3) ``54 - 3.33e-2 theta`` (20-800), 27.3 (800-1200). ASME II-D Table TM-1, carbon
steels C <= 0.30 %, E in GPa at 21, 93, ..., 593 C: 203.4 198.6 195.1 191.0 188.2 184.1 175.8 166.9
154.4 140.7 124.1.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from lmesim.core.fields import FieldStore
from lmesim.materials import ConstitutiveUpdate, preset
from lmesim.materials.checks import probe_state, tangent_errors
from lmesim.materials.tables import table_of

K = 273.15


def ec3_c(th: float) -> float:
    if th < 600:
        return 425 + 0.773 * th - 1.69e-3 * th**2 + 2.22e-6 * th**3
    if th < 735:
        return 666 + 13002 / (738 - th)
    if th < 900:
        return 545 + 17820 / (th - 731)
    return 650.0


def ec3_elongation(th: float) -> float:
    if th < 750:
        return 1.2e-5 * th + 0.4e-8 * th**2 - 2.416e-4
    if th <= 860:
        return 1.1e-2
    return 2e-5 * th - 6.2e-3


ASME_C = [21, 93, 149, 204, 260, 316, 371, 427, 482, 538, 593]
ASME_GPA = [203.4, 198.6, 195.1, 191.0, 188.2, 184.1, 175.8, 166.9, 154.4, 140.7, 124.1]


@pytest.mark.parametrize("name, base", [("P265GH_johnson_cook_tables", "P265GH_johnson_cook"),
                                        ("P265GH_norton_hoff_tables", "P265GH_norton_hoff")])
def test_tabulated_presets_keep_the_flow_law_and_follow_their_sources(name, base):
    mat, ref = preset(name), preset(base)
    assert mat.flow == ref.flow and mat.density_kg_m3 == ref.density_kg_m3 and mat.poisson == ref.poisson
    assert "EN 1993-1-2" in mat.source and "ASME" in mat.source and mat.source.startswith(ref.source.split(",")[0])
    # conductivity: EN 1993-1-2 eq. 3.3 (linear to 800 C: exact on the table's two pieces, 0.06 W/(m K) at 800 C)
    for th in (20, 300, 600, 790, 900, 1150):
        k_ec3 = 54 - 3.33e-2 * th if th < 800 else 27.3
        assert float(mat.conductivity_at(th + K)) == pytest.approx(k_ec3, abs=0.07)
    # heat capacity: the curve at every knot, its enthalpy within 0.5 % over 20-1200 C, 1.3 % over the peak
    cap = table_of(mat.heat_capacity_J_kgK)
    for T, c in zip(cap.temperatures_K, cap.values, strict=True):
        assert c == pytest.approx(ec3_c(T - K), rel=1e-12)
    assert max(cap.values) == pytest.approx(5000.0) and cap.temperatures_K[int(np.argmax(cap.values))] == 735 + K
    whole = quad(ec3_c, 20, 1200, points=[600, 735, 900], limit=400)[0]
    peak = quad(ec3_c, 600, 900, points=[735], limit=400)[0]
    table = lambda a, b: quad(lambda T: float(cap(T)), a + K, b + K, points=cap.temperatures_K, limit=400)[0]  # noqa
    assert abs(table(20, 1200) / whole - 1) < 5e-3 and abs(table(600, 900) / peak - 1) < 1.3e-2
    assert float(mat.heat_capacity_J_kgK) == pytest.approx(ec3_c(20.0), rel=1e-12)  # the number: c(T_r = 20 C)
    # expansion: the thermal strain from 20 C is EN 1993-1-2's elongation (plateau 750-860 C included) outside
    # the 20 K ramps at the plateau's ends; inside them it departs by at most the ramp's half area,
    # 0.1 x 20 K x 2e-5 (a smoothstep's integral to its midpoint is 3/32 of the step)
    eps0 = ec3_elongation(20.0)
    for th in (100, 400, 700, 735, 765, 800, 845, 875, 1000, 1200):
        assert float(mat.thermal_strain(th + K)) == pytest.approx(ec3_elongation(th) - eps0, abs=3e-5)
    for th in (750, 860):
        assert float(mat.thermal_strain(th + K)) == pytest.approx(ec3_elongation(th) - eps0, abs=3e-5 + 4e-5)
    # E: ASME TM-1 scaled to Table 4.3's 200 GPa at 21 C, then falling to 9 GPa at 1100 C and held
    for th, e in zip(ASME_C, ASME_GPA, strict=True):
        assert float(mat.modulus_factor(th + K)) * 200e9 == pytest.approx(e / 203.4 * 200e9, rel=1e-12)
    assert float(mat.young_Pa) == 200e9 == ref.young_Pa
    E = mat.modulus_factor(np.array([700, 900, 1100, 1300]) + K) * 200e9
    np.testing.assert_allclose(E, np.array([0.13, 0.0675, 0.0225, 0.0225]) / 0.31 * 124.1 / 203.4 * 200e9,
                               rtol=1e-12)
    T = np.linspace(250.0, 1800.0, 3101)
    assert np.all(np.diff(mat.modulus_factor(T)) <= 1e-15)  # monotone: the cubic does not overshoot


@pytest.mark.parametrize("T_prev", [700.0, 1005.0, 1300.0])
def test_tabulated_preset_tangents_match_finite_differences(T_prev):
    """Across the peak of c and the dip of alpha (1005 K) and where E is 20 % of its value (1300 K)."""
    update = ConstitutiveUpdate(preset("P265GH_johnson_cook_tables", dissipated_fraction=0.7))
    store, F, T = probe_state(update, "plastic", T_prev, np.random.default_rng(41))
    assert np.all(update.evaluate(store, F, T, 1e-3).status == 0)
    for errors in tangent_errors(update, store, F, T, 1e-3):
        for block in ("P", "FF", "FT", "dWdT", "TT"):
            assert errors[block] < 1e-6, f"{block}: {errors[block]:.2e}"


@pytest.mark.parametrize("name", ["P265GH_johnson_cook_tables", "P265GH_norton_hoff_tables"])
def test_tabulated_presets_stay_concave_in_temperature_under_pressure(name):
    """d2W/dT2 < 0 (a positive heat capacity at fixed strain) at every temperature of 20-1200 C under
    volumetric elastic strains of +-1 % (pressures up to 315 MPa at 750 C): the expansion steps of the
    plateau are not so steep that 3 p alpha' beats -rho c / T. With the plateau's ends as 5 K ramps this
    fails: at 860 C under -1 % (d2W/dT2 = -496 J/(m^3 K^2), above the -1e3 asked) with the
    completed-square volumetric energy, at 750 C (+483, convex) with the thesis's form, with which a weld
    cooling through 750 C stalled."""
    mat = preset(name)
    update = ConstitutiveUpdate(mat)
    T = np.arange(20.0, 1200.0, 0.25) + K
    free = np.array([float(mat.thermal_strain(t)) for t in T])  # from T_sf = T_r: the stress-free stretch
    for strain in (-1e-2, -5e-3, 0.0, 5e-3, 1e-2):
        store = FieldStore(T.size)
        update.init_state(store, 293.15)
        store["T_prev"][:] = T
        F = np.exp(free + strain / 3)[:, None, None] * np.eye(3)[None]
        res = update.evaluate(store, F, T.copy(), 1e-3)
        assert np.all(res.status == 0)
        worst = int(np.argmax(res.d2WdT2))
        # the capacity alone gives -rho c / T <= -3.8e3 here: keep at least 1/4 of it at the worst point
        assert res.d2WdT2[worst] < -1e3, (strain, T[worst] - K, res.d2WdT2[worst])
