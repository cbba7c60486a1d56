"""Solvers of the pressure Poisson system (4): Krylov or direct, and the preconditioner kept across steps."""

from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import multigrid, petsc


@dataclass(frozen=True)
class SolverSettings:
    """How (4) is solved: the case's [poisson] table (docs/method.md)."""

    solver: str = "bicgstab"  # 'bicgstab', 'gmres' or 'direct'
    preconditioner: str = "amg"  # 'amg', 'sa-amg', 'ilu', 'jacobi' or 'none'
    tolerance: float = 1.0e-8  # relative residual at which a solve stops
    max_iterations: int = 500
    preconditioner_reuse: int = 10  # steps a preconditioner (and the coupling's Schur complement) is kept
    backend: str = "scipy"  # 'scipy' (scipy and pyamg) or 'petsc' (petsc4py: pressure.petsc)


@dataclass
class PoissonSolve:
    """What a solve reports: iterations taken and the relative residual reached."""

    iterations: int
    residual: float
    converged: bool


class Solver:
    """A Poisson matrix prepared once per step (preconditioner or factorization), for one or
    several right-hand sides."""

    def __init__(self, matrix, settings, precond=None):
        self.matrix = matrix.tocsr()
        self.settings = settings
        self.lu = None
        self.precond = precond
        if matrix.shape[0] == 0:
            return
        if settings.backend == "petsc":
            if precond is None:
                self.precond = preconditioner(self.matrix, settings.preconditioner, "petsc", settings.solver)
        elif settings.solver == "direct":
            self.lu = spla.splu(self.matrix.tocsc())
        elif precond is None:
            self.precond = preconditioner(self.matrix, settings.preconditioner)

    def solve(self, rhs, x0=None) -> tuple[np.ndarray, PoissonSolve]:
        """Solve matrix x = rhs to settings.tolerance (relative residual)."""
        matrix, settings = self.matrix, self.settings
        n = matrix.shape[0]
        norm_b = np.linalg.norm(rhs)
        if n == 0 or norm_b == 0.0:
            return np.zeros(n), PoissonSolve(0, 0.0, True)
        if self.lu is not None:
            x = self.lu.solve(rhs)
            res = np.linalg.norm(rhs - matrix @ x) / norm_b
            return x, PoissonSolve(1, res, bool(np.isfinite(res) and res <= max(settings.tolerance, 1e-10)))
        if settings.backend == "petsc":
            x, iterations, ok = petsc.solve(matrix, rhs, x0, self.precond, settings.tolerance, settings.max_iterations)
            res = np.linalg.norm(multigrid.residual(matrix, x, rhs)) / norm_b
            ok = ok and bool(np.isfinite(res)) and (settings.solver != "direct" or res <= max(settings.tolerance, 1e-10))
            return x, PoissonSolve(max(iterations, 1), float(res), ok)
        return krylov(multigrid.operator(matrix), rhs, x0, self.precond, settings)

    def apply(self, r):
        """The preconditioner (or the factorization) applied to r: an approximate solve."""
        if self.lu is not None:
            return self.lu.solve(r)
        return r.copy() if self.precond is None else self.precond @ r


def krylov(operator, rhs, x0, precond, settings) -> tuple[np.ndarray, PoissonSolve]:
    """operator x = rhs by settings' Krylov method ('direct' takes BiCGSTAB: precond is then the
    factorization) to settings.tolerance of |rhs|; operator: a matrix or a LinearOperator."""
    norm_b = np.linalg.norm(rhs)
    count = [0]

    def callback(_):
        count[0] += 1

    method = spla.gmres if settings.solver == "gmres" else spla.bicgstab
    kwargs = {"restart": 50, "callback_type": "pr_norm"} if settings.solver == "gmres" else {}
    x, info = method(
        operator, rhs, x0=x0, rtol=settings.tolerance, atol=0.0, maxiter=settings.max_iterations, M=precond,
        callback=callback, **kwargs
    )
    res = np.linalg.norm(rhs - operator @ x) / norm_b
    ok = info == 0 and bool(np.isfinite(res))
    # scipy's bicgstab returns from a half step without calling back: that is still an iteration
    started = count[0] > 0 or x0 is None or np.linalg.norm(rhs - operator @ x0) > settings.tolerance * norm_b
    return x, PoissonSolve(max(count[0], int(started)), float(res), ok)


