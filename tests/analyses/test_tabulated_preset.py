"""The tabulated P265GH preset in the coupled analysis (issue 16 item 3): a hot start in equilibrium
and a deliberate mismatch that expands by the tabulated thermal strain int alpha dT (EN 1993-1-2's
elongation), not by alpha dT / s with E at a twentieth of its room value."""

from __future__ import annotations

import csv
import json
import math

import pytest

from lmesim import run_case
from lmesim.materials import preset

R, L, T0 = 0.005, 0.01, 1100.0

CASE = f"""
[case]
name = "hot_start_tables"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = {R}
length_m = {L}
divisions = [3, 6]

[material]
preset = "P265GH_johnson_cook_tables"
{{extra}}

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


def _run(tmp_path, extra: str = "") -> tuple[dict, dict]:
    path = tmp_path / "hot.toml"
    path.write_text(CASE.format(extra=extra))
    summary = run_case(path, tmp_path / "run", progress=False)
    assert summary["status"] == "completed", summary["message"]
    with open(tmp_path / "run" / "history.csv", newline="") as f:
        rows = [{k: float(v) if k != "phase" else v for k, v in r.items()} for r in csv.DictReader(f)]
    return json.loads((tmp_path / "run" / "summary.json").read_text()), rows[-1]


def test_hot_start_with_tables_is_in_equilibrium(tmp_path):
    summary, last = _run(tmp_path)
    assert abs(last["u_r_m:corner"]) < 1e-12 * R and abs(last["u_z_m:corner"]) < 1e-12 * L
    assert abs(last["T_K:corner"] - T0) < 1e-9
    assert summary["energy_balance"]["relative_residual"] < 1e-3


def test_mismatch_expands_by_the_tabulated_thermal_strain(tmp_path):
    mat = preset("P265GH_johnson_cook_tables")
    eps = float(mat.thermal_strain(T0))  # from T_r = T_sf = 293.15 K: EN 1993-1-2's plateau, 1.1 % at 827 C
    assert eps == pytest.approx(1.1e-2, abs=3e-5)
    assert float(mat.modulus_factor(T0)) < 0.25  # E has fallen: alpha dT / s would be 4 times larger
    _summary, last = _run(tmp_path, "stress_free_temperature_K = 293.15")
    free = math.exp(eps) - 1.0
    assert last["u_r_m:corner"] == pytest.approx(free * R, rel=0.1)
    assert last["u_z_m:corner"] == pytest.approx(free * L, rel=0.1)


def test_a_failed_step_names_a_point_convex_in_temperature(tmp_path):
    """The run-time check behind the stall of the cooling weld (docs/materials.md): a converged step whose
    points have d2W/dT2 > 0 is noted (not warned: one such point converges), and a step that then fails
    says so with the time, the point and its temperature; concave points (the preset's) note nothing."""
    from types import SimpleNamespace

    import numpy as np

    from lmesim.app.runner import check_analysis
    from lmesim.solvers.adaptive import StepFailure

    path = tmp_path / "hot.toml"
    path.write_text(CASE.format(extra=""))
    analysis = check_analysis(path)
    analysis.build_model()
    m = analysis.disc.points.x.shape[0]

    def step(curvature, t):
        terms = SimpleNamespace(update=SimpleNamespace(d2WdT2=curvature), T=np.full(m, T0))
        analysis.note_concavity(SimpleNamespace(state=SimpleNamespace(time_s=t), terms=terms))

    def failing():
        yield 1
        raise StepFailure("step 2 from t = 0.03 s failed")

    step(np.full(m, -4e3), 0.01)
    assert analysis.stall_hint() == ""
    with pytest.raises(StepFailure, match=r"^step 2 from t = 0.03 s failed$"):
        list(analysis._stall_hinted(failing()))
    convex = np.full(m, -4e3)
    convex[m // 2] = 5.3e3
    step(convex, 0.02)
    assert analysis.warnings == []
    x = analysis.disc.points.x[m // 2]
    with pytest.raises(StepFailure) as failure:
        list(analysis._stall_hinted(failing()))
    text = str(failure.value)
    assert text.startswith("step 2 from t = 0.03 s failed; at t = 0.02 s the material point at X = (")
    assert "convex in temperature" in text and f"{x[0]:.4g}" in text and "5.3e+03" in text
    assert f"T = {T0:.1f} K" in text
    # a concave step after it clears the note: a later failure is not blamed on an old point
    step(np.full(m, -4e3), 0.03)
    with pytest.raises(StepFailure, match=r"^step 2 from t = 0.03 s failed$"):
        list(analysis._stall_hinted(failing()))
