"""material_point case files: bad parameters fail at validation with one clear line."""

import json

import pytest

from lmesim.app.cli import main
from lmesim.app.runner import check_case, run_case
from lmesim.io.case import CaseError

BASE = """
[case]
name = "mp"
analysis = "material_point"

[material]
{material}

[loading]
path = "uniaxial_strain_rate"
strain_rate_1_s = 1.0
temperature = "adiabatic"

[time]
end_s = 0.05
dt_s = 1.0e-3
{extra}
"""

STEEL = """density_kg_m3 = 7850.0
young_Pa = 2.0e11
poisson = 0.3
heat_capacity_J_kgK = 470.0
conductivity_W_mK = 50.0"""

JC = """
[[material.flow_stress]]
model = "johnson_cook"
A_Pa = 3.0e8
B_Pa = 2.0e8
n = 0.4
reference_temperature_K = 293.15
melting_temperature_K = 1700.0
"""


def write(tmp_path, material=STEEL + JC, extra=""):
    path = tmp_path / "case.toml"
    path.write_text(BASE.format(material=material, extra=extra))
    return path


def test_user_defined_material_runs_and_writes_the_run_directory(tmp_path):
    summary = run_case(write(tmp_path), tmp_path / "out", progress=False)
    assert summary["status"] == "completed"
    assert summary["material"] == "user"
    out = tmp_path / "out"
    header = (out / "history.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and "stress_xx_Pa" in header and "T_K" in header
    assert (out / "fields" / "points.pvd").is_file()
    assert {p.name for p in (out / "plots").glob("*.png")} >= {"stress_strain.png", "temperature_strain.png",
                                                               "energy_strain.png"}
    assert json.loads((out / "summary.json").read_text())["metrics"]["max_T_K"] > 293.15


BAD = {
    "negative modulus": (STEEL.replace("young_Pa = 2.0e11", "young_Pa = -2.0e11") + JC, "young_Pa"),
    "nu above 0.5": (STEEL.replace("poisson = 0.3", "poisson = 0.5") + JC, "poisson"),
    "nu below -1": (STEEL.replace("poisson = 0.3", "poisson = -1.2") + JC, "poisson"),
    "melting below reference": (STEEL + JC.replace("melting_temperature_K = 1700.0", "melting_temperature_K = 250.0"),
                                "melting_temperature_K"),
    "unknown model": (STEEL + JC.replace('"johnson_cook"', '"johnson_cooke"'), "johnson_cooke"),
    "unknown parameter": (STEEL + JC.replace("A_Pa", "A_MPa"), "A_MPa"),
    "negative hardening": (STEEL + JC.replace("B_Pa = 2.0e8", "B_Pa = -2.0e8"), "B_Pa"),
    "dissipated fraction": (STEEL + JC + "dissipated_fraction = 1.5\n", "dissipated_fraction"),
    "norton-hoff stored": (STEEL + '\n[[material.flow_stress]]\nmodel = "norton_hoff"\nA_Pa = 1e8\nm = 0.1\n'
                           'dissipated_fraction = 0.5\n', "purely dissipative"),
    "overlapping bands": (STEEL + JC.replace("n = 0.4", "n = 0.4\nbelow_K = 800.0\nblend_width_K = 100.0")
                          + JC.replace("n = 0.4", "n = 0.4\nbelow_K = 850.0\nblend_width_K = 100.0") + JC,
                          "overlap"),
    "missing transition": (STEEL + JC + JC, "below_K"),
    "unknown preset": ('preset = "P265GH_jc"', "P265GH_jc"),
}


@pytest.mark.parametrize("label", list(BAD))
def test_bad_parameters_fail_at_validation_with_a_named_key(tmp_path, label, capsys):
    material, needle = BAD[label]
    path = write(tmp_path, material)
    with pytest.raises(CaseError, match=needle) as info:
        check_case(path)
    assert "\n" not in str(info.value)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert main(["run", str(path), "--out", str(tmp_path / "never")]) == 2
    assert not (tmp_path / "never").exists()


def test_loading_needs_its_drive_and_sections_do_not_mix(tmp_path):
    path = write(tmp_path)
    path.write_text(path.read_text().replace("strain_rate_1_s = 1.0\n", ""))
    with pytest.raises(CaseError, match="strain_rate_1_s"):
        check_case(path)
    path = write(tmp_path, extra='[geometry]\nshape = "segment"\n')
    with pytest.raises(CaseError, match="does not apply"):
        check_case(path)


def test_preset_with_overrides_and_variants(tmp_path):
    material = 'preset = "P265GH_table_4_3"\nexpansion_1_K = 0.0'
    extra = '[[variant]]\nname = "full"\n\n[[variant]]\nname = "half"\ndissipated_fraction = 0.5\n'
    summary = run_case(write(tmp_path, material, extra), tmp_path / "out", progress=False)
    m = summary["metrics"]
    assert summary["variants"] == ["full", "half"]
    rise_full, rise_half = m["final_T_K:full"] - 293.15, m["final_T_K:half"] - 293.15
    # Table 4.3 has a rate term (always dissipated): the half split heats between 50 % and 100 %
    assert 0.5 * rise_full < rise_half < rise_full


def test_a_load_the_material_cannot_carry_fails_cleanly_and_keeps_the_history(tmp_path, capsys):
    material = STEEL + '\n[[material.flow_stress]]\nmodel = "linear"\nyield_stress_Pa = 3.0e8\n'
    path = write(tmp_path, material)
    text = path.read_text().replace('path = "uniaxial_strain_rate"\nstrain_rate_1_s = 1.0',
                                    'path = "uniaxial_stress"\nstress_Pa = { times_s = [0.0, 0.05], values = '
                                    '[0.0, 6.0e8] }')
    path.write_text(text.replace('temperature = "adiabatic"', 'temperature = "imposed"'))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert "t = " in summary["message"] and "step" in summary["message"]
    rows = (out / "history.csv").read_text().strip().splitlines()
    assert 10 < len(rows) < 52  # the elastic part (up to 300 MPa, about half the steps) was kept
    assert "failed" in capsys.readouterr().err
