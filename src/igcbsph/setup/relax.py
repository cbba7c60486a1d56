"""Particle relaxation at set-up: a lattice cut by a curved wall leaves gaps up to a spacing wide,
which the surface test reads as free surface. Particles are moved down the gradient of the kernel
sum, fluid plus wall part (the packing of SPHinXsys-style relaxation), while the true free surface
of the lattice stays in place; they start the run at rest.
"""

import numpy as np

from ..fluid import operators as op
from ..fluid.neighbours import find_pairs
from ..walls import operators as wop
from ..walls.surface import inside


def kernel_sum_gradient(c, P, B):
    """grad_i of sum_j V_j W_ij + sum_k w_k W_ik (fluid plus wall part), V_j = m_j / rho0."""
    q = find_pairs(P.x, P.x, c.r_e, c.h, c.kernel, c.box, exclude_self=True)
    vol = P.m / c.rho0
    grad = -op.pressure_acceleration(q.start, q.j, q.sep, q.f, vol, np.ones(P.n), np.full(P.n, 0.5))
    if B:
        wq = find_pairs(P.x, B.x, c.r_e, c.h, c.kernel, c.box)
        reaction = np.zeros((B.size, 2))
        # (p_k + p_i) = 1 and rho_i = 1 turn the wall pressure term into -sum_k w_k grad W_ik
        grad -= wop.pressure(wq.start, wq.j, wq.sep, wq.f, B.w, np.full(B.size, 0.5), np.full(P.n, 0.5),
                             np.ones(P.n), np.zeros(P.n), reaction)
    return grad


def free_surface_of_lattice(x_all, m_all, boundary, c):
    """Surface particles of the whole lattice, before the particles in walls and bodies went:
    low density even with the walls' part. The gaps a cut leaves are not free surface."""
    q = find_pairs(x_all, x_all, c.r_e, c.h, c.kernel, c.box, exclude_self=True)
    rho = op.density(q.start, q.j, q.w, m_all, c.w0)
    if boundary is not None:
        wq = find_pairs(x_all, boundary.x, c.r_e, c.h, c.kernel, c.box)
        rho += c.rho0 * wop.volume_sum(wq.start, wq.j, wq.w, boundary.w)
    return rho < c.beta * c.rho0


def relax(c, P, B, frozen, iterations, step=0.1):
    """Move the particles P not frozen by -step h^2 grad(kernel sum), at most 0.05 l0 a move,
    and leave them at rest."""
    for _ in range(iterations):
        grad = kernel_sum_gradient(c, P, B)
        dr = -step * c.h**2 * grad
        mag = np.linalg.norm(dr, axis=1)
        dr *= np.minimum(1.0, 0.05 * c.l0 / np.maximum(mag, 1e-300))[:, None]
        dr[frozen] = 0.0
        x_new = P.x + dr
        if B:
            for part in B.parts:  # a move into a cell is not taken
                bad = inside(x_new, B.part_segments(part))
                x_new[bad] = P.x[bad]
        P.x = x_new
        c.box.wrap(P.x)
    P.u[:] = 0.0
