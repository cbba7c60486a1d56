"""The pressure Poisson system (4) in one place: the fluid part (10), the walls' part (20) with the
integration-point pressure (26), the free-surface mirror and the closure of a closed fluid."""

from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp

from ..errors import RunFailure
from ..fluid import operators as op
from .solvers import PreconditionerCache, Solver


@numba.njit(cache=True)
def _fluid_matrix(start, j, f, m, unknown):
    """CSR of -rho_i lap p_i from (10), restricted to the unknown particles (row order kept).

    The rows are scaled by rho_i so the fluid part is symmetric: -2 sum_j m_j f_ij (p_i - p_j),
    with f_ij < 0, a positive diagonal and negative off-diagonals. Known pressures (p = 0 at the
    free surface) drop out of the columns.
    """
    n = len(start) - 1
    local = -np.ones(n, dtype=np.int64)
    nu = 0
    for i in range(n):
        if unknown[i]:
            local[i] = nu
            nu += 1
    indptr = np.zeros(nu + 1, dtype=np.int64)
    for i in range(n):
        if unknown[i]:
            c = 1
            for p in range(start[i], start[i + 1]):
                if unknown[j[p]]:
                    c += 1
            indptr[local[i] + 1] = c
    for r in range(nu):
        indptr[r + 1] += indptr[r]
    indices = np.empty(indptr[-1], dtype=np.int64)
    data = np.empty(indptr[-1])
    for i in range(n):
        if not unknown[i]:
            continue
        r = local[i]
        q = indptr[r]
        diag = q
        indices[diag] = r
        q += 1
        d = 0.0
        for p in range(start[i], start[i + 1]):
            a = -2.0 * m[j[p]] * f[p]
            d += a
            if unknown[j[p]]:
                indices[q] = local[j[p]]
                data[q] = -a
                q += 1
        data[diag] = d
    return indptr, indices, data, local


def fluid_matrix(pairs, m, unknown):
    """The fluid part of the Poisson matrix over the unknown particles, and their local index."""
    indptr, indices, data, local = _fluid_matrix(pairs.start, pairs.j, pairs.f, m, unknown)
    nu = len(indptr) - 1
    return sp.csr_matrix((data, indices, indptr), shape=(nu, nu)), local


@dataclass
class Assembled:
    """(4) over the unknown particles, before its solver is prepared.

    A: the matrix (all rows when the level is pinned: the pinned particle's row closes it, see
    PoissonSystem.solve); b: the right-hand side over all particles; wall: the walls' coupling
    B (N x K), -2 rho_i w_k f_ik, through which an integration-point offset q enters as B q.
    """

    A: sp.csr_matrix
    b: np.ndarray
    unknown: np.ndarray
    pinned: bool
    wall: sp.csr_matrix | None = None
    pinned_row: sp.csr_matrix | None = None


def assemble(c, P, pairs, unknown, rhs, mirror, wpairs=None, area=None, G_p=None, offset=None) -> Assembled:
    """(4) -rho_i lap p_i = -rho_i rhs_i with the walls' part (20), p_k = (G_p p)_k + offset_k.

    'zero' surface pressure (the paper): the surface particles are known, p = 0. 'mirror' (c's
    surface_mirror): they are unknowns, and the empty part of the kernel of every particle with
    a surface particle among its neighbours holds the odd mirror p = -p_i, which puts p = 0 half
    a spacing outside the surface particles, at the surface itself. The walls
    enter through (20) with (26), i.e. + diag(B 1) - B G_p on the left and + B offset on the
    right. With no surface particle at all the level is free: p_0 = 0 takes the place of
    particle 0's row, which is kept to close the system (PoissonSystem.solve).
    """
    q = pairs
    pinned = not P.surface.any()
    # closed fluid: all rows are assembled, the pinned particle's row closes the level below
    A, _ = fluid_matrix(q, P.m, unknown)
    b = -(P.rho * rhs)
    weight = op.coefficient_sum(q.start, q.j, q.f, P.m)
    wall = None
    if wpairs is not None:
        wq = wpairs
        rho_i = P.rho[np.repeat(np.arange(P.n), np.diff(wq.start))]
        wall = sp.csr_matrix((-2.0 * rho_i * area[wq.j] * wq.f, wq.j, wq.start), shape=(P.n, len(area)))
        W = sp.diags(np.asarray(wall.sum(axis=1)).ravel()) - wall @ G_p
        A = A + W.tocsr()[unknown][:, unknown] if not pinned else A + W
        b += wall @ offset
        weight += c.rho0 * op.coefficient_sum(wq.start, wq.j, wq.f, area)  # the same sum, areas for masses
    if mirror:
        near = op.any_neighbour(q.start, q.j, P.surface)
        missing = np.maximum(c.lattice_f_sum - weight, 0.0)
        A = A + sp.diags(np.where(near, 4.0 * missing, 0.0)[unknown])
    A = A.tocsr()
    row = None
    unknown = unknown.copy()
    if pinned:
        # closed or periodic fluid: p is fixed up to a constant, so p_0 = 0 takes the place of
        # particle 0's row; that row is kept to make the system consistent in PoissonSystem.solve
        row = A[0]
        unknown[0] = False
        A = A[unknown][:, unknown].tocsr()
    return Assembled(A, b, unknown, pinned, wall, row)


def converged(report):
    """A solve that did not reach its tolerance stops the run."""
    if not report.converged:
        raise RunFailure(
            f"pressure Poisson solve did not converge (residual {report.residual:.2e} after {report.iterations} iterations)"
        )


class PoissonSystem:
    """(4) with its solver prepared once per step, for the step's right-hand side and, with
    bodies, for the coupled solve (bodies.coupling)."""

    def __init__(self, assembled: Assembled, preconditioners: PreconditionerCache):
        self.unknown, self.pinned, self.wall = assembled.unknown, assembled.pinned, assembled.wall
        self.solver: Solver = preconditioners.solver(assembled.A)
        self.closure = None  # closed fluid: (row of the pinned particle, response to a unit source)
        if assembled.pinned:
            one, _ = self.solve(np.ones(len(self.unknown)), None)
            self.closure = (assembled.pinned_row, one)

    def solve(self, b, x0):
        """p on the unknown particles from the full right-hand side b (known pressures 0).

        In a closed fluid the Neumann problem (4), (26) is solvable only if the sources balance
        the wall fluxes, which the discrete b does not do exactly. Pinning p_0 = 0 alone would
        dump the imbalance on particle 0 as a point source (it fills or drains that particle
        every step); instead a uniform source lambda is taken out of every row, with lambda
        chosen so that particle 0's row holds too: A (p - lambda p_1) = b - lambda 1, where p_1
        is the response to a unit source on every row.
        """
        p_new, report = self.solver.solve(b[self.unknown], x0)
        converged(report)
        return self.complete(p_new, b), report

    def complete(self, p_unknown, b):
        """p over all particles from its unknown part, for right-hand side b: the known
        pressures 0 and, in a closed fluid, the uniform source lambda taken out (solve())."""
        unknown = self.unknown
        p = np.zeros(len(unknown))
        p[unknown] = p_unknown
        if self.closure is not None:
            row, one = self.closure
            pin = np.flatnonzero(~unknown)[0]
            lam = ((row @ p)[0] - b[pin]) / ((row @ one)[0] - 1.0)
            p -= lam * one
        return p

    def level(self, p):
        """The level of a pinned (closed or periodic) fluid is free: put it at p >= 0, since
        negative pressures in the symmetric gradient (19) attract particles (tensile
        instability; the cavity's low-pressure corner clumped and blew up with the mean at 0)."""
        return p - p.min() if self.pinned else p

