"""A conductivity tabulated against temperature (issue 16 item 3).

* the conduction term takes ``k(T_n)`` at each point (lagged: quadratic in the gradient,
  symmetric block), the material keeps the table and reads ``k(T_r)`` as its number;
* a steady slab with ``k = a + b T`` between two held temperatures, run to its steady state
  through the coupled analysis, against the closed form of the Kirchhoff transform:
  ``Phi(T) = int k dT = a T + b T^2 / 2`` is linear in x, ``T(x) = (-a + sqrt(a^2 + 2 b Phi(x))) / b``.

The coupled thermal equation carries the lagged entropy production of conduction,
``dt k grad T_n . grad T_n / T_n``, which must use the same ``k(T_n)`` as the conduction term
(materials/conduction.py): ``CoupledBody.conduction_entropy_heat`` calls
:func:`lmesim.materials.conduction.entropy_heat`; with the material's number ``k(T_r)`` in its
place the slab's steady state was 10 K off.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lmesim.app.runner import prepare
from lmesim.io.case import load_case
from lmesim.materials import MaterialError, preset
from lmesim.materials.conduction import conduction_terms, conductivity_at, entropy_heat
from lmesim.materials.tables import Tabulated, TemperatureTable

K_TABLE = {"temperatures_K": [250.0, 750.0], "values": [30.0, 60.0]}  # k = 15 + 0.06 T, W/(m K)
A, B = 15.0, 0.06
L, T1, T2 = 0.02, 300.0, 700.0


def test_material_keeps_the_table_and_reads_k_at_the_reference_temperature():
    base = preset("P265GH_table_4_3")
    mat = dataclasses.replace(base, conductivity_W_mK=K_TABLE)
    assert isinstance(mat.conductivity_W_mK, Tabulated)
    assert float(mat.conductivity_W_mK) == pytest.approx(A + B * 293.15, rel=1e-14)
    np.testing.assert_allclose(mat.conductivity_at([250.0, 500.0, 800.0]), [30.0, 45.0, 60.0])
    np.testing.assert_allclose(base.conductivity_at([300.0, 900.0]), [52.0, 52.0])
    again = dataclasses.replace(mat, reference_temperature_K=500.0)  # the number follows T_r, the table stays
    assert float(again.conductivity_W_mK) == pytest.approx(45.0) and again.conductivity_W_mK.table == \
        mat.conductivity_W_mK.table
    assert mat.conductivity_W_mK != float(mat.conductivity_W_mK)  # a table is not a constant
    for bad, why in (({"temperatures_K": [300.0, 300.0], "values": [1.0, 2.0]}, "increase strictly"),
                     ({"temperatures_K": [300.0, 400.0], "values": [1.0]}, "differ in length"),
                     ({"temperatures_K": [300.0, 400.0], "values": [1.0, -2.0]}, "> 0"),
                     ({"temperatures_K": [], "values": []}, "at least two"),
                     ({"temperatures_K": [300.0, 400.0]}, "exactly the keys")):
        with pytest.raises(MaterialError, match=f"conductivity_W_mK: .*{why}"):
            dataclasses.replace(base, conductivity_W_mK=bad)


def test_conduction_term_uses_k_at_the_step_start_temperature():
    table = Tabulated(TemperatureTable.from_value(K_TABLE), 293.15)
    rng = np.random.default_rng(0)
    m = 4
    F_n = np.eye(3) + 0.05 * rng.standard_normal((m, 3, 3))
    T_n = np.array([280.0, 400.0, 610.0, 800.0])
    g = rng.standard_normal((m, 3)) * 1e3
    dt = 0.1
    got = conduction_terms(g, F_n, T_n, table, dt)
    k = conductivity_at(table, T_n)
    np.testing.assert_allclose(k, [31.8, 39.0, 51.6, 60.0])  # linear pieces, constant beyond the ends
    ref = conduction_terms(g, F_n, T_n, k, dt)  # the same with k(T_n) given per point
    for name in ("value", "gradient", "flux", "block"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name))
    # the value is quadratic in the trial gradient and the block its symmetric Hessian: k does not follow T
    np.testing.assert_allclose(got.value, 0.5 * np.einsum("mi,mij,mj->m", g, got.block, g), rtol=1e-12)
    np.testing.assert_allclose(got.block, np.transpose(got.block, (0, 2, 1)), rtol=1e-14)
    heat = entropy_heat(g, F_n, T_n, table, dt)
    np.testing.assert_allclose(heat, -np.einsum("mi,mi->m", g, got.gradient), rtol=1e-12)


CASE = f"""
[case]
name = "slab k(T)"
analysis = "thermomechanical"

[geometry]
shape = "rectangle"
size_m = [{L}, 0.004]
divisions = [{{n}}, 2]

[material]
name = "k(T)"
density_kg_m3 = 7850.0
young_Pa = 2e11
poisson = 0.3
heat_capacity_J_kgK = 470.0
conductivity_W_mK = {{{{temperatures_K = [250.0, 750.0], values = [30.0, 60.0]}}}}

[[material.flow_stress]]
model = "linear"
yield_stress_Pa = 1e12

[initial]
temperature_K = 500.0

[time]
end_s = 30000.0
dt_s = 1000.0
dt_max_s = 1000.0

[[bc]]
type = "displacement"
region = "all"
x_m = 0.0
y_m = 0.0

[[bc]]
type = "temperature"
region = "x_min"
value_K = {T1}

[[bc]]
type = "temperature"
region = "x_max"
value_K = {T2}
"""


def kirchhoff(x: np.ndarray) -> np.ndarray:
    """Steady T(x) of the slab with k = A + B T: Phi(T) = A T + B T^2 / 2 linear in x."""
    phi = lambda T: A * T + 0.5 * B * T * T  # noqa: E731
    P = phi(T1) + (phi(T2) - phi(T1)) * x / L
    return (-A + np.sqrt(A * A + 2.0 * B * P)) / B


def _slab_error(tmp_path, n: int) -> float:
    path = tmp_path / f"slab_{n}.toml"
    path.write_text(CASE.format(n=n))
    a = prepare(load_case(path))
    steps = list(a.steps())
    T = a.point_values(steps[-1])["T_K"]
    before = a.point_values(steps[-2])["T_K"]
    assert np.abs(T - before).max() < 1e-9  # 30 steps of 27 diffusion times: the steady state
    return float(np.abs(T - kirchhoff(a.disc.points.x[:, 0])).max())


def test_steady_slab_with_k_linear_in_T_follows_the_kirchhoff_transform(tmp_path):
    """Material-point temperatures vs the closed form: 0.48 K at 10 intervals, 0.068 K at 20 (1.7e-4 of the
    400 K span; order 2.8), where the profile bends 26.7 K away from the straight line of a constant k."""
    x = np.linspace(0.0, L, 201)
    assert np.abs(kirchhoff(x) - (T1 + (T2 - T1) * x / L)).max() > 25.0
    coarse, fine = _slab_error(tmp_path, 10), _slab_error(tmp_path, 20)
    assert fine < 0.1
    assert coarse / fine > 4.0  # at least second order: the error is the discretisation's
