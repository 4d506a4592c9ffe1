"""The coupled analysis's rigid platen and probes against the closed form of an elastic cylinder in compression.

An isothermal elastic cylinder (radius R, length L, axisymmetric ``rz_section`` on a
perturbed node set) on rollers (z_min: u_z = 0, free radially) is pressed by a frictionless
``rigid_platen`` on z_max, once driven by a displacement u and once by a force F. The
stress is uniaxial and the deformation homogeneous, so the closed form is

    F = E pi R^2 u / L,   u_z(r, z) = u z / L,   u_r(r, z) = -nu (u / L) r   (small strain).

The body reproduces the homogeneous field (linear consistency of the LME basis with the
symmetric gradient correction: the patch test), so the only difference from the small-strain
formula is the finite-strain model: with Hencky elasticity the exact solution is the
axial stretch lambda = 1 + u / L, Kirchhoff stress tau_zz = E ln(lambda) and Cauchy force
F = tau_zz pi R^2 / lambda; the lateral stretch is lambda^-nu. At a strain of 1e-4 these
differ from the small-strain values by about 1.5e-4 relative (ln(1 + e) / (1 + e) - e is
-1.5 e^2), so the small-strain check is at 1e-3 and the finite-strain one at 1e-7 (Newton's
tolerance 1e-10 and round-off; measured below 1e-9). A 1 % error in the reported force,
displacement or a probe value fails both.

The metrics are read from summary.json and the same values from the last row of history.csv,
as a user reads them; two probes at different radii and heights make a swap of the
displacement components, or of the probes, change every probe column.
"""

from __future__ import annotations

import csv
import json
import math

import pytest

from lmesim import run_case

E, NU, R, L, T0 = 200e9, 0.3, 0.01, 0.02, 350.0
STRAIN = -1e-4
U = STRAIN * L
AREA = math.pi * R**2
PROBES = {"mid": (0.6 * R, 0.5 * L), "upper": (0.3 * R, 0.8 * L)}

CASE = """
[case]
name = "cylinder"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = {R}
length_m = {L}
divisions = [3, 6]
perturbation = 0.2

[material]
name = "elastic steel"
density_kg_m3 = 7850.0
young_Pa = {E}
poisson = {NU}
conductivity_W_mK = 50.0
heat_capacity_J_kgK = 500.0

[[material.flow_stress]]
model = "linear"
yield_stress_Pa = 1e12
hardening_modulus_Pa = 0.0

[thermal]
mode = "isothermal"

[initial]
temperature_K = {T0}

[time]
end_s = 1.0
dt_s = 1.0

[solver]
newton_tol = 1e-10

[output]
plots = false

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[bc]]
type = "rigid_platen"
name = "top"
region = "z_max"
component = "z"
{drive}
{probes}
"""


def _hencky_force(u: float) -> float:
    stretch = 1.0 + u / L
    return E * math.log(stretch) * AREA / stretch


def _hencky_displacement(force: float) -> float:
    """Inverse of _hencky_force by Newton (monotone near 0)."""
    u = force * L / (E * AREA)
    for _ in range(50):
        h = 1e-6 * abs(u)
        u -= (_hencky_force(u) - force) / ((_hencky_force(u + h) - _hencky_force(u - h)) / (2 * h))
    return u


def _run(tmp_path, drive: str) -> tuple[dict, dict]:
    probes = "".join(f'\n[[probe]]\nname = "{n}"\npoint = [{x[0]}, {x[1]}]\n' for n, x in PROBES.items())
    path = tmp_path / "cylinder.toml"
    path.write_text(CASE.format(R=R, L=L, E=E, NU=NU, T0=T0, drive=drive, probes=probes))
    out = tmp_path / "run"
    summary = run_case(path, out, progress=False)
    assert summary["status"] == "completed", summary["message"]
    assert json.loads((out / "summary.json").read_text()) == summary
    with open(out / "history.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return summary["metrics"], {k: float(v) for k, v in rows[-1].items()}


def _small_strain_probe(r: float, z: float, u: float) -> dict[str, float]:
    return {"u_r_m": -NU * (u / L) * r, "u_z_m": u * z / L, "T_K": T0}


def _hencky_probe(r: float, z: float, u: float) -> dict[str, float]:
    stretch = 1.0 + u / L
    return {"u_r_m": (stretch**-NU - 1.0) * r, "u_z_m": u * z / L, "T_K": T0}


def _check(metrics: dict, last: dict, u: float, force: float, *, scale_force: float = 1.0,
           scale_u: float = 1.0, swap: bool = False) -> None:
    """The closed forms against the outputs (``scale_*`` / ``swap``: the mutations the checks must catch)."""
    for values in (metrics, last):
        reported_u = scale_u * values["platen_u_m:top"]
        reported_f = scale_force * values["platen_force_N:top"]
        assert reported_u == pytest.approx(u, rel=1e-3)
        assert reported_f == pytest.approx(E * AREA * reported_u / L, rel=1e-3)  # small strain
        assert reported_f == pytest.approx(_hencky_force(reported_u), rel=1e-7)  # finite strain (Hencky)
    for name, (r, z) in PROBES.items():
        got = {q: last[f"{q}:{name}"] for q in ("u_r_m", "u_z_m", "T_K")}
        if swap:
            got["u_r_m"], got["u_z_m"] = got["u_z_m"], got["u_r_m"]
        small, exact = _small_strain_probe(r, z, u), _hencky_probe(r, z, u)
        for q in got:
            assert got[q] == pytest.approx(small[q], rel=1e-3), (name, q)
            assert got[q] == pytest.approx(exact[q], rel=1e-7, abs=1e-12 * abs(U)), (name, q)


def test_displacement_driven_platen_force_and_probes_match_the_closed_form(tmp_path):
    metrics, last = _run(tmp_path, f"displacement_m = {U}")
    assert metrics["platen_u_m:top"] == pytest.approx(U, rel=1e-12)
    assert metrics["platen_force_N:top"] < 0.0  # compression: the force acts along -z, like u
    _check(metrics, last, U, _hencky_force(U))
    for mutation in ({"scale_force": 1.01}, {"scale_force": 0.99}, {"swap": True}):
        with pytest.raises(AssertionError):
            _check(metrics, last, U, _hencky_force(U), **mutation)


def test_force_driven_platen_displacement_and_probes_match_the_closed_form(tmp_path):
    force = E * AREA * STRAIN  # small-strain force of the strain 1e-4
    metrics, last = _run(tmp_path, f"force_N = {force}")
    assert metrics["platen_force_N:top"] == pytest.approx(force, rel=1e-9)
    u = _hencky_displacement(force)
    assert u == pytest.approx(U, rel=1e-3)
    assert metrics["platen_u_m:top"] == pytest.approx(u, rel=1e-7)
    _check(metrics, last, u, force)
    for mutation in ({"scale_u": 1.01}, {"scale_force": 1.01}, {"swap": True}):
        with pytest.raises(AssertionError):
            _check(metrics, last, u, force, **mutation)
