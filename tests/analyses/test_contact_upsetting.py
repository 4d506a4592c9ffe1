"""Quasi-static upsetting through contact (issue 15, "What it must show").

A hot P265GH cylinder stands on a rigid plane (contact_plane, augmented Lagrangian, no
fixed axial dof) and is pressed by a force-driven rigid platen into plasticity. At every
converged step the contact force equals the platen force (global equilibrium of a
quasi-static body) to 1e-6 relative; the same cylinder with the plane replaced by fixed
axial displacements (frictionless rollers, the same kinematics) gives the same upset to 1e-6.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

import lmesim

BASE = """
[case]
name = "upset"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = 0.005
length_m = 0.01
divisions = [4, 8]
points_per_simplex = 1

[material]
preset = "P265GH_table_4_3"

[initial]
temperature_K = 900.0

[thermal]
conduction = true

[time]
end_s = 1.0
dt_s = 0.25

[[bc]]
type = "rigid_platen"
region = "z_max"
name = "ram"
component = "z"
force_N = {times_s = [0.0, 1.0], values = [0.0, -3.0e4]}

[output]
plots = false
"""

CONTACT = """
[[bc]]
type = "contact_plane"
name = "anvil"
region = "z_min"
point_m = [0.0, 0.0]
normal = [0.0, 1.0]
method = "augmented_lagrangian"
penetration_tol_m = 1e-13
"""

FIXED = """
[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0
"""


def _run(tmp_path, extra, name):
    path = tmp_path / f"{name}.toml"
    path.write_text(BASE + extra)
    summary = lmesim.run_case(path, tmp_path / name)
    assert summary["status"] == "completed", summary
    with open(tmp_path / name / "history.csv") as f:
        rows = list(csv.DictReader(f))
    return summary, rows


def test_contact_force_balances_a_force_driven_platen_and_matches_fixed_supports(tmp_path):
    s_c, rows_c = _run(tmp_path, CONTACT, "contact")
    s_f, rows_f = _run(tmp_path, FIXED, "fixed")
    assert s_c["metrics"]["max_eq_plastic_strain"] > 1e-3  # plastic flow, not just elasticity
    for row in rows_c[1:]:
        platen = float(row["platen_force_N:ram"])
        contact = float(row["contact_force_N:anvil"])
        assert abs(contact + platen) <= 1e-6 * abs(platen), (row["time_s"], contact, platen)
        assert float(row["penetration_m:anvil"]) <= 1e-13
    u_c = np.array([float(r["platen_u_m:ram"]) for r in rows_c])
    u_f = np.array([float(r["platen_u_m:ram"]) for r in rows_f])
    assert u_c.size == u_f.size and abs(u_f[-1]) > 1e-5
    np.testing.assert_allclose(u_c[1:], u_f[1:], rtol=1e-6)
    # the imposed force is what the platen carries
    np.testing.assert_allclose(float(rows_c[-1]["platen_force_N:ram"]), -3.0e4, rtol=1e-9)


def test_boundary_series_carries_the_contact_at_the_boundary_points(tmp_path):
    """fields/boundary.pvd: the contact region's boundary points at their interpolated positions,
    with the gap to the plane and the pressure; the pressure integrates to the contact force
    exactly (S_a is the integral of N_a), and where the face presses the gap is ~0."""
    from lmesim.app.runner import prepare
    from lmesim.io.case import load_case

    path = tmp_path / "c.toml"
    path.write_text(BASE + CONTACT)
    summary = lmesim.run_case(path, tmp_path / "run")
    fields = tmp_path / "run" / "fields"
    assert (fields / "boundary.pvd").is_file()
    assert len(list(fields.glob("boundary_*.vtu"))) == len(list(fields.glob("points_*.vtu")))
    a = prepare(load_case(path))
    last = None
    for last in a.steps():  # noqa: B007 - the final step is the one wanted
        pass
    frame = a.frame(last)
    term = a.problem.term("contact:anvil")
    p = frame.boundary_data["contact_pressure_Pa"]
    assert np.dot(term.boundary.weight, p) == pytest.approx(summary["metrics"]["contact_force_N"], rel=1e-10)
    assert np.abs(frame.boundary_data["contact_gap_m"]).max() < 1e-9  # the flat face on the plane
    assert frame.boundary.shape == (term.boundary.size, 2)


def test_contact_work_of_an_augmented_lagrangian_closes_the_energy_balance(tmp_path):
    """An elastic square pressed onto a rigid plane (planar, augmented Lagrangian): the Uzawa
    updates move the body by the penetration they remove, under the full contact force; the
    contact's work must follow (the last step's f^2 / 2k of a rigid constraint missed the balance
    by 4.8 %, the energy of the stiff penalty spring standing in for a rigid wall's zero)."""
    text = PLANAR_ELASTIC
    path = tmp_path / "planar.toml"
    path.write_text(text)
    summary = lmesim.run_case(path, tmp_path / "run")
    assert summary["status"] == "completed"
    assert summary["metrics"]["contact_force_N"] == pytest.approx(1000.0, rel=1e-8)
    assert summary["energy_balance"]["relative_residual"] < 1e-4  # measured 1.1e-5


PLANAR_ELASTIC = """
[case]
name = "planar"
analysis = "thermomechanical"

[geometry]
shape = "rectangle"
origin_m = [0.0, 0.0]
size_m = [0.01, 0.01]
divisions = [4, 4]
points_per_simplex = 1

[material]
preset = "P265GH_table_4_3"

[time]
end_s = 1.0
dt_s = 0.25

[output]
plots = false

[[bc]]
type = "contact_plane"
name = "floor"
region = "y_min"
point_m = [0.0, 0.0]
normal = [0.0, 1.0]

[[bc]]
type = "rigid_platen"
region = "y_max"
name = "ram"
component = "y"
force_N = -1000.0

[[bc]]
type = "displacement"
region = {box = [[0.0, 0.0], [0.0, 0.01]]}
x_m = 0.0
"""
