"""CLI behaviour: runs, checks, the shipped list, and bad input (exit code 2)."""

import json
from pathlib import Path

import meshio
import numpy as np
import pytest

from lmesim.app.cli import main

PLATE = """
[case]
name = "plate"
analysis = "thermal_transient"

[geometry]
shape = "rectangle"
origin_m = [0.0, 0.0]
size_m = [0.3, 0.1]
divisions = [9, 3]

[basis]
gamma = 1.8

[material]
density_kg_m3 = 7850.0
conductivity_W_mK = 46.0
heat_capacity_J_kgK = 500.0

[[bc]]
type = "temperature"
region = "x_min"
value_K = 793.15

[time]
end_s = 100.0
dt_s = 10.0

[[probe]]
name = "mid"
point = [0.05, 0.05]
"""


def _write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_run_writes_a_complete_run_directory(tmp_path, capsys):
    case = _write(tmp_path, PLATE)
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == 10
    header = (out / "history.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["time_s", "T_K:mid"]
    assert (out / "fields" / "nodes.pvd").exists() and (out / "fields" / "points.pvd").exists()
    assert list((out / "plots").glob("*.png"))
    assert "completed" in capsys.readouterr().out


def test_check_and_cases(tmp_path, capsys):
    assert main(["check", str(_write(tmp_path, PLATE))]) == 0
    assert main(["cases"]) == 0
    assert "conduction_plate" in capsys.readouterr().out
    assert main(["materials"]) == 0
    out = capsys.readouterr().out
    assert "P265GH_johnson_cook" in out and "Table 5.2" in out


BAD_CASES = {
    "unknown key": (PLATE.replace("gamma = 1.8", "gamma = 1.8\nbeta = 2.0"), "unknown key 'beta'"),
    "wrong unit": (PLATE.replace("value_K = 793.15", "value_C = 520.0"), "unknown key 'value_C'"),
    "wrong type": (PLATE.replace("end_s = 100.0", 'end_s = "100 s"'), "end_s = '100 s' must be a number"),
    "negative conductivity": (PLATE.replace("conductivity_W_mK = 46.0", "conductivity_W_mK = -46.0"),
                              "conductivity_W_mK = -46.0 must be > 0"),
    "negative density": (PLATE.replace("density_kg_m3 = 7850.0", "density_kg_m3 = -1.0"),
                         "density_kg_m3 = -1.0 must be > 0"),
    "zero gamma": (PLATE.replace("gamma = 1.8", "gamma = 0.0"), "gamma = 0.0 must be in [0.2, 50.0]"),
    "probe outside": (PLATE.replace("point = [0.05, 0.05]", "point = [0.5, 0.05]"),
                      "'mid' point [0.5, 0.05] m lies outside the body"),
    "missing mesh": (PLATE.replace('shape = "rectangle"\norigin_m = [0.0, 0.0]\nsize_m = [0.3, 0.1]\n'
                                   'divisions = [9, 3]', 'shape = "mesh"\nfile = "nowhere.msh"'), "mesh file"),
    "divisions with a mesh file": (PLATE.replace('shape = "rectangle"', 'shape = "mesh"\nfile = "a.msh"'),
                                   "divisions does not apply to shape = 'mesh'"),
    "bad region": (PLATE.replace('region = "x_min"', 'region = "left"'), "unknown region 'left'"),
}


@pytest.mark.parametrize("label", sorted(BAD_CASES))
@pytest.mark.parametrize("command", ["run", "check"])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, label, command):
    text, expected = BAD_CASES[label]
    case = _write(tmp_path, text)
    out = tmp_path / "out"
    args = [command, str(case)] + (["--out", str(out), "--no-progress"] if command == "run" else [])
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert expected in err, err
    assert str(case) in err
    assert not out.exists()


def _mesh_case(tmp_path, points, triangles):
    mesh_path = tmp_path / "body.vtu"
    meshio.write(mesh_path, meshio.Mesh(np.asarray(points, float), [("triangle", np.asarray(triangles))]))
    return _write(tmp_path, PLATE.replace('shape = "rectangle"\norigin_m = [0.0, 0.0]\nsize_m = [0.3, 0.1]\n'
                                          'divisions = [9, 3]', 'shape = "mesh"\nfile = "body.vtu"')
                  .replace("point = [0.05, 0.05]", "point = [0.2, 0.2]"))


def test_fewer_than_d_plus_one_nodes(tmp_path, capsys):
    case = _mesh_case(tmp_path, [[0, 0, 0], [1, 0, 0]], [[0, 1, 1]])
    assert main(["check", str(case)]) == 2
    assert "need at least 3 nodes in 2D, got 2" in capsys.readouterr().err


def test_duplicate_nodes(tmp_path, capsys):
    pts = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]]
    case = _mesh_case(tmp_path, pts, [[0, 1, 2], [4, 3, 2]])
    assert main(["check", str(case)]) == 2
    assert "duplicate nodes 1 and 4" in capsys.readouterr().err


