"""Axisymmetric bodies hold u_r = 0 on the axis r = 0 (both the coupled and the elastic analysis).

Left free, the axis node at the centre of the Taylor bar's impact face moved out by 0.77 mm
(a hole in a solid bar); in a solid cylinder under uniform axial stress u_r = -nu eps_zz r
is zero there exactly.
"""

import numpy as np

from lmesim.app.examples import examples_dir
from lmesim.app.runner import prepare
from lmesim.io.case import load_case


def _axis(analysis):
    return analysis.axis_nodes()


def test_coupled_taylor_bar_keeps_its_axis_on_the_axis():
    analysis = prepare(load_case(examples_dir() / "taylor_bar.toml",
                                 {"geometry": {"divisions": [3, 12]}, "time": {"end_s": 3e-6, "dt_max_s": 1e-6}}))
    *_, last = analysis.steps()
    u, _ = analysis.body.split(last.state["state"].z)
    axis = _axis(analysis)
    assert axis.sum() == 13
    assert np.abs(u[:, 0]).max() > 1e-5  # the mushroom spreads radially
    np.testing.assert_array_equal(u[axis, 0], 0.0)


ELASTIC = """
[case]
name = "cylinder"
analysis = "elastic_static"

[geometry]
shape = "rz_section"
r_outer_m = 0.01
length_m = 0.04
divisions = [4, 8]

[material]
young_Pa = 200e9
poisson = 0.3

[[bc]]
type = "displacement"
region = "z_min"
z_m = 0.0

[[bc]]
type = "traction"
region = "z_max"
z_Pa = -1.0e8
"""


def test_elastic_solid_cylinder_holds_its_axis_and_matches_uniaxial_stress(tmp_path):
    path = tmp_path / "cylinder.toml"
    path.write_text(ELASTIC)
    analysis = prepare(load_case(path))
    analysis.build_model()
    u = analysis.problem.solve().reshape(-1, 2)
    axis = _axis(analysis)
    assert axis.sum() == 9
    np.testing.assert_array_equal(u[axis, 0], 0.0)
    # uniform uniaxial stress: u_r = -nu sigma r / E, u_z = sigma z / E
    x = analysis.disc.nodes
    np.testing.assert_allclose(u[:, 0], 0.3 * 1e8 * x[:, 0] / 200e9, atol=1e-3 * 0.3 * 1e8 * 0.01 / 200e9)


def test_a_radial_displacement_on_the_axis_is_refused(tmp_path):
    import pytest

    from lmesim.app.runner import check_case
    from lmesim.core.errors import CaseError

    path = tmp_path / "cylinder.toml"
    path.write_text(ELASTIC.replace('region = "z_min"\nz_m = 0.0', 'region = "z_min"\nz_m = 0.0\nr_m = 0.001'))
    with pytest.raises(CaseError, match=r"\[\[bc\]\] #1: r_m on nodes of the axis r = 0"):
        check_case(path)
    path.write_text(ELASTIC.replace('region = "z_min"\nz_m = 0.0', 'region = "z_min"\nz_m = 0.0\nr_m = 0.0'))
    check_case(path)  # zero is what the axis holds anyway
