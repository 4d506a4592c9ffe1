"""Tables of temperature and the surface losses in case files (issue 16 item 3): every bad value is
refused by ``lmesim check`` with exit code 2 and one line naming the file and the key; the good forms
pass. Keys: ``[material]`` conductivity_W_mK, heat_capacity_J_kgK, young_Pa, expansion_1_K (numbers or
``{temperatures_K, values}``), flow_stress_factor (a table); ``[[bc]]`` convection ``h_W_m2K`` (number or
table) and ``radiation`` (emissivity, ambient_temperature_K)."""

from __future__ import annotations

import pytest

from lmesim.app.cli import main

COUPLED = """
[case]
name = "tables"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.004
length_m = 0.006
divisions = [2, 3]

[material]
preset = "P265GH_johnson_cook"
{material}

[initial]
temperature_K = 900.0

[time]
end_s = 0.1
dt_s = 0.1

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0
{bc}
"""

GOOD_TABLE = "{temperatures_K = [300.0, 800.0, 1400.0], values = [%s, %s, %s]}"
GOOD = {
    "conductivity_W_mK": GOOD_TABLE % (50.0, 35.0, 28.0),
    "heat_capacity_J_kgK": GOOD_TABLE % (450.0, 900.0, 650.0),
    "young_Pa": GOOD_TABLE % (2e11, 1.5e11, 2e10),
    "expansion_1_K": GOOD_TABLE % (1.2e-5, -2e-6, 2e-5),  # a contraction in a transformation range is allowed
    "flow_stress_factor": GOOD_TABLE % (1.0, 0.7, 0.2),
}
RADIATION = """
[[bc]]
type = "radiation"
region = "r_max"
emissivity = {eps}
ambient_temperature_K = {ambient}
"""
CONVECTION = """
[[bc]]
type = "convection"
region = "z_max"
h_W_m2K = {h}
air_temperature_K = 300.0
"""

#: (name, bad value, what the message says besides the key)
BAD_TABLES = [
    ("nan_value", "{temperatures_K = [300.0, 800.0], values = [nan, 2.0]}", "finite"),
    ("inf_temperature", "{temperatures_K = [300.0, inf], values = [1.0, 2.0]}", "finite"),
    ("negative_value", "{temperatures_K = [300.0, 800.0], values = [1.0, -2.0]}", "> 0"),
    ("zero_value", "{temperatures_K = [300.0, 800.0], values = [1.0, 0.0]}", "> 0"),
    ("negative_temperature", "{temperatures_K = [-300.0, 800.0], values = [1.0, 2.0]}", "kelvin"),
    ("empty", "{temperatures_K = [], values = []}", "at least two"),
    ("one_knot", "{temperatures_K = [300.0], values = [1.0]}", "at least two"),
    ("unsorted", "{temperatures_K = [800.0, 300.0], values = [1.0, 2.0]}", "increase strictly"),
    ("repeated", "{temperatures_K = [300.0, 300.0], values = [1.0, 2.0]}", "increase strictly"),
    ("lengths", "{temperatures_K = [300.0, 800.0, 900.0], values = [1.0, 2.0]}", "differ in length"),
    ("text_values", "{temperatures_K = [300.0, 800.0], values = [\"a\", \"b\"]}", "list of numbers"),
    ("not_a_list", "{temperatures_K = 300.0, values = 1.0}", "list of numbers"),
    ("time_table", "{times_s = [0.0, 1.0], values = [1.0, 2.0]}", "temperatures_K and values"),
    ("extra_key", "{temperatures_K = [300.0, 800.0], values = [1.0, 2.0], unit = 1.0}", "temperatures_K and values"),
    ("text", "\"hot\"", "must be"),
]
SIGNED = {"expansion_1_K"}  # any finite sign


def _entries() -> list:
    out = []
    for key in GOOD:
        for name, value, why in BAD_TABLES:
            if key in SIGNED and name in ("negative_value", "zero_value"):
                continue
            out.append(pytest.param(COUPLED.format(material=f"{key} = {value}", bc=""), key, why,
                                    id=f"{key}-{name}"))
    for name, value, why in BAD_TABLES:
        if name in ("zero_value",):  # h = 0 is allowed (no loss)
            continue
        why = ">= 0" if name == "negative_value" else why
        out.append(pytest.param(COUPLED.format(material="", bc=CONVECTION.format(h=value)), "h_W_m2K", why,
                                id=f"h_W_m2K-{name}"))
    for key, why in (("conductivity_W_mK", "> 0"), ("heat_capacity_J_kgK", "> 0"), ("young_Pa", "> 0")):
        for value in ("-1.0", "0.0", "nan", "inf"):
            out.append(pytest.param(COUPLED.format(material=f"{key} = {value}", bc=""), key,
                                    "finite" if value in ("nan", "inf") else why, id=f"{key}-number-{value}"))
    out.append(pytest.param(COUPLED.format(material="expansion_1_K = nan", bc=""), "expansion_1_K", "finite",
                            id="expansion_1_K-number-nan"))
    out.append(pytest.param(COUPLED.format(material="flow_stress_factor = 0.5", bc=""), "flow_stress_factor",
                            "must be a table", id="flow_stress_factor-number"))
    for label, eps, ambient, why in (("eps_above_one", "1.5", "300.0", "[0.0, 1.0]"),
                                     ("eps_negative", "-0.1", "300.0", "[0.0, 1.0]"),
                                     ("eps_nan", "nan", "300.0", "finite"), ("eps_text", "\"grey\"", "300.0", "number"),
                                     ("ambient_negative", "0.8", "-300.0", "> 0"),
                                     ("ambient_zero", "0.8", "0.0", "> 0"),
                                     ("ambient_inf", "0.8", "inf", "finite"),
                                     ("ambient_unsorted", "0.8", "{times_s = [1.0, 0.0], values = [300.0, 310.0]}",
                                      "increasing"),
                                     ("ambient_temperature_table", "0.8", GOOD_TABLE % (1.0, 2.0, 3.0),
                                      "times_s and values")):
        key = "emissivity" if label.startswith("eps") else "ambient_temperature_K"
        out.append(pytest.param(COUPLED.format(material="", bc=RADIATION.format(eps=eps, ambient=ambient)), key,
                                why, id=f"radiation-{label}"))
    return out


