"""Global balances and convergence with each gradient correction (issue: test-side correction).

Force balance: the reactions at the clamped nodes equal the applied load (``sum_a K u = 0``
over all rows, i.e. ``sum_a G~_a = 0`` at every material point). Energy balance: the heat
stored equals the heat put in through the boundary (``1^T K = 0``). Both hold to round-off
with the plain gradients and with the symmetric correction; the test-side correction
(``correction=True``) adds ``N_a xi_a`` to the test gradients, whose sum over the nodes of
a point is not zero, so it does NOT conserve: it is kept, documented as such
(docs/basis.md), and these tests assert the imbalance it makes. Convergence: second order
on perturbed sets with natural (traction / flux) boundaries.
"""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from lmesim.assembly.pattern import SparsityPattern
from lmesim.basis.body import BodyBasis
from lmesim.geometry.discretization import Discretization
from lmesim.geometry.nodesets import rectangle_nodes
from lmesim.geometry.regions import boundary_point_mask, node_mask
from lmesim.physics.analytic import cantilever_timoshenko
from lmesim.physics.conduction import boundary_load, capacity_matrix, conductivity_matrix
from lmesim.physics.elasticity import stiffness_matrix

E, NU = 2.0e11, 0.3  # Pa
CONDUCTIVITY, RHO_C = 50.0, 3.6e6  # W/(m K), J/(m^3 K)
OPTIONS = [False, True, "symmetric"]


def _dirichlet_solve(k, f, fixed, values):
    """Solve ``K u = f`` with ``u[fixed] = values``; returns u and the reactions ``K u - f``."""
    u = np.zeros(k.shape[0])
    u[fixed] = values
    free = ~fixed
    kc = k.tocsr()
    rhs = f[free] - kc[free][:, fixed] @ u[fixed]
    u[free] = spla.splu(kc[free][:, free].tocsc()).solve(rhs)
    return u, kc @ u - f


def _plate(correction, divisions=(16, 4), perturbation=0.3, seed=2):
    """Plate 4 m x 1 m clamped on x_min, sheared on x_max by 1 MPa (plane strain)."""
    disc = Discretization.build(rectangle_nodes([0.0, 0.0], [4.0, 1.0], divisions, perturbation, seed))
    bb = BodyBasis.build(disc, 1.8, correction=correction)
    k = stiffness_matrix(bb, SparsityPattern(bb.sf, 2), E, NU)
    shear = 1.0e6  # Pa
    g = boundary_point_mask(disc, "x_max")
    f = boundary_load(bb, np.column_stack([np.zeros(g.size), shear * g])).ravel()  # (2n,), N/m
    fixed = np.repeat(node_mask(disc, "x_min"), 2)
    _, reaction = _dirichlet_solve(k, f, fixed, 0.0)
    reaction = reaction.reshape(-1, 2)[node_mask(disc, "x_min")].sum(axis=0)  # (2,), N/m
    return reaction, shear * 1.0


def _strip(correction, steps=5, perturbation=0.3, seed=2):
    """Strip 1 m x 0.2 m, insulated, heated on x_min by 1e5 W/m^2; backward Euler.

    Returns (heat stored, heat put in), J/m.
    """
    disc = Discretization.build(rectangle_nodes([0.0, 0.0], [1.0, 0.2], [20, 4], perturbation, seed))
    bb = BodyBasis.build(disc, 1.8, correction=correction)
    pattern = SparsityPattern(bb.sf, 1)
    k = conductivity_matrix(bb, pattern, np.full(disc.points.count, CONDUCTIVITY))
    m = capacity_matrix(bb, pattern, np.full(disc.points.count, RHO_C))
    flux = 1.0e5 * boundary_point_mask(disc, "x_min")  # (g,), W/m^2 into the body
    f = boundary_load(bb, flux)  # (n,), W/m
    dt = 20.0  # s
    temp = np.full(disc.n_nodes, 293.15)
    start = m @ temp
    lu = spla.splu((m + dt * k).tocsc())
    for _ in range(steps):
        temp = lu.solve(m @ temp + dt * f)
    stored = float(np.sum(m @ temp - start))  # 1^T M (T - T0): sum_a N_a = 1
    return stored, steps * dt * float(f.sum())


@pytest.mark.parametrize("correction", OPTIONS)
def test_force_balance_on_an_irregular_set(correction):
    reaction, load = _plate(correction)
    residual = np.abs(reaction + np.array([0.0, load])) / load
    if correction is True:
        # the test-side correction does not conserve momentum (measured: 2-9 % here)
        assert residual.max() > 1e-3
    else:
        assert residual.max() < 1e-10