def test_gmsh_mesh_runs(tmp_path):
    from scipy.spatial import Delaunay

    from lmesim.geometry.nodesets import rectangle_nodes

    nodes = rectangle_nodes([0, 0], [0.3, 0.1], [9, 3], 0.2, 1)
    tri = Delaunay(nodes).simplices
    pts = np.column_stack([nodes, np.zeros(len(nodes))])
    meshio.write(tmp_path / "plate.msh", meshio.Mesh(pts, [("triangle", tri)]), file_format="gmsh22",
                 binary=False)
    case = _write(tmp_path, PLATE.replace('shape = "rectangle"\norigin_m = [0.0, 0.0]\nsize_m = [0.3, 0.1]\n'
                                          'divisions = [9, 3]', 'shape = "mesh"\nfile = "plate.msh"'))
    assert main(["run", str(case), "--out", str(tmp_path / "o"), "--no-progress"]) == 0


ELASTIC_MESH = """
[case]
name = "bar"
analysis = "elastic_static"

[geometry]
shape = "mesh"
file = "bar.msh"

[material]
preset = "P265GH_table_4_3"

[[bc]]
type = "displacement"
region = "x_min"
x_m = 0.0

[[bc]]
type = "displacement"
region = "y_min"
y_m = 0.0

[[bc]]
type = "traction"
region = "x_max"
x_Pa = 1.0e8

[[probe]]
name = "end"
point = [0.3, 0.05]
"""


def test_elastic_run_from_a_gmsh_file_writes_displacement_columns(tmp_path):
    """A mesh-file elastic run (the u columns once went missing) with a preset's elastic constants."""
    from scipy.spatial import Delaunay

    from lmesim.geometry.nodesets import rectangle_nodes

    nodes = rectangle_nodes([0, 0], [0.3, 0.1], [12, 4], 0.2, 2)
    pts = np.column_stack([nodes, np.zeros(len(nodes))])
    meshio.write(tmp_path / "bar.msh", meshio.Mesh(pts, [("triangle", Delaunay(nodes).simplices)]),
                 file_format="gmsh22", binary=False)
    case = _write(tmp_path, ELASTIC_MESH)
    assert main(["run", str(case), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    header = (tmp_path / "o" / "history.csv").read_text().splitlines()[0].split(",")
    assert {"u_x_m:end", "u_y_m:end"} <= set(header)
    row = (tmp_path / "o" / "history.csv").read_text().splitlines()[1].split(",")
    u_end = float(row[header.index("u_x_m:end")])
    # plane strain bar with free lateral faces: u_x = (1 - nu^2) sigma L / E
    np.testing.assert_allclose(u_end, (1 - 0.29**2) * 1e8 * 0.3 / 200e9, rtol=1e-8)


def test_a_closed_standard_output_does_not_fail_a_completed_run(tmp_path):
    """``lmesim run CASE --out DIR | head -c 0``: the run is complete, exit 0, no traceback."""
    import subprocess
    import sys

    from tests.plate_case import plate_case

    case = tmp_path / "plate.toml"
    case.write_text(plate_case("pipe", output="plots = false"))
    proc = subprocess.Popen([sys.executable, "-m", "lmesim.app.cli", "run", str(case), "--out", str(tmp_path / "run"),
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader has gone before the run prints its line
    err = proc.stderr.read().decode()
    assert proc.wait() == 0, err
    assert "Traceback" not in err and "BrokenPipe" not in err
    assert (tmp_path / "run" / "summary.json").is_file()


def test_closed_pipes_and_streams_are_not_errors(tmp_path):
    """``lmesim cases | head -c 0``, a run whose stderr (progress bar) is a closed pipe, ``lmesim run ... >&-``."""
    import subprocess
    import sys

    from tests.plate_case import plate_case

    case = tmp_path / "plate.toml"
    case.write_text(plate_case("pipes", end_s=2000.0, output="plots = false"))
    cli = [sys.executable, "-m", "lmesim.app.cli"]
    for args in (["cases"], ["materials"], ["check", str(case)]):
        proc = subprocess.Popen(cli + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        proc.stdout.close()
        err = proc.stderr.read().decode()
        assert proc.wait() == 0 and "Traceback" not in err and "Broken pipe" not in err, (args, err)
    both = subprocess.Popen(cli + ["run", str(case), "--out", str(tmp_path / "bar")], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT)
    both.stdout.close()  # the progress bar's stream has gone: the run goes on without it
    assert both.wait() == 0
    assert '"status": "completed"' in (tmp_path / "bar" / "summary.json").read_text()
    closed = subprocess.run(cli + ["run", str(case), "--out", str(tmp_path / "closed"), "--no-progress"],
                            stdout=None, stderr=subprocess.PIPE, text=True, close_fds=True,
                            preexec_fn=lambda: __import__("os").close(1))
    assert closed.returncode == 0, closed.stderr
    assert "Traceback" not in closed.stderr
