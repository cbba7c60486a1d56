"""Kernel properties: 2D normalisation, compact support, W' = dW/dr, signs,
and the summation density of a full lattice."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from igcbsph.fluid.kernels import (
    KERNEL_IDS,
    SUPPORT,
    dwdr,
    lattice_sum,
    smoothing_length,
    w,
)

L0 = 0.01
R_E = 3.3 * L0
RHO0 = 1000.0

kinds = pytest.mark.parametrize("kind", list(KERNEL_IDS.values()), ids=list(KERNEL_IDS))


@kinds
def test_support_is_the_influence_radius(kind):
    h = smoothing_length(kind, R_E)
    assert SUPPORT[kind] * h == pytest.approx(R_E, rel=1e-15)


@kinds
def test_normalised_over_the_plane(kind):
    h = smoothing_length(kind, R_E)
    # the splines change formula at q = 1, 2: tell quad where the pieces meet
    breaks = [q * h for q in (1.0, 2.0) if q * h < R_E]
    integral, err = quad(
        lambda r: 2.0 * math.pi * r * w(r, h, kind), 0.0, R_E, points=breaks, epsabs=1e-13, epsrel=1e-12, limit=200
    )
    assert err < 1e-9
    assert integral == pytest.approx(1.0, abs=1e-6)


@kinds
def test_compact_support(kind):
    h = smoothing_length(kind, R_E)
    for r in (R_E, R_E * (1 + 1e-12), 1.01 * R_E, 2.0 * R_E, 100.0 * R_E):
        assert w(r, h, kind) == 0.0
        assert dwdr(r, h, kind) == 0.0
    # and it goes continuously to zero: no jump just inside the support
    inside = R_E * (1.0 - 1e-6)
    assert 0.0 <= w(inside, h, kind) < 1e-12 * w(0.0, h, kind)
    assert abs(dwdr(inside, h, kind)) < 1e-6 * abs(dwdr(0.5 * h, h, kind))


@kinds
def test_derivative_matches_central_difference(kind):
    h = smoothing_length(kind, R_E)
    r = np.linspace(1e-3, 0.999, 400) * R_E
    d = 1e-6 * h
    fd = np.array([(w(q + d, h, kind) - w(q - d, h, kind)) / (2.0 * d) for q in r])
    exact = np.array([dwdr(q, h, kind) for q in r])
    # central difference error O(d^2 W''') plus round-off ~ eps W / d: measured < 1e-8 of max |W'|
    assert np.max(np.abs(fd - exact)) <= 1e-6 * np.max(np.abs(exact))


@kinds
def test_signs_inside_the_support(kind):
    h = smoothing_length(kind, R_E)
    r = np.linspace(0.0, R_E, 2001)[1:-1]
    wv = np.array([w(q, h, kind) for q in r])
    dv = np.array([dwdr(q, h, kind) for q in r])
    assert np.all(wv > 0.0)
    assert np.all(dv < 0.0)
    assert dwdr(0.0, h, kind) == 0.0
    assert w(0.0, h, kind) > 0.0



def _textbook(q, kind):
    """The splines piece by piece, with branches, in units of W(q) h^2 and dW/dq h^2 (Morris 1997;
    Wendland 1995; Monaghan 1992)."""
    if kind == KERNEL_IDS["quintic"]:
        s, d = 0.0, 0.0
        for edge, c in ((3.0, 1.0), (2.0, -6.0), (1.0, 15.0)):
            if q < edge:
                s, d = s + c * (edge - q) ** 5, d - 5.0 * c * (edge - q) ** 4
        return 7.0 / (478.0 * math.pi) * s, 7.0 / (478.0 * math.pi) * d
    if kind == KERNEL_IDS["wendland2"]:
        if q >= 2.0:
            return 0.0, 0.0
        return 7.0 / (4.0 * math.pi) * (1 - q / 2) ** 4 * (2 * q + 1), 7.0 / (4.0 * math.pi) * (-5.0 * q * (1 - q / 2) ** 3)
    c = 10.0 / (7.0 * math.pi)
    if q < 1.0:
        return c * (1 - 1.5 * q**2 + 0.75 * q**3), c * (-3.0 * q + 2.25 * q**2)
    return (c * 0.25 * (2 - q) ** 3, -c * 0.75 * (2 - q) ** 2) if q < 2.0 else (0.0, 0.0)


@kinds
def test_pieces_are_the_textbook_splines(kind):
    # the kernels cut their pieces off without branches: each piece must still start and end
    # where the definition says, here checked on both sides of every joint
    h = smoothing_length(kind, R_E)
    joints = [1.0, 2.0, 3.0][: int(SUPPORT[kind])]
    q = np.concatenate([np.linspace(0.0, SUPPORT[kind] * 1.1, 4001)] + [[j * (1 - 1e-12), j, j * (1 + 1e-12)] for j in joints])
    scale_w, scale_d = _textbook(0.0, kind)[0], max(abs(_textbook(x, kind)[1]) for x in q)
    for x in q:
        tw, td = _textbook(float(x), kind)
        assert w(x * h, h, kind) * h * h == pytest.approx(tw, abs=1e-13 * scale_w)
        assert dwdr(x * h, h, kind) * h**3 == pytest.approx(td, abs=1e-13 * scale_d)

def lattice_density(l0, rho0, r_e, h, kind):
    return lattice_sum(l0, rho0, r_e, h, kind, "w")


def _direct_lattice_sum(kind, l0, r_e, what="w"):
    """Slow twin of model.lattice_sum: m sum_j W(|x_j|) (or -m sum_j W'/r) over a square lattice."""
    h = smoothing_length(kind, r_e)
    n = int(r_e / l0) + 2
    s = 0.0
    for a in range(-n, n + 1):
        for b in range(-n, n + 1):
            r = math.hypot(a * l0, b * l0)
            if what == "w":
                s += w(r, h, kind)
            elif r > 0:
                s -= dwdr(r, h, kind) / r
    return RHO0 * l0 * l0 * s


@kinds
def test_lattice_f_sum(kind):
    h = smoothing_length(kind, R_E)
    f = lattice_sum(L0, RHO0, R_E, h, kind, "f")
    assert f > 0
    assert f == pytest.approx(_direct_lattice_sum(kind, L0, R_E, "f"), rel=1e-13)


@kinds
def test_lattice_density_is_close_to_rho0(kind):
    h = smoothing_length(kind, R_E)
    rho = lattice_density(L0, RHO0, R_E, h, kind)
    assert rho == pytest.approx(_direct_lattice_sum(kind, L0, R_E), rel=1e-13)
    # measured: quintic 1000.085, wendland2 1003.61, cubic 1002.32
    assert abs(rho / RHO0 - 1.0) < 0.01


def test_quintic_lattice_density_is_the_spec_value():
    kind = KERNEL_IDS["quintic"]
    rho = lattice_density(L0, RHO0, R_E, smoothing_length(kind, R_E), kind)
    assert rho == pytest.approx(1000.085, abs=5e-4)


@kinds
def test_lattice_density_does_not_depend_on_l0(kind):
    # m = rho0 l0^2 and W ~ 1/h^2: the sum is scale-free
    a = lattice_density(0.01, RHO0, 3.3 * 0.01, smoothing_length(kind, 3.3 * 0.01), kind)
    b = lattice_density(0.37, RHO0, 3.3 * 0.37, smoothing_length(kind, 3.3 * 0.37), kind)
    assert a == pytest.approx(b, rel=1e-12)