@pytest.mark.parametrize("correction", OPTIONS)
def test_energy_balance_on_an_irregular_set(correction):
    stored, heat_in = _strip(correction)
    error = abs(stored - heat_in) / heat_in
    if correction is True:
        assert error > 1e-4  # does not conserve energy
    else:
        assert error < 1e-10


def _rate(h, err):
    return np.polyfit(np.log(h), np.log(err), 1)[0]


def _cantilever_error(n, correction, perturbation=0.2, seed=1):
    """Timoshenko cantilever 8 m x 2 m: exact displacements on x_min, parabolic shear on x_max
    (natural), free faces y = +-1 m (natural, zero traction). Relative L2 displacement error."""
    length, depth, load, young = 8.0, 2.0, 1000.0, 1.0e7
    disc = Discretization.build(rectangle_nodes([0.0, -depth / 2], [length, depth], [4 * n, n], perturbation, seed))
    bb = BodyBasis.build(disc, 1.8, correction=correction)
    k = stiffness_matrix(bb, SparsityPattern(bb.sf, 2), young, NU)
    inertia = depth**3 / 12
    qx = disc.boundary.qx
    shear = load / (2 * inertia) * (depth**2 / 4 - qx[:, 1] ** 2) * boundary_point_mask(disc, "x_max")
    f = boundary_load(bb, np.column_stack([np.zeros_like(shear), shear])).ravel()
    clamp = node_mask(disc, "x_min")
    fixed = np.repeat(clamp, 2)
    exact_nodes = cantilever_timoshenko(disc.nodes, length, depth, load, young, NU)  # (n, 2)
    u, _ = _dirichlet_solve(k, f, fixed, exact_nodes[clamp].ravel())
    ue = cantilever_timoshenko(disc.points.x, length, depth, load, young, NU)
    uh = bb.sf.interpolate(u.reshape(-1, 2))
    w = disc.points.weight[:, None]
    return np.sqrt(np.sum(w * (uh - ue) ** 2) / np.sum(w * ue**2))


def _heat_error(n, correction, perturbation=0.2, seed=1):
    """Steady conduction, harmonic T = 300 + 10 (x^3 - 3 x y^2) K on [0, 2] x [0, 1]:
    T imposed on x_min, the exact flux k grad T . n on the three other sides (natural)."""
    disc = Discretization.build(rectangle_nodes([0.0, 0.0], [2.0, 1.0], [2 * n, n], perturbation, seed))
    bb = BodyBasis.build(disc, 1.8, correction=correction)
    k = conductivity_matrix(bb, SparsityPattern(bb.sf, 1), np.full(disc.points.count, CONDUCTIVITY))

    def exact(x):
        return 300.0 + 10.0 * (x[:, 0] ** 3 - 3 * x[:, 0] * x[:, 1] ** 2)

    bnd = disc.boundary
    x = bnd.qx
    grad = 10.0 * np.column_stack([3 * x[:, 0] ** 2 - 3 * x[:, 1] ** 2, -6 * x[:, 0] * x[:, 1]])
    q = CONDUCTIVITY * np.einsum("gi,gi->g", grad, bnd.normals[bnd.qfacet])  # W/m^2 into the body
    q *= ~boundary_point_mask(disc, "x_min")
    dirichlet = node_mask(disc, "x_min")
    t, _ = _dirichlet_solve(k, boundary_load(bb, q), dirichlet, exact(disc.nodes[dirichlet]))
    te = exact(disc.points.x) - 300.0
    w = disc.points.weight
    return np.sqrt(np.sum(w * (bb.sf.interpolate(t) - 300.0 - te) ** 2) / np.sum(w * te**2))


def test_symmetric_correction_converges_at_second_order_with_natural_boundaries():
    sizes = np.array([4, 8, 16])
    cantilever = [_cantilever_error(n, "symmetric") for n in sizes]
    heat = [_heat_error(n, "symmetric") for n in sizes]
    assert _rate(1.0 / sizes, cantilever) >= 1.8
    assert _rate(1.0 / sizes, heat) >= 1.8


def test_the_other_options_do_not_converge_at_second_order_with_natural_boundaries():
    # measured on these sets: test side, cantilever errors 7.9e-3, 4.5e-3, 1.5e-2 (rate -0.5)
    # and heat rate 1.3; no correction, heat rate 1.1 (the quadrature defect of Table 4.1)
    sizes = np.array([4, 8, 16])
    assert _rate(1.0 / sizes, [_cantilever_error(n, True) for n in sizes]) < 1.0
    assert _rate(1.0 / sizes, [_heat_error(n, True) for n in sizes]) < 1.8
    assert _rate(1.0 / sizes, [_heat_error(n, False) for n in sizes]) < 1.8
