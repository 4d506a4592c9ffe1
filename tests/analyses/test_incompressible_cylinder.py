"""The thick cylinder at Poisson's ratio 0.4999 through the thermomechanical analysis (issue 16).

The case of ``examples/lame_cylinder.toml`` (axisymmetric, plane strain u_z = 0 on both ends,
10 MPa internal pressure as a dead traction) run by the finite-strain coupled solver,
isothermal, with an elastic material (a yield stress far above the stresses). At a strain of
about 1e-4 the finite-strain answer equals the small-strain Lamé displacement to about 1e-4,
so the displacement of the inner and outer probes must match
:func:`lmesim.physics.analytic.lame_cylinder` within 1 % at 1, 3 and 6 material points per
triangle with the default nodal-patch volumetric form (Newton tolerance 1e-6: the residual's
round-off floor at this Poisson's ratio is about 3e-8, measured with either form). The thesis's pointwise form misses it
by about a third at 3 points per triangle (the test of the test).
"""

from __future__ import annotations

import csv

import pytest

from lmesim import run_case
from lmesim.physics.analytic import lame_cylinder

R_IN, R_OUT, P, E, NU = 0.10, 0.20, 10e6, 200e9, 0.4999

CASE = """
[case]
name = "lame_tm"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_inner_m = {r_in}
r_outer_m = {r_out}
length_m = 0.05
divisions = [10, 5]
points_per_simplex = {points}

[basis]
volumetric = "{volumetric}"

[material]
name = "incompressible elastic"
density_kg_m3 = 7850.0
young_Pa = {E}
poisson = {NU}
conductivity_W_mK = 50.0
heat_capacity_J_kgK = 500.0

[[material.flow_stress]]
model = "linear"
yield_stress_Pa = 1e12

[thermal]
mode = "isothermal"

[time]
end_s = 1.0
dt_s = 1.0

[solver]
# at nu = 0.4999 the bulk modulus is 1.7e4 times the shear modulus: the round-off of kappa log J
# (1e-16 on log J) puts a floor of about 3e-8 under the scaled residual, above the default 1e-8
newton_tol = 1e-6

[output]
plots = false

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[bc]]
type = "displacement"
region = "z_max"
z_m = 0.0

[[bc]]
type = "traction"
region = "r_min"
r_Pa = {P}

[[probe]]
name = "inner"
point = [{r_in}, 0.025]

[[probe]]
name = "outer"
point = [{r_out}, 0.025]
"""


def _run(tmp_path, points: int, volumetric: str = "nodal_patch") -> dict[str, float]:
    path = tmp_path / f"lame_{points}_{volumetric}.toml"
    path.write_text(CASE.format(r_in=R_IN, r_out=R_OUT, P=P, E=E, NU=NU, points=points, volumetric=volumetric))
    out = tmp_path / f"run_{points}_{volumetric}"
    summary = run_case(path, out, progress=False)
    assert summary["status"] == "completed", summary["message"]
    with open(out / "history.csv", newline="") as f:
        last = list(csv.DictReader(f))[-1]
    return {k: float(v) for k, v in last.items() if k != "phase"}


@pytest.mark.parametrize("points", [1, 3, 6])
def test_thermomechanical_cylinder_reaches_lame(tmp_path, points):
    last = _run(tmp_path, points)
    (u_in, u_out), _, _ = lame_cylinder([R_IN, R_OUT], R_IN, R_OUT, P, E, NU)
    assert last["u_r_m:inner"] == pytest.approx(u_in, rel=0.01)
    assert last["u_r_m:outer"] == pytest.approx(u_out, rel=0.01)


def test_pointwise_form_locks_in_the_thermomechanical_analysis(tmp_path):
    last = _run(tmp_path, 3, "pointwise")
    (u_in, _), _, _ = lame_cylinder([R_IN, R_OUT], R_IN, R_OUT, P, E, NU)
    assert last["u_r_m:inner"] < 0.8 * u_in
