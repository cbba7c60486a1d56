"""Products with the Poisson matrix in parallel, and one V-cycle of a pyamg hierarchy built on them.

The V-cycle does pyamg's operations (its MultilevelSolver.solve with one cycle) in the same
order, with the same Gauss-Seidel sweeps and coarse solver, so that it gives the same numbers
bit for bit. What it leaves out is the residual norm that pyamg computes before and after each
cycle, two products with the finest matrix per application that a preconditioner does not need.
The products run in parallel rows, each row summed in its stored order as scipy sums it, so the
result does not depend on the thread count.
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


def operator(A):
    """A as a LinearOperator whose products run in parallel (for the Krylov methods)."""
    return spla.LinearOperator(A.shape, matvec=lambda v: matvec(A, v.ravel()), dtype=float)


class VCycle:
    """M r, one V-cycle from zero of the pyamg hierarchy ml with symmetric Gauss-Seidel smoothing
    (pyamg's defaults for its Ruge-Stueben and smoothed-aggregation solvers)."""

    def __init__(self, ml):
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

    def __call__(self, b):
        return self._solve(0, np.ascontiguousarray(np.ravel(b), dtype=np.float64))

    def _solve(self, lvl, b):
        """x with A_lvl x ~ b: the coarse solver's at the coarsest level (a small matrix is that
        level alone), else one cycle from zero."""
        if lvl == len(self.A):
            return np.ascontiguousarray(np.ravel(self.ml.coarse_solver(self.ml.levels[-1].A, b)))
        A = self.A[lvl]
        x = np.zeros_like(b)
        self._smooth(A, x, b)
        coarse_x = self._solve(lvl + 1, matvec(self.R[lvl], residual(A, x, b)))
        _add_product(self.P[lvl], coarse_x, x)
        self._smooth(A, x, b)
        return x

    @staticmethod
    def _smooth(A, x, b):
        n = len(x)
        amg_core.gauss_seidel(A.indptr, A.indices, A.data, x, b, 0, n, 1)
        amg_core.gauss_seidel(A.indptr, A.indices, A.data, x, b, n - 1, -1, -1)

    def aslinearoperator(self):
        return spla.LinearOperator(self.shape, matvec=self, dtype=float)
