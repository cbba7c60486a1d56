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
def w(r, h, kind):
    """W(r, h): quintic spline (Morris 1997), Wendland C2, or cubic spline, normalised in 2D."""
    q = r / h
    if kind == QUINTIC:
        if q >= 3.0:
            return 0.0
        s = (3.0 - q) ** 5
        if q < 2.0:
            s -= 6.0 * (2.0 - q) ** 5
        if q < 1.0:
            s += 15.0 * (1.0 - q) ** 5
        return 7.0 / (478.0 * math.pi * h * h) * s
    if kind == WENDLAND2:
        if q >= 2.0:
            return 0.0
        t = 1.0 - 0.5 * q
        return 7.0 / (4.0 * math.pi * h * h) * t**4 * (2.0 * q + 1.0)
    # cubic spline
    if q >= 2.0:
        return 0.0
    sigma = 10.0 / (7.0 * math.pi * h * h)
    if q < 1.0:
        return sigma * (1.0 - 1.5 * q * q + 0.75 * q**3)
    return sigma * 0.25 * (2.0 - q) ** 3


@numba.njit(cache=True, inline="always")
def dwdr(r, h, kind):
    """dW/dr (negative inside the support, zero outside and at r = 0)."""
    q = r / h
    if kind == QUINTIC:
        if q >= 3.0:
            return 0.0
        s = -5.0 * (3.0 - q) ** 4
        if q < 2.0:
            s += 30.0 * (2.0 - q) ** 4
        if q < 1.0:
            s -= 75.0 * (1.0 - q) ** 4
        return 7.0 / (478.0 * math.pi * h**3) * s
    if kind == WENDLAND2:
        if q >= 2.0:
            return 0.0
        t = 1.0 - 0.5 * q
        # d/dq [t^4 (2q+1)] = -2 t^3 (2q+1) + 2 t^4 = -5 q t^3
        return 7.0 / (4.0 * math.pi * h**3) * (-5.0 * q * t**3)
    if q >= 2.0:
        return 0.0
    sigma = 10.0 / (7.0 * math.pi * h**3)
    if q < 1.0:
        return sigma * (-3.0 * q + 2.25 * q * q)
    return -sigma * 0.75 * (2.0 - q) ** 2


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
