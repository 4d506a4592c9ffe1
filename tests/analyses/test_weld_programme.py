"""The weld's loading programme (issue 17): a contact bonded from a given time (the welded
interface holds in tension), a last phase that ends on a temperature (cooling), and the step
control on the temperature change."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import lmesim

CYLINDER = """
[case]
name = "bond"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.005
length_m = 0.01
divisions = [3, 6]
points_per_simplex = 1

[material]
preset = "P265GH_table_4_3"
reference_temperature_K = 900.0

[initial]
temperature_K = 900.0

[time]
end_s = {end}
dt_s = 0.25
{time_extra}

{phases}

[[bc]]
type = "contact_plane"
name = "anvil"
region = "z_min"
point_m = [0.0, 0.0]
normal = [0.0, 1.0]
{contact_extra}

[[bc]]
type = "rigid_platen"
region = "z_max"
name = "ram"
component = "z"
force_N = {force}

{extra}

[output]
plots = false
"""


def _run(tmp_path, name, **fields):
    values = dict(end="2.0", time_extra="", phases="", contact_extra="", extra="",
                  force="{times_s = [0.0, 1.0, 2.0], values = [-1.0e4, -1.0e4, 5.0e3]}")
    values.update(fields)
    path = tmp_path / f"{name}.toml"
    path.write_text(CYLINDER.format(**values))
    summary = lmesim.run_case(path, tmp_path / name)
    rows = list(csv.DictReader(open(tmp_path / name / "history.csv")))
    return summary, rows


def test_a_bonded_interface_holds_the_part_in_tension(tmp_path):
    summary, rows = _run(tmp_path, "bonded", contact_extra="bond_from_s = 1.0")
    assert summary["status"] == "completed", summary["message"]
    last = rows[-1]
    # the platen pulls with 5 kN: the plane holds the part with 5 kN of tension (quasi-static equilibrium)
    assert float(last["platen_force_N:ram"]) == pytest.approx(5.0e3, rel=1e-9)
    assert float(last["contact_force_N:anvil"]) == pytest.approx(-5.0e3, rel=1e-6)
    gap = float(rows[-1]["penetration_m:anvil"])
    assert abs(gap) < 1e-6 * 0.01  # the augmented Lagrangian keeps the bonded nodes on the plane


def test_without_the_bond_the_plane_does_not_pull(tmp_path):
    summary, _ = _run(tmp_path, "unbonded")
    assert summary["status"] == "failed"  # the part leaves the plane: nothing holds it (quasi-static)


COOLING = """
[[phase]]
name = "hold"
end_s = 1.0

[[phase]]
name = "cooling"
end_s = {end}
dt_max_s = 50.0
until_max_temperature_K = {cold}
"""

CONVECTION = """
[[bc]]
type = "convection"
region = "r_max"
h_W_m2K = 5000.0
air_temperature_K = 293.15
"""


def test_the_last_phase_ends_when_the_hottest_point_is_below_its_temperature(tmp_path):
    summary, rows = _run(tmp_path, "cooled", end="1000.0", phases=COOLING.format(end="1000.0", cold="600.0"),
                         force="-1.0e3", extra=CONVECTION, time_extra="growth = 2.0")
    assert summary["status"] == "completed", summary["message"]
    T = np.array([float(r["T_max_K"]) for r in rows])
    assert T[-1] < 600.0 <= T[-2]  # stopped at the first step below, not before, not after
    assert float(rows[-1]["time_s"]) < 1000.0 and not summary["warnings"]
    assert summary["metrics"]["final_time_s"] == pytest.approx(float(rows[-1]["time_s"]))


def test_a_cooling_that_reaches_end_s_hot_says_so(tmp_path):
    summary, rows = _run(tmp_path, "still_hot", end="3.0", phases=COOLING.format(end="3.0", cold="300.0"),
                         force="-1.0e3", extra=CONVECTION)
    assert summary["status"] == "completed"
    assert float(rows[-1]["time_s"]) == pytest.approx(3.0)
    assert any("until_max_temperature_K" in w for w in summary["warnings"]), summary["warnings"]


def test_until_temperature_only_on_the_last_phase(tmp_path, capsys):
    from lmesim.app.cli import main

    first = 'name = "hold"\nend_s = 1.0'
    phases = COOLING.format(end="2.0", cold="600.0").replace(first, first + "\nuntil_max_temperature_K = 700.0")
    path = tmp_path / "bad.toml"
    path.write_text(CYLINDER.format(end="2.0", time_extra="", phases=phases, contact_extra="", extra="",
                                    force="-1.0e3"))
    assert main(["check", str(path)]) == 2
    assert "until_max_temperature_K" in capsys.readouterr().err


def test_steps_follow_the_temperature_change(tmp_path):
    """With max_temperature_change_K the steps shrink where the temperature races and grow as it settles."""
    summary, rows = _run(tmp_path, "paced", end="20.0", force="-1.0e3", extra=CONVECTION,
                         time_extra="dt_max_s = 10.0\ngrowth = 2.0\nmax_temperature_change_K = 10.0")
    assert summary["status"] == "completed", summary["message"]
    T = np.array([float(r["T_min_K"]) for r in rows])
    dt = np.array([float(r["dt_s"]) for r in rows])
    change = np.abs(np.diff(T))
    # near the 10 K aimed at once the controller has caught up (it cuts by at most `cut` = 0.5 a step)
    assert change[:2].max() > 30.0 and change[3:].max() < 12.0
    assert dt[-1] > 4.0 * dt[4]  # the steps grew as the cooling slowed


def test_a_weld_released_without_a_bond_stops_and_says_why(tmp_path):
    """The short weld of the restart test without bond_from_s: after the release nothing holds the part (only
    the plane did), and a quasi-static run of a free part would drift; the run fails naming the cause
    once the part has left the plane, or, while it still rests on it at zero force, completes without
    having moved."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "app"))
    from test_restart_rfw import _short_weld

    text = _short_weld().replace("bond_from_s = 2.5\n", "")
    assert "\nbond_from_s" not in text
    path = tmp_path / "unbonded.toml"
    path.write_text(text)
    summary = lmesim.run_case(path, tmp_path / "unbonded")
    if summary["status"] == "completed":
        # the released part may also rest on the plane, untouched, to the end of this short cooling
        # (whether round-off leaves a node at zero gap or lifts it decides): then it must not have moved
        import csv
        with open(tmp_path / "unbonded" / "history.csv") as f:
            rows = list(csv.DictReader(f))
        released = [float(r["upset_mm"]) for r in rows if float(r["time_s"]) >= 3.5 - 1e-9]
        assert released and max(released) - min(released) < 1e-3, released  # mm: no drift (it was 37 mm)
        return
    assert summary["status"] == "failed", summary["metrics"].get("upset_mm")
    assert "left every contact plane" in summary["message"] and "bond_from_s" in summary["message"]


def test_a_part_resting_on_the_plane_at_zero_force_is_still_held(tmp_path):
    """The stepper lands on a force table's zero knot, where the contact force is exactly 0: the part
    rests on the plane (zero gap) and is held, not free (upsetting_contact_phases unloaded to zero
    at 1 s, then held by the displacement phase)."""
    from lmesim.app.cli import main

    out = tmp_path / "unloaded"
    assert main(["run", "upsetting_contact_phases", "--out", str(out), "--no-progress",
                 "--set", "output.plots=false", "--set", "bc[ram].force_N.times_s=[0, 0.5, 1.0]",
                 "--set", "bc[ram].force_N.values=[0, -4e4, 0]"]) == 0
    import json
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"
