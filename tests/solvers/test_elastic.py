"""Linear elasticity against analytic solutions: plane strain and axisymmetric."""

import numpy as np
import pytest

from lmesim.basis.body import BodyBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes, rz_section_nodes
from lmesim.geometry.regions import boundary_point_mask, node_mask
from lmesim.physics.analytic import cantilever_timoshenko, lame_cylinder
from lmesim.physics.conditions import NodalValue, Traction
from lmesim.physics.elasticity import displacement_gradient, stress
from lmesim.solvers.elastic import ElasticProblem

E, NU = 1.0e7, 0.3


def _rate(h, err):
    return np.polyfit(np.log(h), np.log(err), 1)[0]


def _cantilever_error(n, length=8.0, depth=2.0, load=1000.0, correction=True):
    disc = Discretization.build(rectangle_nodes([0, -depth / 2], [length, depth], [4 * n, n]))
    bb = BodyBasis.build(disc, 1.8, correction=correction)
    clamp = node_mask(disc, "x_min")

    def exact(i):
        return lambda x, t: cantilever_timoshenko(x, length, depth, load, E, NU)[:, i]

    inertia = depth**3 / 12

    def shear(x, t):
        return load / (2 * inertia) * (depth**2 / 4 - x[:, 1] ** 2)

    problem = ElasticProblem(bb, E, NU, [NodalValue(clamp, exact(i), i) for i in range(2)],
                             [Traction(boundary_point_mask(disc, "x_max"), [0.0, shear])])
    u = bb.sf.interpolate(problem.solve())
    ue = cantilever_timoshenko(disc.points.x, length, depth, load, E, NU)
    w = disc.points.weight[:, None]
    return np.sqrt(np.sum(w * (u - ue) ** 2) / np.sum(w * ue**2))


def test_plane_strain_cantilever_converges_at_second_order():
    sizes = np.array([4, 8, 16])
    errors = [_cantilever_error(n) for n in sizes]
    assert errors[-1] < 3e-3
    assert 1.8 < _rate(2.0 / sizes, errors) < 2.3


def _lame(n, r_in=0.1, r_out=0.2, height=0.05, pressure=1e6, correction=True):
    disc = Discretization.build(rz_section_nodes(r_in, r_out, 0.0, height, [2 * n, n]),
                                kind="axisymmetric")
    bb = BodyBasis.build(disc, 1.8, correction=correction)
    problem = ElasticProblem(
        bb, E, NU,
        [NodalValue(node_mask(disc, "z_min"), 0.0, 1), NodalValue(node_mask(disc, "z_max"), 0.0, 1)],
        [Traction(boundary_point_mask(disc, "r_min"), [pressure, 0.0])],
    )
    u = problem.solve()
    ue, srr, stt = lame_cylinder(disc.points.x[:, 0], r_in, r_out, pressure, E, NU)
    w = disc.points.weight
    err = np.sqrt(np.sum(w * (bb.sf.interpolate(u)[:, 0] - ue) ** 2) / np.sum(w * ue**2))
    sig = stress(displacement_gradient(bb, u), E, NU)
    stress_err = np.sqrt(np.sum(w * (sig[:, 2, 2] - stt) ** 2) / np.sum(w * stt**2))
    return err, stress_err, problem, u


def test_axisymmetric_lame_cylinder_converges_at_second_order():
    sizes = np.array([4, 8, 16])
    results = [_lame(n) for n in sizes]
    errors = [r[0] for r in results]
    assert errors[-1] < 1e-4
    assert 1.8 < _rate(0.1 / sizes, errors) < 2.3
    assert results[-1][1] < 1e-2  # hoop stress


def test_axisymmetric_reaction_is_the_full_ring_force():
    # Axial reaction on z_min balances nothing here (u_z = 0 both ends, no axial load),
    # but the radial load integrates to p * 2 pi r_in * H over the full turn.
    _, _, problem, u = _lame(6)
    f = problem.load(0.0)
    assert np.isclose(f[:, 0].sum(), 1e6 * 2 * np.pi * 0.1 * 0.05, rtol=1e-12)


@pytest.mark.parametrize("correction", [True, "symmetric"])
def test_3d_bar_under_uniaxial_traction_is_exact_on_a_perturbed_set(correction):
    """3D: a box pulled by a uniform traction on x_max, symmetry supports on the three
    min faces. The exact field is linear, u = sigma/E (x, -nu y, -nu z), which the LME basis
    reproduces and the corrected gradients integrate exactly, so the error is round-off."""
    from lmesim.geometry.nodesets import grid_nodes

    nodes = grid_nodes([0.0, 0.0, 0.0], [2.0, 1.0, 1.0], [4, 2, 2], 0.2, 7)
    disc = Discretization.build(nodes, points_per_simplex=4)
    bb = BodyBasis.build(disc, 1.8, correction=correction)
    sigma = 1e5
    fixed = [NodalValue(node_mask(disc, face), 0.0, i) for i, face in enumerate(("x_min", "y_min", "z_min"))]
    problem = ElasticProblem(bb, E, NU, fixed, [Traction(boundary_point_mask(disc, "x_max"), [sigma, 0.0, 0.0])])
    u = problem.solve()
    exact = sigma / E * disc.nodes * np.array([1.0, -NU, -NU])
    at_points = bb.sf.interpolate(u)
    exact_points = sigma / E * disc.points.x * np.array([1.0, -NU, -NU])
    assert np.abs(at_points - exact_points).max() < 1e-9 * np.abs(exact).max()
    s = stress(displacement_gradient(bb, u), E, NU)
    np.testing.assert_allclose(s[:, 0, 0], sigma, rtol=1e-8)
    assert np.abs(s[:, 1:, 1:]).max() < 1e-8 * sigma
