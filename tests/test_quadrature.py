"""Gauss rules against exact monomial integrals (Green's theorem over the polygon)."""

import math

import numpy as np
import pytest

from igcbsph.walls.quadrature import integration_points, rule, shape_functions

# A convex but non-affine quad (no two sides parallel), counter-clockwise.
DISTORTED = np.array([[0.1, -0.2], [1.3, 0.1], [1.1, 1.4], [-0.2, 0.9]])
PARALLELOGRAM = np.array([[0.0, 0.0], [1.5, 0.3], [2.0, 1.3], [0.5, 1.0]])
TRIANGLE = np.array([[0.2, 0.1], [1.4, 0.5], [0.5, 1.3]])


def exact_monomial(poly, a, b):
    """Exact integral of x^a y^b over a polygon: Green, int x^(a+1) y^b / (a+1) dy per edge."""
    t, wt = np.polynomial.legendre.leggauss(a + b + 4)  # exact for the edge polynomial
    t, wt = 0.5 * (t + 1), 0.5 * wt
    total = 0.0
    for p, q in zip(poly, np.roll(poly, -1, axis=0)):
        x = p[0] + t * (q[0] - p[0])
        y = p[1] + t * (q[1] - p[1])
        total += np.sum(wt * x ** (a + 1) * y**b) * (q[1] - p[1]) / (a + 1)
    return total


