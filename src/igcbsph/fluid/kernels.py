"""Smoothing kernels W(r, h) in 2D and their radial derivatives."""

import math

import numba
import numpy as np

QUINTIC, WENDLAND2, CUBIC = 0, 1, 2
KERNEL_IDS = {"quintic": QUINTIC, "wendland2": WENDLAND2, "cubic": CUBIC}
# support radius r_e = SUPPORT[kind] * h
SUPPORT = {QUINTIC: 3.0, WENDLAND2: 2.0, CUBIC: 2.0}


def smoothing_length(kind: int, r_e: float) -> float:
    """h such that the kernel's support is exactly the influence radius r_e."""
    return r_e / SUPPORT[kind]


@numba.njit(cache=True, inline="always")
def _pow4(t):
    t2 = t * t
    return t2 * t2


@numba.njit(cache=True, inline="always")
def shape(q, kind):
    """The kernel's shape s(q) and ds/dq at q = r / h, W = norm(h) s and dW/dr = norm(h) / h ds/dq:
    quintic spline (Morris 1997), Wendland C2, or cubic spline; ds/dq is negative inside the
    support, zero outside and at q = 0.

    One function for both, with powers written as products, compiles to code without branches
    (numba turns x ** n into a call of pow(), and two separate functions into branches that a
    neighbour search, visiting distances in no order, mispredicts half the time).
    """
    if kind == QUINTIC:
        if q >= 3.0:
            return 0.0, 0.0
        a = 3.0 - q
        s, d = _pow4(a) * a, -5.0 * _pow4(a)
        if q < 2.0:
            b = 2.0 - q
            s, d = s - 6.0 * _pow4(b) * b, d + 30.0 * _pow4(b)
        if q < 1.0:
            c = 1.0 - q
            s, d = s + 15.0 * _pow4(c) * c, d - 75.0 * _pow4(c)
        return s, d
    if kind == WENDLAND2:
        if q >= 2.0:
            return 0.0, 0.0
        t = 1.0 - 0.5 * q
        # d/dq [t^4 (2q+1)] = -2 t^3 (2q+1) + 2 t^4 = -5 q t^3
        return _pow4(t) * (2.0 * q + 1.0), -5.0 * q * t * t * t
    # cubic spline
    if q >= 2.0:
        return 0.0, 0.0
    if q < 1.0:
        return 1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q
    b = 2.0 - q
    return 0.25 * b * b * b, -0.75 * b * b


@numba.njit(cache=True, inline="always")
def norm(h, kind):
    """The 2D normalisation of shape(): W integrates to 1 over the plane."""
    if kind == QUINTIC:
        return 7.0 / (478.0 * math.pi * h * h)
    if kind == WENDLAND2:
        return 7.0 / (4.0 * math.pi * h * h)
    return 10.0 / (7.0 * math.pi * h * h)


@numba.njit(cache=True, inline="always")
def w_dwdr(r, h, kind):
    """W(r, h) and dW/dr together (shape())."""
    s, d = shape(r / h, kind)
    k = norm(h, kind)
    return k * s, k / h * d


@numba.njit(cache=True, inline="always")
def w(r, h, kind):
    """W(r, h) (w_dwdr)."""
    return w_dwdr(r, h, kind)[0]


@numba.njit(cache=True, inline="always")
def dwdr(r, h, kind):
    """dW/dr (w_dwdr)."""
    return w_dwdr(r, h, kind)[1]


def lattice_distances(l0, r_e):
    """Distances r < r_e from a particle to the points of an infinite square lattice (itself: 0)."""
    n = int(np.ceil(r_e / l0))
    g = np.arange(-n, n + 1) * l0
    X, Y = np.meshgrid(g, g)
    r = np.hypot(X, Y).ravel()
    return r[r < r_e]


def lattice_sum(l0, rho0, r_e, h, kernel, what="w"):
    """sum_j m_j W_ij (what='w', the density (13)) or -sum_j m_j W'_ij/r_ij (what='f') over an
    infinite square lattice of spacing l0 around a particle."""
    r = lattice_distances(l0, r_e)
    if what == "w":
        return rho0 * l0 * l0 * sum(w(float(q), h, kernel) for q in r)
    return -rho0 * l0 * l0 * sum(dwdr(float(q), h, kernel) / q for q in r if q > 0)
