"""Simplex quadrature rules against integrals typed from the math.

Reference simplices: the segment [0, 1], the triangle (0,0), (1,0), (0,1) and the
tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1). Monomial integrals over them:

    segment:      int x^i            = 1 / (i + 1)
    triangle:     int x^i y^j        = i! j! / (i + j + 2)!
    tetrahedron:  int x^i y^j z^k    = i! j! k! / (i + j + k + 3)!
"""

from __future__ import annotations

import itertools
from math import factorial

import numpy as np
import pytest

from lmesim.geometry.quadrature import (
    SUPPORTED_POINTS,
    characteristic_length,
    simplex_measures,
    simplex_rule,
)

MEASURE = {1: 1.0, 2: 0.5, 3: 1.0 / 6.0}

# (dim, points) -> polynomial degree the rule claims in its docstring.
DEGREE = {
    (1, 1): 1,
    (1, 2): 3,
    (1, 3): 5,
    (1, 4): 7,
    (2, 1): 1,
    (2, 3): 2,
    (2, 4): 3,
    (2, 6): 4,
    (3, 1): 1,
    (3, 4): 2,
}
RULES = sorted(DEGREE)


def exact_monomial(exponents: tuple[int, ...]) -> float:
    num = 1.0
    for e in exponents:
        num *= factorial(e)
    return num / factorial(sum(exponents) + len(exponents))


def rule_monomial(dim: int, npoints: int, exponents: tuple[int, ...]) -> float:
    bary, w = simplex_rule(dim, npoints)
    x = bary[:, 1:]  # reference coordinates: the barycentric weights of vertices 1..d
    return float(np.sum(MEASURE[dim] * w * np.prod(x ** np.array(exponents), axis=1)))


def monomials(dim: int, degree: int):
    for exps in itertools.product(range(degree + 1), repeat=dim):
        if sum(exps) == degree:
            yield exps


def test_exact_formula_typed_values():
    # A few values typed by hand, so a slip in exact_monomial cannot hide a wrong rule.
    assert exact_monomial((0, 0)) == pytest.approx(1 / 2)
    assert exact_monomial((1, 0)) == pytest.approx(1 / 6)
    assert exact_monomial((2, 0)) == pytest.approx(1 / 12)
    assert exact_monomial((1, 1)) == pytest.approx(1 / 24)
    assert exact_monomial((0, 0, 0)) == pytest.approx(1 / 6)
    assert exact_monomial((1, 0, 0)) == pytest.approx(1 / 24)
    assert exact_monomial((1, 1, 1)) == pytest.approx(1 / 720)
    assert exact_monomial((3,)) == pytest.approx(1 / 4)


def test_every_supported_rule_is_covered():
    assert {(d, q) for d, qs in SUPPORTED_POINTS.items() for q in qs} == set(DEGREE)


@pytest.mark.parametrize("dim,npoints", RULES)
def test_exact_up_to_claimed_degree(dim, npoints):
    for degree in range(DEGREE[dim, npoints] + 1):
        for exps in monomials(dim, degree):
            got = rule_monomial(dim, npoints, exps)
            assert got == pytest.approx(exact_monomial(exps), rel=1e-12, abs=1e-15), (exps, got)


@pytest.mark.parametrize("dim,npoints", RULES)
def test_not_exact_one_degree_higher(dim, npoints):
    degree = DEGREE[dim, npoints] + 1
    errors = [
        abs(rule_monomial(dim, npoints, e) - exact_monomial(e)) / exact_monomial(e) for e in monomials(dim, degree)
    ]
    assert max(errors) > 1e-6


@pytest.mark.parametrize("dim,npoints", RULES)
def test_weights_positive_sum_to_one_points_inside(dim, npoints):
    bary, w = simplex_rule(dim, npoints)
    assert bary.shape == (npoints, dim + 1)
    assert w.shape == (npoints,)
    assert np.all(w > 0)
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    # times the reference measure: the rule integrates 1 to the simplex measure
    assert np.sum(MEASURE[dim] * w) == pytest.approx(MEASURE[dim], abs=1e-15)
    np.testing.assert_allclose(bary.sum(axis=1), 1.0, atol=1e-14)
    assert np.all(bary > 0) and np.all(bary < 1)  # strictly inside


def test_centroid_rules():
    for dim in (2, 3):
        bary, w = simplex_rule(dim, 1)
        np.testing.assert_allclose(bary, np.full((1, dim + 1), 1.0 / (dim + 1)))
        np.testing.assert_allclose(w, [1.0])


@pytest.mark.parametrize("dim,npoints", [(2, 2), (2, 5), (3, 3), (3, 6), (1, 5), (4, 1), (0, 1)])
def test_unsupported_rule_raises(dim, npoints):
    with pytest.raises(ValueError, match=f"{npoints} material points per simplex"):
        simplex_rule(dim, npoints)


def test_rule_on_physical_triangle():
    # int over triangle T of x^2 = A/6 (x1^2 + x2^2 + x3^2 + x1 x2 + x2 x3 + x3 x1)
    v = np.array([[0.3, -0.2], [2.1, 0.4], [0.9, 1.7]])
    area = 0.5 * abs((v[1, 0] - v[0, 0]) * (v[2, 1] - v[0, 1]) - (v[2, 0] - v[0, 0]) * (v[1, 1] - v[0, 1]))
    x1, x2, x3 = v[:, 0]
    exact = area / 6 * (x1**2 + x2**2 + x3**2 + x1 * x2 + x2 * x3 + x3 * x1)
    for q in (3, 4, 6):
        bary, w = simplex_rule(2, q)
        x = bary @ v
        assert np.sum(area * w * x[:, 0] ** 2) == pytest.approx(exact, rel=1e-12)


def test_simplex_measures_typed():
    # segment of length 2.5, triangle of area 6 (3-4-5), tetrahedron of volume 2*3*4/6 = 4
    seg = simplex_measures(np.array([[1.0], [3.5]]), np.array([[1, 0]]))
    assert seg == pytest.approx([2.5])
    tri_nodes = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]])
    assert simplex_measures(tri_nodes, np.array([[0, 1, 2], [0, 2, 1]])) == pytest.approx([6.0, 6.0])
    tet_nodes = np.array([[0.0, 0, 0], [2.0, 0, 0], [0, 3.0, 0], [0, 0, 4.0]]) + [1.0, -2.0, 0.5]
    assert simplex_measures(tet_nodes, np.array([[0, 1, 2, 3], [1, 0, 2, 3]])) == pytest.approx([4.0, 4.0])


def test_characteristic_length():
    np.testing.assert_allclose(characteristic_length(np.array([4.0, 9.0]), 2), [2.0, 3.0])
    np.testing.assert_allclose(characteristic_length(np.array([8.0, 27.0]), 3), [2.0, 3.0])
    np.testing.assert_allclose(characteristic_length(np.array([0.5]), 1), [0.5])
