"""SPH sums over fluid neighbours, (9)-(13): density, divergence, Laplacian, pressure gradient.

Index convention: i is the particle the sum is for, j its neighbour (the array j of the pairs;
in a loop jj = U(j[p]) is the neighbour's index, unsigned as p is (indexing); k is kept for
integration points); pair p runs over start[i] <= p < start[i+1] with x_ij = x_i - x_j
(separation(*sep, p, i, jj), sep the pairs' positions: fluid.neighbours), w = W_ij and
f = W'(r_ij)/r_ij, so that grad_i W_ij = x_ij f and (x_ij . grad_i W_ij) / |x_ij|^2 = f. Each
function returns the fluid part; the walls add their own part.
"""

import numba
import numpy as np

from .indexing import U
from .neighbours import separation


@numba.njit(cache=True, parallel=True)
def density(start, j, w, m, w0):
    """(13) rho_i = m_i W(0) + sum_j m_j W_ij."""
    n = len(start) - 1
    rho = np.empty(n)
    for i in numba.prange(n):
        s = m[i] * w0
        for p in range(U(start[i]), U(start[i + 1])):
            s += m[U(j[p])] * w[p]
        rho[i] = s
    return rho


@numba.njit(cache=True, parallel=True)
def divergence(start, j, sep, f, m, rho, u):
    """(12) div u_i = 1/rho_i sum_j m_j (u_j - u_i) . grad_i W_ij."""
    n = len(start) - 1
    xq, xs, image, shifts = sep
    div = np.empty(n)
    for i in numba.prange(n):
        s = 0.0
        for p in range(U(start[i]), U(start[i + 1])):
            jj = U(j[p])
            dx, dy = separation(xq, xs, image, shifts, p, i, jj)
            s += m[jj] * f[p] * ((u[jj, 0] - u[i, 0]) * dx + (u[jj, 1] - u[i, 1]) * dy)
        div[i] = s / rho[i]
    return div


@numba.njit(cache=True, parallel=True)
def laplacian_vector(start, j, f, m, rho_pair, u):
    """(11) lap u_i = 2 sum_j (m_j / rho_pair) (u_i - u_j) f_ij.

    rho_pair is one density for every pair (rho0) so that the viscous force m_i nu lap u_i on i
    from j is exactly minus that on j from i.
    """
    n = len(start) - 1
    lap = np.empty((n, 2))
    coef = 2.0 / rho_pair
    for i in numba.prange(n):
        sx = 0.0
        sy = 0.0
        for p in range(U(start[i]), U(start[i + 1])):
            jj = U(j[p])
            a = coef * m[jj] * f[p]
            sx += a * (u[i, 0] - u[jj, 0])
            sy += a * (u[i, 1] - u[jj, 1])
        lap[i, 0] = sx
        lap[i, 1] = sy
    return lap


@numba.njit(cache=True, parallel=True)
def pressure_acceleration(start, j, sep, f, m, rho, p_):
    """(9), (5): -grad p_i / rho_i = -sum_j m_j (p_j/rho_j^2 + p_i/rho_i^2) grad_i W_ij.

    The bracket is symmetric in i, j and grad_i W_ij = -grad_j W_ji, so m_i times this is an
    exactly antisymmetric pair force.
    """
    n = len(start) - 1
    xq, xs, image, shifts = sep
    acc = np.empty((n, 2))
    for i in numba.prange(n):
        pi = p_[i] / (rho[i] * rho[i])
        sx = 0.0
        sy = 0.0
        for p in range(U(start[i]), U(start[i + 1])):
            jj = U(j[p])
            a = m[jj] * (p_[jj] / (rho[jj] * rho[jj]) + pi) * f[p]
            dx, dy = separation(xq, xs, image, shifts, p, i, jj)
            sx += a * dx
            sy += a * dy
        acc[i, 0] = -sx
        acc[i, 1] = -sy
    return acc


@numba.njit(cache=True, parallel=True)
def pressure_acceleration_difference(start, j, sep, f, m, rho, p_):
    """-grad p_i / rho_i in the difference form -1/rho_i sum_j (m_j/rho_j) (p_j - p_i) grad_i W_ij.

    Zero-order consistent (a uniform pressure gives nothing, however the particles lie), but the
    pair forces are not antisymmetric: their sum is not zero.
    """
    n = len(start) - 1
    xq, xs, image, shifts = sep
    acc = np.empty((n, 2))
    for i in numba.prange(n):
        sx = 0.0
        sy = 0.0
        for p in range(U(start[i]), U(start[i + 1])):
            jj = U(j[p])
            a = m[jj] / rho[jj] * (p_[jj] - p_[i]) * f[p]
            dx, dy = separation(xq, xs, image, shifts, p, i, jj)
            sx += a * dx
            sy += a * dy
        acc[i, 0] = -sx / rho[i]
        acc[i, 1] = -sy / rho[i]
    return acc


@numba.njit(cache=True, parallel=True)
def gradient_vector(start, j, sep, f, m, rho, u):
    """grad u_i = 1/rho_i sum_j m_j (u_j - u_i) (x) grad_i W_ij (for the shifting correction)."""
    n = len(start) - 1
    xq, xs, image, shifts = sep
    g = np.empty((n, 2, 2))
    for i in numba.prange(n):
        # the sums in scalars, which stay in registers (the array's entries would be stored
        # back at every pair), added in the same order
        g00 = g01 = g10 = g11 = 0.0
        for p in range(U(start[i]), U(start[i + 1])):
            jj = U(j[p])
            v = m[jj] * f[p] / rho[i]
            dx, dy = separation(xq, xs, image, shifts, p, i, jj)
            du = u[jj, 0] - u[i, 0]
            g00 += v * du * dx
            g01 += v * du * dy
            du = u[jj, 1] - u[i, 1]
            g10 += v * du * dx
            g11 += v * du * dy
        g[i, 0, 0], g[i, 0, 1], g[i, 1, 0], g[i, 1, 1] = g00, g01, g10, g11
    return g


@numba.njit(cache=True, parallel=True)
def any_neighbour(start, j, flag):
    """True for particles with at least one flagged neighbour (or flagged themselves)."""
    n = len(start) - 1
    out = np.empty(n, dtype=np.bool_)
    for i in numba.prange(n):
        hit = flag[i]
        for p in range(U(start[i]), U(start[i + 1])):
            if flag[U(j[p])]:
                hit = True
                break
        out[i] = hit
    return out


@numba.njit(cache=True, parallel=True)
def coefficient_sum(start, j, f, m):
    """-sum_j m_j f_ij: the Laplacian's weight of particle i, short of a full lattice's at a surface.

    With wall pairs and areas w_k for m it is the walls' share (a rho0 factor short)."""
    n = len(start) - 1
    out = np.empty(n)
    for i in numba.prange(n):
        s = 0.0
        for p in range(U(start[i]), U(start[i + 1])):
            s -= m[U(j[p])] * f[p]
        out[i] = s
    return out


@numba.njit(cache=True, parallel=True)
def kernel_gradient_sum(start, j, sep, f, vol):
    """sum_j V_j grad_i W_ij: zero on a complete, regular support (the zero-order moment)."""
    n = len(start) - 1
    xq, xs, image, shifts = sep
    g = np.zeros((n, 2))
    for i in numba.prange(n):
        for p in range(U(start[i]), U(start[i + 1])):
            jj = U(j[p])
            a = vol[jj] * f[p]
            dx, dy = separation(xq, xs, image, shifts, p, i, jj)
            g[i, 0] += a * dx
            g[i, 1] += a * dy
    return g
