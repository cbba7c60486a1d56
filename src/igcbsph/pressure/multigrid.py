"""Products with the Poisson matrix in parallel, and one V-cycle of a pyamg hierarchy built on them.

The V-cycle does pyamg's operations (its MultilevelSolver.solve with one cycle) in the same
order, with the same coarse solver, and on levels of fewer than 2 BLOCK_ROWS rows the same
Gauss-Seidel sweeps, so that there it gives the same numbers bit for bit. What it leaves out is
the residual norm that pyamg computes before and after each cycle, two products with the finest
matrix per application that a preconditioner does not need. A larger level is smoothed by the
hybrid Gauss-Seidel sweep (_hybrid_gauss_seidel): Gauss-Seidel within fixed blocks of rows, all
blocks at once, as hypre's hybrid smoother does over its processes. The products run in parallel
rows, each row summed in its stored order as scipy sums it. The blocks depend on the level's size
alone, so no result depends on the thread count.
"""

import numba
import numpy as np
import scipy.sparse.linalg as spla
from pyamg import amg_core

from ..fluid.indexing import U


@numba.njit(cache=True, parallel=True)
def _matvec(indptr, indices, data, x, b, sign, out):
    """out = b + sign A x, row by row (sign 0 with b = x for A x alone)."""
    for i in numba.prange(len(indptr) - 1):
        s = 0.0
        for q in range(U(indptr[i]), U(indptr[i + 1])):
            s += data[q] * x[U(indices[q])]
        out[i] = b[i] + sign * s if sign != 0.0 else s
    return out


def matvec(A, x):
    """A x for a CSR matrix A, in parallel rows."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    return _matvec(A.indptr, A.indices, A.data, x, x, 0.0, np.empty(A.shape[0]))


def residual(A, x, b):
    """b - A x, in parallel rows."""
    return _matvec(A.indptr, A.indices, A.data, np.ascontiguousarray(x, dtype=np.float64), b, -1.0,
                   np.empty(A.shape[0]))


def _add_product(A, x, y):
    """y + A x, into y."""
    return _matvec(A.indptr, A.indices, A.data, x, y, 1.0, y)


BLOCK_ROWS = 16384  # the fewest rows of a block of the hybrid sweep (docs/method.md, 6.3)


def block_bounds(n, block_rows=BLOCK_ROWS):
    """The blocks of rows of the hybrid sweep of an n-row level: n // block_rows equal ones
    (bounds[k] <= row < bounds[k+1]), or None for one block, pyamg's serial sweep."""
    blocks = n // block_rows
    return None if blocks < 2 else np.linspace(0, n, blocks + 1).astype(np.int64)


@numba.njit(cache=True, parallel=True)
def _hybrid_gauss_seidel(indptr, indices, data, x, b, bounds, forward, x_start):
    """One Gauss-Seidel sweep of A x = b, in place, in every block of rows at once, forward or
    backward: a row reads the values of its block's rows that this sweep has already updated,
    and those of the other blocks' rows as the sweep found them (x_start, a copy). Within a
    block, a row is pyamg's gauss_seidel row: its off-diagonal entries summed in stored order,
    then x_i = (b_i - sum) / a_ii where a_ii is not zero."""
    for i in numba.prange(len(x)):
        x_start[i] = x[i]
    for blk in numba.prange(len(bounds) - 1):
        lo, hi = bounds[blk], bounds[blk + 1]
        for t in range(hi - lo):
            i = lo + t if forward else hi - 1 - t
            s = 0.0
            diag = 0.0
            for q in range(U(indptr[i]), U(indptr[i + 1])):
                j = indices[q]
                if j == i:
                    diag = data[q]
                else:
                    s += data[q] * (x[U(j)] if (j >= lo) & (j < hi) else x_start[U(j)])
            if diag != 0.0:
                x[U(i)] = (b[U(i)] - s) / diag


def operator(A):
    """A as a LinearOperator whose products run in parallel (for the Krylov methods)."""
    return spla.LinearOperator(A.shape, matvec=lambda v: matvec(A, v.ravel()), dtype=float)


class VCycle:
    """M r, one V-cycle from zero of the pyamg hierarchy ml with symmetric Gauss-Seidel smoothing
    (pyamg's defaults for its Ruge-Stueben and smoothed-aggregation solvers), hybrid on the levels
    of at least 2 block_rows rows."""

    def __init__(self, ml, block_rows=BLOCK_ROWS):
        for level in ml.levels[:-1]:
            for smoother in (level.presmoother, level.postsmoother):
                if getattr(smoother, "keywords", None) != {"iterations": 1, "sweep": "symmetric"}:
                    raise ValueError("VCycle: the hierarchy must smooth with one symmetric Gauss-Seidel sweep")
        self.ml = ml
        self.shape = ml.levels[0].A.shape
        # smoothed aggregation keeps some operators as BSR of 1 x 1 blocks: the same entries in CSR
        self.A = [level.A.tocsr() for level in ml.levels[:-1]]
        self.P = [level.P.tocsr() for level in ml.levels[:-1]]
        self.R = [level.R.tocsr() for level in ml.levels[:-1]]
        self.blocks = [block_bounds(A.shape[0], block_rows) for A in self.A]
        self.x_start = [None if bounds is None else np.empty(A.shape[0]) for A, bounds in zip(self.A, self.blocks)]

    def __call__(self, b):
        return self._solve(0, np.ascontiguousarray(np.ravel(b), dtype=np.float64))

    def _solve(self, lvl, b):
        """x with A_lvl x ~ b: the coarse solver's at the coarsest level (a small matrix is that
        level alone), else one cycle from zero."""
        if lvl == len(self.A):
            return np.ascontiguousarray(np.ravel(self.ml.coarse_solver(self.ml.levels[-1].A, b)))
        A = self.A[lvl]
        x = np.zeros_like(b)
        self._smooth(lvl, x, b)
        coarse_x = self._solve(lvl + 1, matvec(self.R[lvl], residual(A, x, b)))
        _add_product(self.P[lvl], coarse_x, x)
        self._smooth(lvl, x, b)
        return x

    def _smooth(self, lvl, x, b):
        """One symmetric sweep: forward, then backward."""
        A, bounds = self.A[lvl], self.blocks[lvl]
        if bounds is None:
            n = len(x)
            amg_core.gauss_seidel(A.indptr, A.indices, A.data, x, b, 0, n, 1)
            amg_core.gauss_seidel(A.indptr, A.indices, A.data, x, b, n - 1, -1, -1)
            return
        for forward in (True, False):
            _hybrid_gauss_seidel(A.indptr, A.indices, A.data, x, b, bounds, forward, self.x_start[lvl])

    def aslinearoperator(self):
        return spla.LinearOperator(self.shape, matvec=self, dtype=float)
