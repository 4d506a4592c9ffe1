"""``lmesim check -v`` reports what each [[bc]] acts on, and boxes that split a face carry its whole load.

The case of issue 15: a heat flux on the end face of a cylinder (R = 5 mm, nodes every 1 mm)
given as two boxes meeting at r = 2.5 mm, inside the 2-3 mm facet. The report names each
condition's nodes and boundary area (full turn); the two areas add up to pi R^2, and the
heat a coupled step takes in through the two boxes equals that through one box over the
face, to round-off (before the fix the 2-3 mm facet was lost: 17 % less heat).
"""

from __future__ import annotations

import math
import re

import pytest

from lmesim import run_case
from lmesim.app.cli import main

R, L, FLUX = 0.005, 0.01, 1.0e5

CASE = """
[case]
name = "split_flux"
analysis = "thermomechanical"

[geometry]
shape = "rz_section"
r_outer_m = {R}
length_m = {L}
divisions = [5, 4]
points_per_simplex = 1

[material]
preset = "P265GH_table_4_3"

[time]
end_s = 1.0
dt_s = 1.0

[output]
plots = false

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0
{fluxes}
"""

SPLIT = [[[0.0, L], [0.0025, L]], [[0.0025, L], [R, L]]]


def _flux(box) -> str:
    return f'\n[[bc]]\ntype = "heat_flux"\nregion = {{box = {box}}}\nvalue_W_m2 = {FLUX}\n'


def _case(tmp_path, boxes, name="case.toml"):
    path = tmp_path / name
    path.write_text(CASE.format(R=R, L=L, fluxes="".join(_flux(b) for b in boxes)))
    return path


@pytest.mark.parametrize("before", [True, False], ids=["lmesim -v check", "lmesim check -v"])
def test_check_verbose_reports_nodes_and_areas_of_each_condition(tmp_path, capsys, before):
    path = str(_case(tmp_path, SPLIT))
    assert main(["-v", "check", path] if before else ["check", "-v", path]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.lstrip().startswith("[[bc]]")]
    assert len(lines) == 3, out
    assert lines[0].strip().startswith("[[bc]] #1 displacement on z_min: 6 node(s)")
    areas = []
    for line, nodes in zip(lines[1:], (3, 3), strict=True):  # r = 0, 1, 2 mm and r = 3, 4, 5 mm
        m = re.search(r"heat_flux on box .*: (\d+) node\(s\); boundary in the region: ([0-9.e+-]+) m\^2 \(full turn; ",
                      line)
        assert m, line
        assert int(m.group(1)) == nodes
        areas.append(float(m.group(2)))
    # the split facet's quadrature points go to the box on their side: the part of the lower box lies between
    # the areas of its whole facets (r <= 2 mm) and those with the split facet (r <= 3 mm)
    assert math.pi * 0.002**2 < areas[0] < math.pi * 0.003**2
    assert sum(areas) == pytest.approx(math.pi * R**2, rel=1e-5)  # printed to 6 digits


def test_check_without_verbose_prints_one_line(tmp_path, capsys):
    assert main(["check", str(_case(tmp_path, SPLIT))]) == 0
    assert len(capsys.readouterr().out.strip().splitlines()) == 1


def test_split_boxes_take_in_the_heat_of_one_box(tmp_path):
    heat = []
    for i, boxes in enumerate((SPLIT, [[[0.0, L], [R, L]]])):
        summary = run_case(_case(tmp_path, boxes, f"case{i}.toml"), tmp_path / f"run{i}", progress=False)
        assert summary["status"] == "completed", summary["message"]
        heat.append(summary["energy_balance"]["heat_in_J"])
    assert heat[1] == pytest.approx(FLUX * math.pi * R**2 * 1.0, rel=1e-12)  # q A dt
    assert heat[0] == pytest.approx(heat[1], rel=1e-12)


def test_a_box_that_catches_no_boundary_point_is_one_line_naming_the_bc(tmp_path, capsys):
    path = _case(tmp_path, [[[0.001, 0.002], [0.004, 0.003]]])  # inside the body, off every boundary point
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "[[bc]] #2" in err and "region" in err and "no boundary quadrature point" in err


def test_check_verbose_names_phases_contact_method_and_platen_drive(capsys):
    from lmesim.app.examples import examples_dir

    assert main(["check", "-v", str(examples_dir() / "upsetting_contact_phases.toml")]) == 0
    out = capsys.readouterr()
    text = out.out + out.err
    assert "contact_plane on z_min: 6 node(s)" in text and "augmented_lagrangian, nodal C = 10 m" in text
    assert "phases press; 'ram', force-driven" in text and "phases hold; 'ram', held" in text
