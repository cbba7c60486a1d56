"""Wall parts of the SPH sums, (18)-(22), and the reactions at the integration points (42)-(43).

Pairs run over particle i and integration point k of the walls, in CSR order by i:
x_ik = x_i - x_k (separation(*sep, p, i, kk), fluid.neighbours), w = W_ik, f = W'(r_ik)/r_ik,
and w_k is the area of point k (m_j/rho_j of a particle becomes w_k). The array k of the pairs
holds the points; in a loop kk = U(k[p]).
"""

import numba
import numpy as np

from ..fluid.indexing import U
from ..fluid.neighbours import separation


@numba.njit(cache=True, parallel=True)
def volume_sum(start, k, w, area):
    """sum_k w_k W_ik: (18) divided by the wall density."""
    n = len(start) - 1
    out = np.empty(n)
    for i in numba.prange(n):
        s = 0.0
        for p in range(U(start[i]), U(start[i + 1])):
            s += area[U(k[p])] * w[p]
        out[i] = s
    return out


@numba.njit(cache=True, parallel=True)
def divergence(start, k, sep, f, area, u_k, u):
    """(22) sum_k w_k (u_k - u_i) . grad_i W_ik."""
    n = len(start) - 1
    xq, xs, image, shifts = sep
    out = np.empty(n)
    for i in numba.prange(n):
        s = 0.0
        for p in range(U(start[i]), U(start[i + 1])):
            kk = U(k[p])
            dx, dy = separation(xq, xs, image, shifts, p, i, kk)
            s += area[kk] * f[p] * ((u_k[kk, 0] - u[i, 0]) * dx + (u_k[kk, 1] - u[i, 1]) * dy)
        out[i] = s
    return out


@numba.njit(cache=True)
def viscous(start, k, f, area, u_k, u, m, nu, reaction):
    """(21), (41): nu lap u_i wall part = 2 nu sum_k w_k (u_i - u_k) f_ik per unit mass.

    Returns the acceleration of each particle and adds -m_i times each pair's share to the
    reaction of its integration point (42), so fluid and wall forces cancel exactly.
    """
    n = len(start) - 1
    acc = np.zeros((n, 2))
    for i in range(n):
        for p in range(U(start[i]), U(start[i + 1])):
            kk = U(k[p])
            coef = 2.0 * nu * area[kk] * f[p]
            ax = coef * (u[i, 0] - u_k[kk, 0])
            ay = coef * (u[i, 1] - u_k[kk, 1])
            acc[i, 0] += ax
            acc[i, 1] += ay
            reaction[kk, 0] -= m[i] * ax
            reaction[kk, 1] -= m[i] * ay
    return acc


@numba.njit(cache=True)
def pressure(start, k, sep, f, area, p_k, p_, rho, m, reaction):
    """(19), (40): -grad p_i / rho_i wall part = -(1/rho_i) sum_k w_k (p_k + p_i) grad_i W_ik.

    As viscous(): returns the accelerations and adds the exact reactions (42)-(43).
    """
    n = len(start) - 1
    xq, xs, image, shifts = sep
    acc = np.zeros((n, 2))
    for i in range(n):
        for p in range(U(start[i]), U(start[i + 1])):
            kk = U(k[p])
            coef = -area[kk] * (p_k[kk] + p_[i]) * f[p] / rho[i]
            dx, dy = separation(xq, xs, image, shifts, p, i, kk)
            ax = coef * dx
            ay = coef * dy
            acc[i, 0] += ax
            acc[i, 1] += ay
            reaction[kk, 0] -= m[i] * ax
            reaction[kk, 1] -= m[i] * ay
    return acc