class PreconditionerCache:
    """Keeps a preconditioner for some steps: the matrix of the next step differs little, so the
    old hierarchy still preconditions it well, and its set-up is the costliest part of a solve.

    It is rebuilt when the system size changes, after `reuse` steps, or when a solve needs more
    than twice the iterations of the first solve after the last rebuild. What it keeps of the
    matrix is the source the preconditioner was built from (source()): for AMG the matrix less
    its kernel tail, which the hierarchy holds as its finest level anyway, rather than a second
    whole matrix beside the step's own.
    """

    def __init__(self, settings):
        self.settings = settings
        self.precond = None
        self.size = -1
        self.age = 0
        self.first_iterations = None
        self.source = None  # what the preconditioner was built from (for checkpoints)

    def solver(self, matrix) -> Solver:
        settings = self.settings
        stale = (
            self.precond is None
            or matrix.shape[0] != self.size
            or self.age >= settings.preconditioner_reuse
        )
        if settings.solver == "direct" or (settings.backend == "scipy" and settings.preconditioner == "none"):
            return Solver(matrix, settings)  # a factorization is of this step's matrix alone
        if stale:
            self.precond = self.source = None  # the old hierarchy goes before the new one is built
            self._build(source(matrix.tocsr(), settings.preconditioner, settings.solver))
            self.age, self.first_iterations = 0, None
        self.age += 1
        return Solver(matrix, settings, self.precond)

    def _build(self, src):
        settings = self.settings
        self.source = src
        self.precond = preconditioner(src, settings.preconditioner, settings.backend, settings.solver, from_source=True)
        self.size = src.shape[0]

    def report(self, iterations):
        """Iterations of this step's main solve: too many and the next step rebuilds."""
        if self.first_iterations is None:
            self.first_iterations = max(iterations, 1)
        elif iterations > 2 * self.first_iterations + 2:
            self.age = self.settings.preconditioner_reuse

    def state(self) -> dict:
        """What rebuilds this cache exactly: the source of the last rebuild, its age and iterations."""
        if self.source is None:
            return {}
        A = self.source
        return {"data": A.data, "indices": A.indices, "indptr": A.indptr, "shape": np.array(A.shape),
                "source": np.array(True), "age": np.array(self.age),
                "first_iterations": np.array(-1 if self.first_iterations is None else self.first_iterations)}

    def restore(self, state: dict):
        """The cache as state() saw it: the same source gives the same (deterministic) hierarchy.
        A state without the "source" key holds the whole matrix (checkpoints written before the
        cache kept its source): the source is taken from it."""
        if not state:
            return
        settings = self.settings
        A = sp.csr_matrix((state["data"], state["indices"], state["indptr"]), shape=tuple(state["shape"]))
        self._build(A if "source" in state else source(A, settings.preconditioner, settings.solver))
        self.age = int(state["age"])
        first = int(state["first_iterations"])
        self.first_iterations = None if first < 0 else first


# an AMG hierarchy is built from the matrix less its entries under this fraction of their row's
# diagonal (the kernel's tail at the edge of its support), lumped onto the diagonal so that row
# sums are kept; the Krylov method still solves the whole matrix (docs/method.md, 6.3)
AMG_DROP = 0.005