def shoelace(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


def integrate(poly, cell_type, n, a, b):
    ip = integration_points(poly, np.arange(len(poly))[None, :], cell_type, n)
    return np.sum(ip.w * ip.x[:, 0] ** a * ip.x[:, 1] ** b)


def gauss_10x10(poly, a, b):
    """Slow twin: a 10x10 tensor Gauss rule through the bilinear map."""
    g, wg = np.polynomial.legendre.leggauss(10)
    xi = np.array([[s, t] for s in g for t in g])
    h = np.array([ws * wt for ws in wg for wt in wg])
    n, dn = shape_functions("quad", xi)
    x = n @ poly
    jac = np.einsum("mvk,vd->mdk", dn, poly)
    det = np.linalg.det(jac)
    return np.sum(h * det * x[:, 0] ** a * x[:, 1] ** b)


def test_green_reference_agrees_with_10x10_gauss():
    for a in range(5):
        for b in range(5 - a):
            ref = exact_monomial(DISTORTED, a, b)
            assert gauss_10x10(DISTORTED, a, b) == pytest.approx(ref, rel=1e-13, abs=1e-14)


def test_reference_square_rules_are_exact_to_their_degree():
    # On [-1,1]^2, int s^a t^b = (2/(a+1)) (2/(b+1)) for even a, b, else 0.
    def exact(a, b):
        one = lambda k: 0.0 if k % 2 else 2.0 / (k + 1)
        return one(a) * one(b)

    xi, h = rule("quad4", 4)
    for a in range(4):
        for b in range(4):
            assert np.sum(h * xi[:, 0] ** a * xi[:, 1] ** b) == pytest.approx(exact(a, b), abs=1e-14)
    assert abs(np.sum(h * xi[:, 0] ** 4) - exact(4, 0)) > 0.1  # degree 4 is beyond 2x2
    xi, h = rule("quad", 1)
    for a, b in [(0, 0), (1, 0), (0, 1), (1, 1)]:
        assert np.sum(h * xi[:, 0] ** a * xi[:, 1] ** b) == pytest.approx(exact(a, b), abs=1e-14)
    assert abs(np.sum(h * xi[:, 0] ** 2) - exact(2, 0)) > 0.1


def test_reference_triangle_rules():
    # int over the unit triangle of s^a t^b = a! b! / (a+b+2)!
    def exact(a, b):
        return math.factorial(a) * math.factorial(b) / math.factorial(a + b + 2)

    for n, degree in [(1, 1), (3, 2)]:
        xi, h = rule("tri3", n)
        for a in range(degree + 1):
            for b in range(degree + 1 - a):
                got = np.sum(h * xi[:, 0] ** a * xi[:, 1] ** b)
                assert got == pytest.approx(exact(a, b), abs=1e-15)
        got = np.sum(h * xi[:, 0] ** (degree + 1))
        assert abs(got - exact(degree + 1, 0)) > 1e-4


@pytest.mark.parametrize("n,degree", [(1, 1), (4, 3)])
def test_quad_rules_exact_on_parallelogram(n, degree):
    # Affine map: |J| constant, so total degree `degree` stays within the rule's reach.
    for a in range(degree + 1):
        for b in range(degree + 1 - a):
            got = integrate(PARALLELOGRAM, "quad", n, a, b)
            assert got == pytest.approx(exact_monomial(PARALLELOGRAM, a, b), rel=1e-13)
    got = integrate(PARALLELOGRAM, "quad", n, degree + 1, 0)
    assert abs(got / exact_monomial(PARALLELOGRAM, degree + 1, 0) - 1) > 1e-4


def test_quad_rules_on_distorted_quad():
    # Non-affine: |J| is linear in xi, so 2x2 is exact to total degree 2 and 1 point to 0.
    for a in range(3):
        for b in range(3 - a):
            got = integrate(DISTORTED, "quad", 4, a, b)
            assert got == pytest.approx(exact_monomial(DISTORTED, a, b), rel=1e-13)
    assert abs(integrate(DISTORTED, "quad", 4, 3, 0) / exact_monomial(DISTORTED, 3, 0) - 1) > 1e-6
    assert integrate(DISTORTED, "quad", 1, 0, 0) == pytest.approx(shoelace(DISTORTED), rel=1e-14)
    assert abs(integrate(DISTORTED, "quad", 1, 1, 0) / exact_monomial(DISTORTED, 1, 0) - 1) > 1e-6


@pytest.mark.parametrize("n,degree", [(1, 1), (3, 2)])
def test_triangle_rules_exact_on_triangle(n, degree):
    for a in range(degree + 1):
        for b in range(degree + 1 - a):
            got = integrate(TRIANGLE, "triangle", n, a, b)
            assert got == pytest.approx(exact_monomial(TRIANGLE, a, b), rel=1e-13)
    got = integrate(TRIANGLE, "triangle", n, degree + 1, 0)
    assert abs(got / exact_monomial(TRIANGLE, degree + 1, 0) - 1) > 1e-4


def test_weights_sum_to_area_and_cells_are_tagged():
    # Two quads sharing an edge, and the triangle.
    points = np.array([[0, 0], [1, 0], [2.2, 0.1], [0.1, 1], [1.2, 1.3], [2, 1.1]], float)
    cells = np.array([[0, 1, 4, 3], [1, 2, 5, 4]])
    area = sum(shoelace(points[c]) for c in cells)
    for n in (1, 4):
        ip = integration_points(points, cells, "quad", n)
        assert ip.x.shape == (2 * n, 2) and ip.cell.dtype == np.int64
        assert list(ip.cell) == [0] * n + [1] * n
        assert abs(ip.w.sum() - area) < 1e-12
        for c in range(2):  # each cell's points lie inside its bounding box
            p = ip.x[ip.cell == c]
            lo, hi = points[cells[c]].min(0), points[cells[c]].max(0)
            assert np.all((p > lo) & (p < hi))
    for n in (1, 3):
        ip = integration_points(TRIANGLE, np.array([[0, 1, 2]]), "tri3", n)
        assert abs(ip.w.sum() - shoelace(TRIANGLE)) < 1e-12
    ip = integration_points(TRIANGLE, np.array([[0, 1, 2]]), "triangle", 1)
    assert np.allclose(ip.x[0], TRIANGLE.mean(axis=0), atol=1e-15)


@pytest.mark.parametrize("cell_type,n", [("quad", 2), ("quad", 9), ("triangle", 2), ("hexahedron", 1)])
def test_unsupported_rule(cell_type, n):
    with pytest.raises(ValueError):
        rule(cell_type, n)
