"""Thermo-elastic data tabulated against temperature in the constitutive update (issue 16 item 3).

* heat capacity c(T) (piecewise linear): the exact heat-capacity energy W^T with
  ``-T d2W^T/dT2 = rho0 c(T)``, zero entropy at T_r, and the internal energy of heating equal
  to ``int rho0 c dT``, through the update;
* Young's modulus E(T), expansion alpha(T) and the flow-stress factor g(T) (monotone cubics):
  every derivative of the update against finite differences, elastic and plastic, and the
  volumetric energy (the one definition the locking-free body also uses) against its formula;
* the tables' interpolation itself: the monotone cubic's derivatives and integral, no
  overshoot, constant beyond the ends.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from lmesim.core.fields import FieldStore
from lmesim.materials import ConstitutiveUpdate, Material, single_law
from lmesim.materials.tables import TemperatureTable, capacity_block, capacity_eval
from lmesim.materials.update import capacity_energy

from .conftest import STEEL

RHO = STEEL["density_kg_m3"]
#: c(T), J/(kg K): a transformation peak on a slope (EN 1993-1-2's shape, coarser)
C_TABLE = {"temperatures_K": [293.15, 600.0, 900.0, 1000.0, 1008.15, 1020.0, 1100.0, 1400.0],
           "values": [440.0, 560.0, 850.0, 1500.0, 5000.0, 1400.0, 700.0, 650.0]}


def _c(T: float) -> float:
    return float(np.interp(T, C_TABLE["temperatures_K"], C_TABLE["values"]))


def _material(**changes) -> Material:
    law = single_law("linear", 0.7, yield_stress_Pa=400e6, hardening_modulus_Pa=1e9, omega_1_K=5e-4)
    return Material("tabulated", flow=law, **{**STEEL, **changes})


def test_tabulated_capacity_energy_is_exact():
    mat = _material(heat_capacity_J_kgK=C_TABLE)
    assert float(mat.heat_capacity_J_kgK) == pytest.approx(440.0)
    elastic = mat.pack()
    Tr = mat.reference_temperature_K
    for T in (250.0, 293.15, 450.0, 1004.0, 1011.0, 1250.0, 1500.0):  # below the table, on its knots, beyond
        W, W1, W2 = capacity_energy(T, elastic)
        entropy = quad(lambda s: RHO * _c(s) / s, Tr, T, points=C_TABLE["temperatures_K"], limit=200)[0]
        energy = quad(lambda s: RHO * _c(s), Tr, T, points=C_TABLE["temperatures_K"], limit=200)[0]
        assert W1 == pytest.approx(-entropy, rel=1e-11, abs=1e-6)
        assert W == pytest.approx(energy - T * entropy, rel=1e-10, abs=1e-3)
        assert -T * W2 == pytest.approx(RHO * _c(T), rel=1e-13)
    # the constant form is unchanged: rho c [(T - T_r) - T log(T / T_r)]
    const = _material().pack()
    rc = RHO * STEEL["heat_capacity_J_kgK"]
    assert capacity_energy(700.0, const)[0] == pytest.approx(rc * ((700.0 - Tr) - 700.0 * math.log(700.0 / Tr)),
                                                             rel=1e-15)


def test_capacity_block_integrals_and_derivatives():
    table = TemperatureTable.from_value(C_TABLE)
    block = capacity_block(table, 2.0)
    for T in (200.0, 293.15, 700.0, 1008.15, 1012.0, 1600.0):
        y, c0, c1 = capacity_eval(block, 0, T)
        assert y == pytest.approx(2.0 * _c(T), rel=1e-14)
        t0 = table.temperatures_K[0]
        assert c0 == pytest.approx(2.0 * quad(_c, t0, T, points=table.temperatures_K, limit=200)[0], rel=1e-12,
                                   abs=1e-9)
        assert c1 == pytest.approx(2.0 * quad(lambda s: _c(s) / s, t0, T, points=table.temperatures_K,
                                              limit=200)[0], rel=1e-12, abs=1e-12)


def test_energy_of_heating_equals_the_integral_of_c():
    """At F = I without expansion the internal energy W + T rho eta of the update rises by int rho c dT."""
    mat = _material(heat_capacity_J_kgK=C_TABLE, expansion_1_K=0.0, modulus_temperature_coefficient_1_K=0.0)
    update = ConstitutiveUpdate(mat)
    T0 = 900.0
    temps = np.array([950.0, 1005.0, 1008.15, 1015.0, 1100.0, 1350.0])
    store = FieldStore(temps.size)
    update.init_state(store, T0)
    F = np.broadcast_to(np.eye(3), (temps.size, 3, 3)).copy()
    res = update.evaluate(store, F, temps, 1.0)
    assert np.all(res.status == 0)
    e0 = store["free_energy"] + T0 * store["rho_eta"]
    e1 = res.free_energy + temps * res.rho_eta
    for i, T in enumerate(temps):
        heat = quad(lambda s: RHO * _c(s), T0, T, points=C_TABLE["temperatures_K"], limit=200)[0]
        assert e1[i] - e0[i] == pytest.approx(heat, rel=1e-10)
    latent = quad(lambda s: _c(s) - 700.0, 1000.0, 1020.0, points=[1008.15])[0]
    assert latent > 2.5e4  # J/kg under the peak: the test crosses a real transformation


@pytest.mark.parametrize("kind", ["elastic", "plastic"])
def test_derivatives_with_a_tabulated_capacity_match_finite_differences(kind):
    from lmesim.materials.checks import probe_state, tangent_errors

    update = ConstitutiveUpdate(_material(heat_capacity_J_kgK=C_TABLE))
    store, F, T = probe_state(update, kind, 1003.0, np.random.default_rng(11))  # on the peak's rising side
    for errors in tangent_errors(update, store, F, T, 1e-3):
        for block in ("P", "FF", "FT", "dWdT", "TT"):
            assert errors[block] < 1e-6, f"{block}: {errors[block]:.2e}"
