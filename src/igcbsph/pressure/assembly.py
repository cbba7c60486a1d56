"""The pressure Poisson system (4) in one place: the fluid part (10), the walls' part (20) with the
integration-point pressure (26), the free-surface mirror and the closure of a closed fluid."""

from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp

from ..errors import RunFailure
from ..fluid.indexing import U
from ..fluid import operators as op
from .solvers import PreconditionerCache, Solver


@numba.njit(cache=True)
def _row(i, start, j, f, m, unknown, local, wstart, wk, wcoef, g_ptr, g_col, g_val, extra, mark, cols, vals, o):
    """Row i of (4), -rho_i lap p_i with the walls' part (20), written from cols[o], vals[o]; its length.

    The fluid part (10), scaled by rho_i so that it is symmetric, is -2 sum_j m_j f_ij (p_i - p_j):
    the diagonal first, then the unknown neighbours in pair order. The walls' part is
    sum_k B_ik (p_i - p_k), B_ik = -2 rho_i w_k f_ik, with p_k = sum_g G_kg p_g + offset (26):
    B_ik on the diagonal and -B_ik G_kg in column g, merged where g is already in the row.
    Known pressures (p = 0) drop out of the columns; extra: a diagonal term (the surface
    mirror). mark (-1 over all particles) is left as it was found.
    """
    walls = wstart[i + 1] > wstart[i]
    n = 1
    cols[o] = local[i]
    d = extra[i]
    for p in range(U(start[i]), U(start[i + 1])):
        jj = U(j[p])
        a = -2.0 * m[jj] * f[p]
        d += a
        if unknown[jj]:
            cols[o + n] = local[jj]
            vals[o + n] = -a
            if walls:
                mark[jj] = n
            n += 1
    if walls:
        mark[i] = 0
        vals[o] = d
        for p in range(U(wstart[i]), U(wstart[i + 1])):
            kk = wk[p]
            vals[o] += wcoef[p]
            for q in range(U(g_ptr[kk]), U(g_ptr[kk + 1])):
                g = U(g_col[q])
                if not unknown[g]:
                    continue
                if mark[g] < 0:
                    mark[g] = n
                    cols[o + n] = local[g]
                    vals[o + n] = 0.0
                    n += 1
                vals[o + mark[g]] -= wcoef[p] * g_val[q]
        mark[i] = -1
        for p in range(U(start[i]), U(start[i + 1])):
            mark[U(j[p])] = -1
        for p in range(U(wstart[i]), U(wstart[i + 1])):
            for q in range(U(g_ptr[wk[p]]), U(g_ptr[wk[p] + 1])):
                mark[U(g_col[q])] = -1
    else:
        vals[o] = d
    return n


@numba.njit(cache=True, parallel=True)
def _poisson_matrix(start, j, f, m, unknown, wstart, wk, wcoef, g_ptr, g_col, g_val, extra, chunks):
    """CSR of (4) over the unknown particles (row order kept) by _row, in two sweeps (count,
    fill) over at most `chunks` chunks of rows; every row is built alone, so the matrix does not
    depend on the thread count. A row without walls is counted without being built."""
    n_all = len(start) - 1
    local = -np.ones(n_all, dtype=np.int64)
    rows = np.empty(n_all, dtype=np.int64)
    nu = 0
    longest = 1
    for i in range(n_all):
        if unknown[i]:
            local[i] = nu
            rows[nu] = i
            nu += 1
            length = 1 + start[i + 1] - start[i]
            for p in range(wstart[i], wstart[i + 1]):
                length += g_ptr[wk[p] + 1] - g_ptr[wk[p]]
            longest = max(longest, length)
    nchunk = max(1, min(nu, chunks))
    counts = np.zeros(nu + 1, dtype=np.int64)
    for c in numba.prange(nchunk):
        mark = -np.ones(n_all, dtype=np.int64)
        cols = np.empty(longest, dtype=np.int64)
        vals = np.empty(longest)
        for r in range(c * nu // nchunk, (c + 1) * nu // nchunk):
            i = rows[r]
            if wstart[i + 1] == wstart[i]:  # a fluid row: the diagonal and its unknown neighbours
                n = 1
                for p in range(U(start[i]), U(start[i + 1])):
                    n += unknown[U(j[p])]
                counts[r + 1] = n
                continue
            counts[r + 1] = _row(i, start, j, f, m, unknown, local, wstart, wk, wcoef, g_ptr, g_col, g_val, extra,
                                 mark, cols, vals, 0)
    for r in range(nu):
        counts[r + 1] += counts[r]
    indices = np.empty(counts[nu], dtype=np.int32)  # the CSR scipy keeps: columns < 2^31
    data = np.empty(counts[nu])
    for c in numba.prange(nchunk):
        mark = -np.ones(n_all, dtype=np.int64)
        for r in range(c * nu // nchunk, (c + 1) * nu // nchunk):
            _row(rows[r], start, j, f, m, unknown, local, wstart, wk, wcoef, g_ptr, g_col, g_val, extra, mark, indices,
                 data, counts[r])
    return counts, indices, data, local


NO_WALL = (np.empty(0, dtype=np.int64), np.empty(0), np.zeros(1, dtype=np.int64), np.empty(0, dtype=np.int64), np.empty(0))


def poisson_matrix(pairs, m, unknown, extra=None, wpairs=None, wcoef=None, G_p=None):
    """(4)'s matrix over the unknown particles (_row) and their local index: the fluid part, with
    the walls' part where wpairs (their coefficients B_ik in wcoef, the pressure rows G_p) are
    given, and a diagonal extra (the surface mirror)."""
    n = len(unknown)
    extra = np.zeros(n) if extra is None else extra
    if wpairs is None:
        wstart = np.zeros(n + 1, dtype=np.int64)
        wk, wcoef, g_ptr, g_col, g_val = NO_WALL
    else:
        wstart, wk = wpairs.start, wpairs.j
        g_ptr, g_col, g_val = G_p.indptr, G_p.indices, G_p.data
    indptr, indices, data, local = _poisson_matrix(pairs.start, pairs.j, pairs.f, m, unknown, wstart, wk, wcoef,
                                                   g_ptr, g_col, g_val, extra, 8 * numba.get_num_threads())
    nu = len(indptr) - 1
    return sp.csr_matrix((data, indices, indptr), shape=(nu, nu)), local


def fluid_matrix(pairs, m, unknown):
    """The fluid part (10) of the Poisson matrix over the unknown particles, and their local index."""
    return poisson_matrix(pairs, m, unknown)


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
    b = -(P.rho * rhs)
    weight = op.coefficient_sum(q.start, q.j, q.f, P.m)
    wall = wcoef = None
    if wpairs is not None:
        wq = wpairs
        rho_i = P.rho[np.repeat(np.arange(P.n), np.diff(wq.start))]
        wcoef = -2.0 * rho_i * area[wq.j] * wq.f
        wall = wq.matrix(wcoef, len(area))
        b += wall @ offset
        weight += c.rho0 * op.coefficient_sum(wq.start, wq.j, wq.f, area)  # the same sum, areas for masses
    extra = None
    if mirror:
        near = op.any_neighbour(q.start, q.j, P.surface)
        missing = np.maximum(c.lattice_f_sum - weight, 0.0)
        extra = np.where(near, 4.0 * missing, 0.0)
    A, _ = poisson_matrix(q, P.m, unknown, extra, wpairs, wcoef, G_p)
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

