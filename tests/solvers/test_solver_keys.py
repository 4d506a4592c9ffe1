"""The ``[solver]`` case keys reach the problems, and every choice gives the same answer."""

import json

import pytest

from lmesim.analyses.solver_keys import LINEAR_SOLVER_KEYS, solver_options
from lmesim.app.cli import main
from lmesim.app.runner import prepare
from lmesim.io.case import load_case
from lmesim.solvers.linear import AMG_TOL

STEADY = """
[case]
name = "plate"
analysis = "thermal_steady"

[geometry]
shape = "rectangle"
size_m = [0.3, 0.1]
divisions = [12, 4]
perturbation = 0.2

[material]
conductivity_W_mK = 46.0

[[bc]]
type = "temperature"
region = "x_min"
value_K = 500.0

[[bc]]
type = "convection"
region = "x_max"
h_W_m2K = 50.0
air_temperature_K = 293.15
"""

TRANSIENT = STEADY.replace('analysis = "thermal_steady"', 'analysis = "thermal_transient"').replace(
    "conductivity_W_mK = 46.0", "conductivity_W_mK = 46.0\ndensity_kg_m3 = 7850.0\nheat_capacity_J_kgK = 500.0") + """
[time]
end_s = 600.0
dt_s = 100.0
dt_initial_s = 10.0
growth = 1.5
"""

ELASTIC = """
[case]
name = "beam"
analysis = "elastic_static"

[geometry]
shape = "rectangle"
size_m = [0.3, 0.1]
divisions = [12, 4]
perturbation = 0.2

[material]
young_Pa = 200.0e9
poisson = 0.3

[[bc]]
type = "displacement"
region = "x_min"
x_m = 0.0
y_m = 0.0

[[bc]]
type = "traction"
region = "x_max"
y_Pa = -1.0e6
"""

CASES = {"steady": (STEADY, "final_T_max_K"), "transient": (TRANSIENT, "final_T_max_K"),
         "elastic": (ELASTIC, "max_displacement_m")}


def _case(tmp_path, text, solver):
    path = tmp_path / "case.toml"
    path.write_text(text + (f'\n[solver]\nlinear_solver = "{solver}"\namg_tol = 1e-12\n' if solver else ""))
    return path


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_linear_solver_gives_the_same_run(tmp_path, name):
    text, metric = CASES[name]
    values = {}
    for solver in (None, "auto", "direct", "amg"):
        out = tmp_path / f"out_{solver}"
        assert main(["run", str(_case(tmp_path, text, solver)), "--out", str(out), "--no-progress"]) == 0
        values[solver] = json.loads((out / "summary.json").read_text())["metrics"][metric]
    assert values[None] == values["direct"] == values["auto"]  # small: auto is SuperLU
    assert values["amg"] == pytest.approx(values["direct"], rel=1e-9)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_keys_reach_the_problem(tmp_path, name):
    analysis = prepare(load_case(_case(tmp_path, CASES[name][0], "amg")))
    assert analysis.problem.linear_solver == "amg"
    assert analysis.problem.amg_tol == 1e-12
    default = prepare(load_case(_case(tmp_path, CASES[name][0], None)))
    assert (default.problem.linear_solver, default.problem.amg_tol) == ("auto", AMG_TOL)


def test_solver_options_defaults():
    assert solver_options({}) == {"linear_solver": "auto", "amg_tol": AMG_TOL}
    assert set(LINEAR_SOLVER_KEYS) == {"linear_solver", "amg_tol"}
