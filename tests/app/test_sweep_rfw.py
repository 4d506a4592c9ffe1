"""The shipped process-window sweep (examples/sweeps/rfw_window.toml), 3 x 3 over rotation speed and friction
pressure, on a reduced weld: every variant completes, the trends of the weld, and the window's verdicts."""

import json
import re
import tomllib

import pytest

import lmesim
from lmesim.app.examples import examples_dir

SWEEP = examples_dir() / "sweeps" / "rfw_window.toml"
#: the reduced weld: 3 x 12 divisions, coarse steps, cooling stopped below 1000 K, no plots per run
#: (about 35 s for the nine runs on two workers)
REDUCED = ["geometry.divisions=[3, 12]", "phase[cooling].until_max_temperature_K=1000", "time.dt_max_s=0.25",
           "time.dt_s=0.05", "output.plots=false"]
#: bounds the reduced weld straddles (the shipped ones are for the full-size model)
CONSTRAINTS = ["upset_mm > 0.8", "peak_temperature_K < 1730"]


@pytest.fixture(scope="module")
def window(tmp_path_factory):
    root = tmp_path_factory.mktemp("rfw_window")
    text = SWEEP.read_text().replace('case = "../rfw_p265gh.toml"',
                                     f'case = {json.dumps(str(examples_dir() / "rfw_p265gh.toml"))}')
    text, n = re.subn(r"^constraints = \[.*\]$", f"constraints = {json.dumps(CONSTRAINTS)}", text, flags=re.M)
    assert n == 1, "the shipped sweep changed: update this test"
    path = root / "window.toml"
    path.write_text(text)
    return lmesim.sweep(path, root / "out", progress=False, overrides=REDUCED)


def test_every_weld_of_the_window_completes(window):
    assert window.status == "completed"
    assert [r["status"] for r in window] == ["completed"] * 9, [r["message"] for r in window]
    rpm = [r["rotation_rpm"] for r in window]
    mpa = [r["friction_pressure_MPa"] for r in window]
    assert rpm == [800.0] * 3 + [1000.0] * 3 + [1200.0] * 3 and mpa == [30.0, 40.0, 50.0] * 3


def test_each_run_has_its_rotation_and_force(window):
    raw = tomllib.loads((window.out / "variants" / "v006" / "case.toml").read_text())
    weld = next(bc for bc in raw["bc"] if bc.get("name") == "weld")
    ram = next(bc for bc in raw["bc"] if bc.get("name") == "ram")
    assert weld["rotation_rpm"]["values"][:2] == [1000.0, 1000.0]
    assert ram["force_N"]["values"][1:3] == [50.0 * -706.858] * 2  # 50 MPa over the annulus
    assert ram["force_N"]["values"][3] == -5.65e4  # the forge is not varied
    assert raw["geometry"]["divisions"] == [3, 12]


def test_the_weld_trends(window):
    grid = {(r["rotation_rpm"], r["friction_pressure_MPa"]): r for r in window}
    for rpm in (800.0, 1000.0, 1200.0):  # more pressure: more upset, a wider HAZ
        upset = [grid[rpm, p]["upset_mm"] for p in (30.0, 40.0, 50.0)]
        assert upset[0] < upset[1] < upset[2], upset
    for p in (30.0, 40.0, 50.0):  # faster: more friction heat, a hotter interface
        peak = [grid[rpm, p]["peak_temperature_K"] for rpm in (800.0, 1000.0, 1200.0)]
        assert peak[0] < peak[1] < peak[2], peak


def test_the_window_verdicts_and_plots(window):
    for r in window:
        expected = r["upset_mm"] > 0.8 and r["peak_temperature_K"] < 1730
        assert r["acceptable"] is expected, r["variant"]
    assert 0 < sum(r["acceptable"] for r in window) < 9  # the window has an inside and an outside
    plots = {p.name for p in (window.out / "plots").glob("*.png")}
    assert {"process_window.png", "window_upset_mm.png", "window_peak_temperature_K.png",
            "metrics_vs_rotation_rpm.png", "metrics_vs_friction_pressure_MPa.png"} <= plots
    doc = json.loads((window.out / "sweep.json").read_text())
    assert doc["constraints"] == CONSTRAINTS and doc["acceptable"] == sum(r["acceptable"] for r in window)
