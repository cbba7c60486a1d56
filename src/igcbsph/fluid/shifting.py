"""Particle shifting (Lind et al. 2012, J. Comput. Phys. 231): keeps the lattice regular.

dr_i = -D grad C_i with D = A h U dt, U the fluid's largest speed (the default, 'peak': one
reference speed for the whole flow, as in the shift of Sun et al. 2017, so that particles are
shifted where the flow stagnates too), U = |u_i| (Lind's form) or D = D_0 h^2 (a fixed diffusion),
grad C_i = sum_j (m_j/rho_j) (1 + R (W_ij/W(l0))^n) grad_i W_ij (R = 0.2, n = 4 against the
tensile instability), then u is corrected to
the new position by a first-order Taylor step (its momentum change, not a pair force, is booked
as the fluid's internal force) or, with shifting.velocity = 'kept', carried unchanged, which
leaves the fluid's momentum as it was. At free-surface particles (or the whole band of
surface particles and their neighbours, as Khayyer, Gotoh and Shimizu 2017) only the component
along the surface is kept, so the surface does not diffuse outward.
"""

import numba
import numpy as np

from . import operators as op
from .indexing import U
from .kernels import w
from .neighbours import separation

R_TENSILE = 0.2
N_TENSILE = 4


@numba.njit(cache=True, parallel=True)
def concentration_gradient(start, j, sep, w_ij, f, m, rho, w_l0):
    n = len(start) - 1
    xq, xs, image, shifts = sep
    g = np.zeros((n, 2))
    for i in numba.prange(n):
        for p in range(U(start[i]), U(start[i + 1])):
            jj = U(j[p])
            a = m[jj] / rho[jj] * (1.0 + R_TENSILE * (w_ij[p] / w_l0) ** N_TENSILE) * f[p]
            dx, dy = separation(xq, xs, image, shifts, p, i, jj)
            g[i, 0] += a * dx
            g[i, 1] += a * dy
    return g


def shift(c, x, u, m, rho, surface, pairs, wall, dt):
    """The shifting distance dr of every particle and, under shifting.velocity = 'taylor', the
    velocity change du = (dr . grad) u that corrects u to the new position (else None).
    wall: (wall pairs, their integration points' areas), or None."""
    q = pairs
    w_l0 = w(c.l0, c.h, c.kernel)
    grad_c = concentration_gradient(q.start, q.j, q.sep, q.w, q.f, m, rho, w_l0)
    if wall is not None:
        # the wall completes the kernel as in (18) (m_j/rho_j -> w_k): without it the truncated
        # support next to a wall reads as a free surface and shifting pushes the particles into it
        wq, area = wall
        grad_c += concentration_gradient(wq.start, wq.j, wq.sep, wq.w, wq.f, area, np.ones(len(area)), w_l0)
    if c.shifting_diffusion > 0.0:
        # a fixed diffusion per step: it keeps still water regular, where |u| is round-off
        dr = -(c.shifting_diffusion * c.h * c.h) * grad_c
    else:
        speed = np.linalg.norm(u, axis=1)[:, None]
        if c.shifting_peak:
            speed = speed.max()
        dr = -(c.shifting * c.h * dt) * speed * grad_c
    if surface.any():
        if c.shifting_band:
            # the rows under the surface have a truncated kernel too: their grad C points out of
            # the water, and shifting them along it pulls the surface open
            s = op.any_neighbour(q.start, q.j, surface)
            moment = op.kernel_gradient_sum(q.start, q.j, q.sep, q.f, m / rho)
            if wall is not None:
                moment += op.kernel_gradient_sum(wq.start, wq.j, wq.sep, wq.f, area)
            normal = moment[s] / np.maximum(np.linalg.norm(moment[s], axis=1), 1e-300)[:, None]
        else:
            s = surface
            normal = grad_c[s] / np.maximum(np.linalg.norm(grad_c[s], axis=1), 1e-300)[:, None]
        dr[s] -= np.sum(dr[s] * normal, axis=1)[:, None] * normal
        if c.shifting_band and wall is not None:
            # at the contact line the wall above the water tilts the normal: no shift there
            dr[s & (np.diff(wq.start) > 0)] = 0.0
    # keep any single shift below a fifth of the spacing
    limit = 0.2 * c.l0
    mag = np.linalg.norm(dr, axis=1)
    dr *= np.minimum(1.0, limit / np.maximum(mag, 1e-300))[:, None]
    du = None
    if c.shifting_taylor:
        grad_u = op.gradient_vector(q.start, q.j, q.sep, q.f, m, rho, u)
        du = np.einsum("nab,nb->na", grad_u, dr)
    return dr, du
