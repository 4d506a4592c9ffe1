"""A hot body given in its hot shape starts in equilibrium (issue 16, item 2).

A free P265GH cylinder (thermal expansion alpha = 1.2e-5 /K) at a uniform 1100 K, no
reference temperature given, adiabatic, quasi-static on rollers: nothing drives it, so the
first steps must leave it where it is: no displacement, no temperature change, and an
energy residual below 1e-3 of the internal energy scale. Before issue 16 the thermal strain
was measured from the preset's T_r = 293 K: the body expanded by alpha (1100 - 293) = 0.97 %
(linear) in its first step and cooled (thermoelastic cooling) by tens of kelvin. Naming a
stress-free temperature other than the initial one restores that start on purpose, with a
warning; the expansion then equals the free thermal strain, which the test checks so that the
key is seen to act.
"""

from __future__ import annotations

import csv
import json
import logging
import math

import pytest

from lmesim import run_case
from lmesim.app.runner import check_case
from lmesim.core.errors import InputError

R, L, T0 = 0.005, 0.01, 1100.0

CASE = """
[case]
name = "hot_start"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = {R}
length_m = {L}
divisions = [3, 6]

[material]
preset = "P265GH_johnson_cook"
{extra}

[thermal]
conduction = true

[initial]
temperature_K = {T0}

[time]
end_s = 0.02
dt_s = 0.01

[output]
plots = false

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[probe]]
name = "corner"
point = [{R}, {L}]
"""


def _write(tmp_path, extra: str = ""):
    path = tmp_path / "hot.toml"
    path.write_text(CASE.format(R=R, L=L, T0=T0, extra=extra))
    return path


def _run(tmp_path, extra: str = "") -> tuple[dict, list[dict]]:
    out = tmp_path / "run"
    summary = run_case(_write(tmp_path, extra), out, progress=False)
    assert summary["status"] == "completed", summary["message"]
    with open(out / "history.csv", newline="") as f:
        rows = [{k: float(v) if k != "phase" else v for k, v in r.items()} for r in csv.DictReader(f)]
    return json.loads((out / "summary.json").read_text()), rows


def test_hot_start_is_in_equilibrium(tmp_path):
    summary, rows = _run(tmp_path)
    last = rows[-1]
    assert abs(last["u_r_m:corner"]) < 1e-12 * R
    assert abs(last["u_z_m:corner"]) < 1e-12 * L
    assert abs(last["T_K:corner"] - T0) < 1e-9
    balance = summary["energy_balance"]
    assert balance["relative_residual"] < 1e-3
    assert summary["metrics"]["energy_relative_residual"] < 1e-3
    assert abs(balance["stored_elastic_J"]) < 1e-12


def test_deliberate_mismatch_expands_and_warns(tmp_path, caplog):
    T_sf = 293.15
    with caplog.at_level(logging.WARNING):
        summary, rows = _run(tmp_path, f"stress_free_temperature_K = {T_sf}")
    said = [r for r in caplog.records if "stress_free_temperature_K" in r.getMessage()]
    assert len(said) == 1 and "not in equilibrium" in said[0].getMessage()  # said once
    assert [w for w in summary["warnings"] if "stress_free_temperature_K" in w]  # and kept in the summary
    from lmesim.materials.presets import preset

    alpha = preset("P265GH_johnson_cook").expansion_1_K
    free = math.exp(alpha * (T0 - T_sf)) - 1.0  # linear free thermal strain of the Hencky model (s = 1)
    # the corner of a body free to expand radially and axially moves by the free strain (cooling by the
    # thermoelastic effect changes it by far less than 10 %)
    assert rows[-1]["u_r_m:corner"] == pytest.approx(free * R, rel=0.1)
    assert rows[-1]["u_z_m:corner"] == pytest.approx(free * L, rel=0.1)


@pytest.mark.parametrize("value", ["nan", "inf", "-1.0", "0.0", '"hot"', "[]"])
def test_bad_stress_free_temperature(tmp_path, value):
    with pytest.raises(InputError, match="stress_free_temperature_K"):
        check_case(_write(tmp_path, f"stress_free_temperature_K = {value}"))


def test_material_point_analysis_refuses_the_key(tmp_path):
    """The homogeneous driver starts from free thermal expansion at T_r: the key would be ignored there."""
    from lmesim.app.examples import resolve

    text = resolve("creep_norton_hoff_p265gh").read_text()
    path = tmp_path / "mp.toml"
    path.write_text(text.replace("[material]\n", "[material]\nstress_free_temperature_K = 300.0\n", 1))
    assert "stress_free_temperature_K" in path.read_text()
    with pytest.raises(InputError, match="stress_free_temperature_K"):
        check_case(path)