@numba.njit(cache=True)
def _sparsified(indptr, indices, data, drop, out_indptr, out_indices, out_data):
    """The rows of sparsified() into out_*, stored as scipy stores the sum of the kept entries
    and the diagonal of the lumped ones: repeats summed, zeros left out, each row in the reverse
    order of its columns' first appearance. The AMG set-up reads the entries in their stored
    order, so the order is part of the hierarchy it builds."""
    n = len(indptr) - 1
    after = np.full(n, -1)  # the row's columns as a linked list, newest first
    total = np.zeros(n)  # the row's entries, repeats summed
    lumped_in = np.zeros(n, dtype=np.bool_)
    nnz = 0
    for i in range(n):
        head, length = -2, 0
        for q in range(indptr[i], indptr[i + 1]):
            j = indices[q]
            total[j] += data[q]
            if after[j] == -1:
                after[j], head, length = head, j, length + 1
        cut = drop * abs(total[i])
        lumped = 0.0
        for q in range(indptr[i], indptr[i + 1]):  # in stored order, each column once
            j = indices[q]
            if j != i and not lumped_in[j] and abs(total[j]) < cut:
                lumped += total[j]
                lumped_in[j] = True
        for _ in range(length):
            if not lumped_in[head]:
                value = total[head] + lumped if head == i else total[head]
                if value != 0.0:
                    out_indices[nnz] = head
                    out_data[nnz] = value
                    nnz += 1
            j, head = head, after[head]
            after[j], total[j], lumped_in[j] = -1, 0.0, False
        out_indptr[i + 1] = nnz
    return nnz


def sparsified(matrix, drop=AMG_DROP):
    """matrix without its off-diagonal entries under drop |a_ii|, each row's dropped sum added to
    its diagonal."""
    A = matrix.tocsr()
    n = A.shape[0]
    indptr = np.zeros(n + 1, dtype=A.indptr.dtype)
    indices, data = np.empty(A.nnz + n, dtype=A.indices.dtype), np.empty(A.nnz + n)
    nnz = _sparsified(A.indptr, A.indices, A.data, float(drop), indptr, indices, data)
    return sp.csr_matrix((data[:nnz], indices[:nnz], indptr), shape=A.shape)


def source(matrix, kind, solver="bicgstab"):
    """The matrix a preconditioner of kind is built from: for AMG the matrix less its kernel
    tail (sparsified), else the matrix itself."""
    return sparsified(matrix) if kind in ("amg", "sa-amg") and solver != "direct" else matrix


def preconditioner(matrix, kind, backend="scipy", solver="bicgstab", from_source=False):
    """The preconditioner of kind for matrix: an operator M with M @ r ~ matrix^-1 r; from_source:
    matrix is already source(matrix, kind), as a PreconditionerCache keeps it. Under the 'petsc'
    backend, a PETSc KSP set up with it (pressure.petsc), the AMG kinds from the matrix less its
    kernel tail as here."""
    src = matrix if from_source else source(matrix, kind, solver)
    if backend == "petsc":
        return petsc.Preconditioner(src, kind, solver)
    if kind == "none":
        return None
    if kind == "jacobi":
        inv = 1.0 / src.diagonal()
        return spla.LinearOperator(src.shape, matvec=lambda v: inv * v)
    if kind == "ilu":
        try:
            ilu = spla.spilu(src.tocsc(), drop_tol=1e-4, fill_factor=10)
            return spla.LinearOperator(src.shape, matvec=ilu.solve)
        except RuntimeError:  # an exactly singular factor: AMG does not need one
            kind = "amg"
            src = sparsified(src)
    import pyamg

    if kind == "sa-amg":
        ml = pyamg.smoothed_aggregation_solver(src, symmetry="nonsymmetric", max_coarse=500, coarse_solver="splu")
    else:  # classical Ruge-Stueben AMG: the cheaper set-up and fewer iterations here (benchmarks/)
        ml = pyamg.ruge_stuben_solver(src, max_coarse=500, coarse_solver="splu")
    return multigrid.VCycle(ml).aslinearoperator()
