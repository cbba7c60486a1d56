"""The Poisson solve by PETSc (petsc4py), chosen with poisson.backend = 'petsc': a KSP
(BiCGSTAB, GMRES, or LU for 'direct') preconditioned by hypre's BoomerAMG ('amg'), PETSc's
GAMG ('sa-amg'), ILU(0), Jacobi or nothing. petsc4py is optional: available() says whether it
imports (README: the PETSc backend)."""

try:
    import petsc4py

    # PETSc's own signal handlers would take SIGINT and SIGTERM from the run's checkpointing
    petsc4py.init(["igcbsph", "-no_signal_handler"])
    from petsc4py import PETSc
except ImportError:  # not installed: the backend is refused at set-up (setup.build)
    PETSc = None

KSP_TYPES = {"bicgstab": "bcgs", "gmres": "gmres", "direct": "preonly"}
PC_TYPES = {"amg": "hypre", "sa-amg": "gamg", "ilu": "ilu", "jacobi": "jacobi", "none": "none"}


def available() -> bool:
    return PETSc is not None


def petsc_matrix(matrix):
    """(PETSc matrix, its arrays): a scipy CSR matrix as a sequential PETSc AIJ matrix on arrays
    of its own (columns sorted in each row, as PETSc takes them without a copy); the arrays must
    live as long as the matrix is used."""
    A = matrix.tocsr().sorted_indices()
    csr = (A.indptr.astype(PETSc.IntType), A.indices.astype(PETSc.IntType), A.data.astype(PETSc.ScalarType))
    return PETSc.Mat().createAIJWithArrays(A.shape, csr, comm=PETSc.COMM_SELF), csr


class Preconditioner:
    """A KSP whose preconditioner is set up once from P (the matrix, or for AMG the matrix less
    its kernel tail) and kept while the operator changes from step to step; `pc @ r` applies it
    once, as the coupling's approximate solves do."""

    def __init__(self, P, kind, solver="bicgstab"):
        self.P, self._arrays = petsc_matrix(P)
        self.ksp = ksp = PETSc.KSP().create(comm=PETSc.COMM_SELF)
        ksp.setOperators(self.P, self.P)
        ksp.setType(KSP_TYPES[solver])
        pc = ksp.getPC()
        pc.setType("lu" if solver == "direct" else PC_TYPES[kind])
        if kind == "amg" and solver != "direct":
            pc.setHYPREType("boomeramg")
        if solver == "gmres":
            ksp.setGMRESRestart(50)
        if solver != "direct":
            # the residual scipy's solvers stop on: |b - A x| <= tolerance |b|
            ksp.setPCSide(PETSc.PC.Side.RIGHT)
            ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
        pc.setReusePreconditioner(True)
        ksp.setUp()
        self.x, self.y = self.P.createVecs()

    def __matmul__(self, r):
        self.x.array[:] = r
        self.ksp.getPC().apply(self.x, self.y)
        return self.y.array.copy()


def solve(matrix, rhs, x0, precond: Preconditioner, tolerance, max_iterations):
    """matrix x = rhs by precond's KSP, its preconditioner kept; (x, iterations, converged)."""
    ksp = precond.ksp
    A, precond._operator_arrays = petsc_matrix(matrix)  # kept while the KSP holds A
    ksp.setOperators(A, precond.P)
    ksp.setTolerances(rtol=tolerance, atol=0.0, max_it=max_iterations)
    b, x = A.createVecs()
    b.array[:] = rhs
    ksp.setInitialGuessNonzero(x0 is not None)
    x.array[:] = 0.0 if x0 is None else x0
    ksp.solve(b, x)
    return x.array.copy(), ksp.getIterationNumber(), ksp.getConvergedReason() > 0