def _check(tmp_path, capsys, text: str) -> tuple[int, str]:
    path = tmp_path / "case.toml"
    path.write_text(text)
    code = main(["check", str(path)])
    return code, capsys.readouterr().err


def _one_line(err: str, *names: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for name in names:
        assert name in lines[0], f"{name!r} not named in: {lines[0]}"


def test_every_table_and_loss_is_accepted(tmp_path, capsys):
    material = "\n".join(f"{k} = {v}" for k, v in GOOD.items()) + "\nmodulus_temperature_coefficient_1_K = 0.0"
    bc = RADIATION.format(eps=0.8, ambient="{times_s = [0.0, 1.0], values = [300.0, 320.0]}") + CONVECTION.format(
        h=GOOD_TABLE % (10.0, 20.0, 0.0))
    code, err = _check(tmp_path, capsys, COUPLED.format(material=material, bc=bc))
    assert code == 0, err
    from lmesim.app.runner import check_analysis

    analysis = check_analysis(tmp_path / "case.toml")
    mat = analysis.material
    assert mat.flow_stress_factor is not None and float(mat.flow_factor(1400.0)) == pytest.approx(0.2)
    for key in ("conductivity_W_mK", "heat_capacity_J_kgK", "young_Pa", "expansion_1_K"):
        assert getattr(mat, key).table.temperatures_K == (300.0, 800.0, 1400.0), key


@pytest.mark.parametrize("text, key, why", _entries())
def test_bad_values_are_refused_in_one_line(tmp_path, capsys, text, key, why):
    code, err = _check(tmp_path, capsys, text)
    assert code == 2, err
    _one_line(err, str(tmp_path / "case.toml"), key, why)


def test_a_tabulated_modulus_with_a_linear_modulus_coefficient_is_refused(tmp_path, capsys):
    text = COUPLED.format(material=f"young_Pa = {GOOD['young_Pa']}\nmodulus_temperature_coefficient_1_K = 3e-4",
                          bc="")
    code, err = _check(tmp_path, capsys, text)
    assert code == 2
    _one_line(err, "young_Pa", "modulus_temperature_coefficient_1_K", "twice")


TRANSIENT = """
[case]
name = "linear"
analysis = "thermal_transient"

[geometry]
shape = "rectangle"
size_m = [0.1, 0.02]
divisions = [4, 1]

[material]
density_kg_m3 = 7850.0
conductivity_W_mK = {k}
heat_capacity_J_kgK = 500.0

[time]
end_s = 1.0
dt_s = 1.0

[[bc]]
type = "{bc}"
region = "x_max"
{keys}
"""


@pytest.mark.parametrize("k, bc, keys, named", [
    (GOOD["conductivity_W_mK"], "heat_flux", "value_W_m2 = 1e3", "conductivity_W_mK"),
    ("50.0", "radiation", "emissivity = 0.8\nambient_temperature_K = 300.0", "radiation"),
    ("50.0", "convection", f"h_W_m2K = {GOOD_TABLE % (10.0, 20.0, 30.0)}\nair_temperature_K = 300.0", "h_W_m2K"),
])
def test_the_linear_thermal_analyses_refuse_what_they_cannot_solve(tmp_path, capsys, k, bc, keys, named):
    code, err = _check(tmp_path, capsys, TRANSIENT.format(k=k, bc=bc, keys=keys))
    assert code == 2
    _one_line(err, named)


def test_a_linear_analysis_takes_a_tabulated_preset_at_its_reference_temperature(tmp_path, capsys, caplog,
                                                                                  monkeypatch):
    import logging
    text = TRANSIENT.format(k="50.0", bc="heat_flux", keys="value_W_m2 = 1e3").replace(
        "conductivity_W_mK = 50.0\n", "preset = \"P265GH_johnson_cook_tables\"\n")
    code, err = _check(tmp_path, capsys, text)
    assert code == 0, err
    from lmesim.app.runner import check_analysis

    monkeypatch.setattr(logging.getLogger("lmesim"), "propagate", True)  # the CLI turned it off for its handler
    with caplog.at_level("WARNING"):
        analysis = check_analysis(tmp_path / "case.toml")
    assert analysis.case["material"]["conductivity_W_mK"] == pytest.approx(54 - 3.33e-2 * 20)  # k(T_r = 20 C)
    assert any("tabulates conductivity_W_mK" in r.getMessage() and "linear" in r.getMessage()
               for r in caplog.records)


def test_the_material_point_analysis_refuses_the_flow_stress_factor(tmp_path, capsys):
    from lmesim.app.examples import resolve

    text = resolve("creep_norton_hoff_p265gh").read_text()
    text = text.replace("[material]\n", f"[material]\nflow_stress_factor = {GOOD['flow_stress_factor']}\n", 1)
    assert "flow_stress_factor" in text
    code, err = _check(tmp_path, capsys, text)
    assert code == 2
    _one_line(err, "flow_stress_factor")
