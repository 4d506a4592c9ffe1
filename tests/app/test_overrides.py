"""``lmesim run --set`` and ``run_case(..., overrides=...)``: the resolved case in the run directory shows
exactly the named change, summary.json records it, and bad overrides fail in one line naming them (exit 2)."""

import json
import tomllib

import pytest

from lmesim.app.cli import main
from lmesim.app.examples import examples_dir
from lmesim.app.runner import check_case, run_case
from lmesim.core.errors import CaseError
from lmesim.io.keypaths import OverrideError

TAYLOR = examples_dir() / "taylor_bar.toml"
RFW = examples_dir() / "rfw_p265gh.toml"
#: a Taylor bar of a few steps
SHORT = ["geometry.divisions=[2, 10]", "time.end_s=5e-6", "output.plots=false"]


def test_run_records_the_overrides_and_writes_the_case_as_run(tmp_path):
    summary = run_case(TAYLOR, tmp_path / "a", [*SHORT, "initial.velocity_m_s[1]=-150"], progress=False)
    assert summary["status"] == "completed"
    assert summary["overrides"] == {"geometry.divisions": [2, 10], "time.end_s": 5e-6, "output.plots": False,
                                    "initial.velocity_m_s[1]": -150}
    resolved = tomllib.loads((tmp_path / "a" / summary["resolved_case"]).read_text())
    original = tomllib.loads(TAYLOR.read_text())
    assert resolved["initial"]["velocity_m_s"] == [0.0, -150]
    original["initial"]["velocity_m_s"][1] = -150
    original["geometry"]["divisions"] = [2, 10]
    original["time"]["end_s"] = 5e-6
    original.setdefault("output", {})["plots"] = False
    assert resolved == original  # nothing else changed
    # the case as run reruns alone to the same numbers and case hash
    again = run_case(tmp_path / "a" / "case.toml", tmp_path / "b", progress=False)
    assert again["metrics"] == summary["metrics"] and again["case_hash"] == summary["case_hash"]
    assert again["overrides"] == {}
    # and the velocity did change the result
    base = run_case(TAYLOR, tmp_path / "c", SHORT, progress=False)
    assert base["metrics"]["final_length_mm"] > summary["metrics"]["final_length_mm"] + 1e-3 or \
        base["metrics"]["max_eq_plastic_strain"] > summary["metrics"]["max_eq_plastic_strain"]


def test_cli_set_changes_a_named_bc_table(tmp_path, capsys):
    values = "[0.0, -2.0e4, -2.0e4, -5.65e4, -5.65e4, 0.0, 0.0]"
    assert main(["check", str(RFW), "--set", f"bc[ram].force_N.values={values}"]) == 0
    case = check_case(RFW, [f"bc[ram].force_N.values={values}"])
    ram = next(bc for bc in case.bcs if bc.get("name") == "ram")
    assert ram["force_N"]["values"][1] == -2.0e4
    assert case.raw["bc"][1]["force_N"]["times_s"] == tomllib.loads(RFW.read_text())["bc"][1]["force_N"]["times_s"]


@pytest.mark.parametrize("setting, words", [
    ("material.young_Pa=-1", ["--set material.young_Pa=-1", "young_Pa", "> 0"]),
    ("initial.temperature_K=nan", ["--set initial.temperature_K=nan", "finite"]),
    ("initial.temperature_K=inf", ["--set initial.temperature_K=inf", "finite"]),
    ("initial.temperature_K=\"hot\"", ["--set initial.temperature_K=", "must be a number"]),
    ("geometry.divisions=[]", ["--set geometry.divisions=[]", "divisions"]),
    ("bc[rm].force_N.values=[1]", ["--set bc[rm]", "no [[bc]] named 'rm'"]),
    ("materia.young_Pa=1", ["--set materia.young_Pa=1", "unknown section", "did you mean [material]?"]),
    ("time.end=1", ["--set time.end=1", "did you mean 'end_s'"]),
    ("phase[cooling].until_max_temperature_K=-5", ["--set phase[cooling]", "until_max_temperature_K"]),
])
def test_bad_overrides_fail_in_one_line_naming_them(tmp_path, capsys, setting, words):
    out = tmp_path / "never"
    assert main(["run", str(RFW), "--set", setting, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err
    for w in words:
        assert w in err, err
    assert str(RFW) not in err  # the override is named, not the file
    assert not out.exists()


def test_the_culprit_among_several_overrides_is_named():
    with pytest.raises(OverrideError) as err:
        check_case(TAYLOR, ["time.end_s=1e-5", "material.density_kg_m3=-3", "geometry.divisions=[2, 10]"])
    assert str(err.value).startswith("--set material.density_kg_m3=-3: ")
    # an error of the file itself is still the file's
    with pytest.raises(CaseError) as err:
        check_case(examples_dir() / "missing.toml", ["time.end_s=1"])
    assert "missing.toml" in str(err.value)


def test_the_legacy_section_form_still_merges(tmp_path):
    case = check_case(TAYLOR, {"time": {"end_s": 1e-5}, "geometry": {"divisions": [2, 10]}})
    assert case["time"]["end_s"] == 1e-5 and case["time"]["dt_s"] == 0.1e-6 and case["geometry"]["divisions"] == [2, 10]


def test_summary_of_a_run_without_overrides(tmp_path):
    summary = run_case(examples_dir() / "patch_test.toml", tmp_path / "p", progress=False)
    assert summary["overrides"] == {} and summary["resolved_case"] == "case.toml"
    assert json.loads((tmp_path / "p" / "summary.json").read_text())["case_hash"] == summary["case_hash"]
    assert "case.toml" in (tmp_path / "p" / ".lmesim-run").read_text()


@pytest.mark.parametrize("settings, named, words", [
    (["probe[top].point=[1.0, 0.0]", "time.end_s=1e-5"], "--set probe[top].point=[1.0, 0.0]", ["outside the body"]),
    (["initial.velocity_m_s=[0, -200, 0]"], "--set initial.velocity_m_s=[0, -200, 0]", ["2 finite numbers"]),
])
def test_errors_found_while_preparing_name_the_override(tmp_path, capsys, settings, named, words):
    argv = [x for s in settings for x in ("--set", s)]
    for command in (["check", str(TAYLOR)], ["run", str(TAYLOR), "--out", str(tmp_path / "o"), "--no-progress"]):
        assert main([*command, *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"lmesim: error: {named}: ") and err.count("\n") == 0, err
        assert all(w in err for w in words) and "--set time.end_s" not in err, err
    assert not (tmp_path / "o").exists()
