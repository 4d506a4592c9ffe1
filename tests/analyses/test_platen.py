"""The rigid platen (a tied group of dofs) against the closed form of a compressed block.

Plane strain, rollers on x = 0 and y = 0, a frictionless rigid platen on y = H: the
stress is uniaxial, sigma_yy = F / W, and the platen moves by
``u = sigma_yy (1 - nu^2) H / E`` (plane strain: eps_zz = 0).
"""

import json

import pytest

from lmesim.app.cli import main

E, NU, W, H = 200e9, 0.3, 0.02, 0.04

BLOCK = f"""
[case]
name = "block"
analysis = "elastic_static"

[geometry]
shape = "rectangle"
size_m = [{W}, {H}]
divisions = [4, 6]
perturbation = 0.2
seed = 4

[material]
young_Pa = {E}
poisson = {NU}

[[bc]]
type = "displacement"
region = "x_min"
x_m = 0.0

[[bc]]
type = "displacement"
region = "y_min"
y_m = 0.0

[[bc]]
type = "rigid_platen"
name = "top"
region = "y_max"
component = "y"
DRIVE
"""


def _run(tmp_path, drive):
    case = tmp_path / "block.toml"
    case.write_text(BLOCK.replace("DRIVE", drive))
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "--no-progress"]) == 0
    return json.loads((out / "summary.json").read_text())["metrics"]


def test_force_driven_platen_moves_by_the_closed_form(tmp_path):
    force = -1e6  # N per metre of depth, compressive
    m = _run(tmp_path, f"force_N = {force}")
    expected = force / W * (1 - NU**2) * H / E
    assert m["platen_u_m:top"] == pytest.approx(expected, rel=1e-9)
    assert m["platen_force_N:top"] == pytest.approx(force, rel=1e-9)
    assert m["reaction_y_N"] == pytest.approx(-force, rel=1e-9)  # the rollers carry the load back


def test_displacement_driven_platen_reports_the_reaction(tmp_path):
    u = -1e-5
    m = _run(tmp_path, f"displacement_m = {u}")
    expected = E / (1 - NU**2) * u / H * W
    assert m["platen_u_m:top"] == pytest.approx(u, rel=1e-12)
    assert m["platen_force_N:top"] == pytest.approx(expected, rel=1e-9)
    assert m["reaction_y_N"] == pytest.approx(-expected, rel=1e-9)


@pytest.mark.parametrize("drive, message", [
    ("", "exactly one of force_N and displacement_m"),
    ("force_N = 1.0\ndisplacement_m = 0.0", "exactly one of force_N and displacement_m"),
    ("force_N = nan", "must be finite"),
    ('force_N = "big"', "must be a number"),
    ("force_N = {times_s = [0.0, 1.0], values = [0.0, 1.0]}", "must be a number"),
])
def test_bad_platen_input(tmp_path, capsys, drive, message):
    case = tmp_path / "block.toml"
    case.write_text(BLOCK.replace("DRIVE", drive))
    assert main(["check", str(case)]) == 2
    assert message in capsys.readouterr().err


def test_platen_on_nodes_with_a_prescribed_displacement_is_refused(tmp_path, capsys):
    case = tmp_path / "block.toml"
    case.write_text(BLOCK.replace('region = "y_max"', 'region = "y_min"').replace("DRIVE", "force_N = 1.0"))
    assert main(["check", str(case)]) == 2
    err = capsys.readouterr().err
    assert "[[bc]] #3: platen 'top'" in err and "along y [[bc]] #2 prescribes" in err
