"""The pressure Poisson system (4): assembly from the fluid pairs and its preconditioned solve."""

from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


@dataclass
class PoissonSolve:
    """What a solve reports: iterations taken and the relative residual reached."""

    iterations: int
    residual: float
    converged: bool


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


class Solver:
    """A Poisson matrix prepared once per step (preconditioner or factorization), for one or
    several right-hand sides."""

    def __init__(self, matrix, cfg, precond=None):
        self.matrix = matrix.tocsr()
        self.cfg = cfg
        self.lu = None
        self.precond = precond
        if matrix.shape[0] == 0:
            return
        if cfg.solver == "direct":
            self.lu = spla.splu(self.matrix.tocsc())
        elif precond is None:
            self.precond = preconditioner(self.matrix, cfg.preconditioner)

    def solve(self, rhs, x0=None) -> tuple[np.ndarray, PoissonSolve]:
        """Solve matrix x = rhs to cfg.tolerance (relative residual)."""
        matrix, cfg = self.matrix, self.cfg
        n = matrix.shape[0]
        norm_b = np.linalg.norm(rhs)
        if n == 0 or norm_b == 0.0:
            return np.zeros(n), PoissonSolve(0, 0.0, True)
        if self.lu is not None:
            x = self.lu.solve(rhs)
            res = np.linalg.norm(rhs - matrix @ x) / norm_b
            return x, PoissonSolve(1, res, bool(np.isfinite(res) and res <= max(cfg.tolerance, 1e-10)))
        count = [0]

        def callback(_):
            count[0] += 1

        method = spla.bicgstab if cfg.solver == "bicgstab" else spla.gmres
        kwargs = {"restart": 50, "callback_type": "pr_norm"} if cfg.solver == "gmres" else {}
        x, info = method(
            matrix, rhs, x0=x0, rtol=cfg.tolerance, atol=0.0, maxiter=cfg.max_iterations, M=self.precond,
            callback=callback, **kwargs
        )
        res = np.linalg.norm(rhs - matrix @ x) / norm_b
        ok = info == 0 and bool(np.isfinite(res))
        # scipy's bicgstab returns from a half step without calling back: that is still an iteration
        started = x0 is None or np.linalg.norm(rhs - matrix @ x0) > cfg.tolerance * norm_b
        return x, PoissonSolve(max(count[0], int(started)), float(res), ok)


def solve(matrix, rhs, x0, cfg) -> tuple[np.ndarray, PoissonSolve]:
    """Solve matrix x = rhs to cfg.tolerance (relative) with cfg.solver and cfg.preconditioner."""
    return Solver(matrix, cfg).solve(rhs, x0)


class PreconditionerCache:
    """Keeps a preconditioner for some steps: the matrix of the next step differs little, so the
    old hierarchy still preconditions it well, and its set-up is the costliest part of a solve.

    It is rebuilt when the system size changes, after `reuse` steps, or when a solve needs more
    than twice the iterations of the first solve after the last rebuild.
    """

    def __init__(self, cfg):
        self.cfg = cfg
        self.precond = None
        self.size = -1
        self.age = 0
        self.first_iterations = None
        self.matrix = None  # the matrix the preconditioner was built from (for checkpoints)

    def solver(self, matrix) -> Solver:
        cfg = self.cfg
        stale = (
            self.precond is None
            or matrix.shape[0] != self.size
            or self.age >= cfg.preconditioner_reuse
        )
        if cfg.solver == "direct" or cfg.preconditioner == "none":
            return Solver(matrix, cfg)
        if stale:
            self.matrix = matrix.tocsr()
            self.precond = preconditioner(self.matrix, cfg.preconditioner)
            self.size, self.age, self.first_iterations = matrix.shape[0], 0, None
        self.age += 1
        return Solver(matrix, cfg, self.precond)

    def report(self, iterations):
        """Iterations of this step's main solve: too many and the next step rebuilds."""
        if self.first_iterations is None:
            self.first_iterations = max(iterations, 1)
        elif iterations > 2 * self.first_iterations + 2:
            self.age = self.cfg.preconditioner_reuse


    def state(self) -> dict:
        """What rebuilds this cache exactly: the matrix of the last rebuild, its age and iterations."""
        if self.matrix is None:
            return {}
        A = self.matrix
        return {"data": A.data, "indices": A.indices, "indptr": A.indptr, "shape": np.array(A.shape),
                "age": np.array(self.age), "first_iterations": np.array(-1 if self.first_iterations is None else self.first_iterations)}

    def restore(self, state: dict):
        """The cache as state() saw it: the same matrix gives the same (deterministic) hierarchy."""
        if not state:
            return
        self.matrix = sp.csr_matrix((state["data"], state["indices"], state["indptr"]), shape=tuple(state["shape"]))
        self.precond = preconditioner(self.matrix, self.cfg.preconditioner)
        self.size, self.age = self.matrix.shape[0], int(state["age"])
        first = int(state["first_iterations"])
        self.first_iterations = None if first < 0 else first


AUTO_ILU_BELOW = 4000  # unknowns: under this, ILU preconditions a step's solve faster than AMG


def preconditioner(matrix, kind):
    if kind == "auto":
        kind = "ilu" if matrix.shape[0] < AUTO_ILU_BELOW else "amg"
    if kind == "none":
        return None
    if kind == "jacobi":
        inv = 1.0 / matrix.diagonal()
        return spla.LinearOperator(matrix.shape, matvec=lambda v: inv * v)
    if kind == "ilu":
        try:
            ilu = spla.spilu(matrix.tocsc(), drop_tol=1e-4, fill_factor=10)
            return spla.LinearOperator(matrix.shape, matvec=ilu.solve)
        except RuntimeError:  # an exactly singular factor: AMG does not need one
            kind = "amg"
    import pyamg

    if kind == "sa-amg":
        ml = pyamg.smoothed_aggregation_solver(matrix, symmetry="nonsymmetric", max_coarse=500, coarse_solver="splu")
    else:  # classical Ruge-Stueben AMG: the cheaper set-up and fewer iterations here (benchmarks/)
        ml = pyamg.ruge_stuben_solver(matrix, max_coarse=500, coarse_solver="splu")
    return ml.aspreconditioner(cycle="V")
