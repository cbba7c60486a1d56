"""The pressure Poisson system (4): structure of the fluid matrix, the solvers, and a parabola."""

import numpy as np
import pytest
import scipy.sparse as sp

from igcbsph.fluid import operators as op
from igcbsph.fluid.kernels import KERNEL_IDS, smoothing_length, w
from igcbsph.fluid.neighbours import Box, find_pairs
from igcbsph.pressure import assembly
from igcbsph.pressure import solvers as pressure
from igcbsph.pressure.solvers import SolverSettings

L0 = 0.1
RHO0 = 1000.0
KIND = KERNEL_IDS["quintic"]
R_E = 3.3 * L0
H = smoothing_length(KIND, R_E)


def lattice(nx, ny, jitter=0.0, seed=0):
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * L0, (np.arange(ny) + 0.5) * L0)
    x = np.column_stack([X.ravel(), Y.ravel()])
    if jitter:
        x = x + jitter * L0 * (2.0 * np.random.default_rng(seed).random(x.shape) - 1.0)
    return x


def system(x, box=None):
    pairs = find_pairs(x, x, R_E, H, KIND, box or Box.open(), exclude_self=True)
    m = np.full(len(x), RHO0 * L0 * L0)
    rho = op.density(pairs.start, pairs.j, pairs.w, m, float(w(0.0, H, KIND)))
    return pairs, m, rho


@pytest.fixture(scope="module")
def drop():
    """A jittered round drop; its surface particles (rho < 0.95 rho0) are the Dirichlet set."""
    x = lattice(20, 20, jitter=0.15, seed=4)
    x = x[np.hypot(*(x - x.mean(axis=0)).T) < 0.9]
    pairs, m, rho = system(x)
    unknown = rho >= 0.95 * RHO0
    assert 0 < (~unknown).sum() < len(x) // 2
    A, local = assembly.fluid_matrix(pairs, m, unknown)
    return pairs, m, rho, unknown, A, local


def test_local_index(drop):
    pairs, m, rho, unknown, A, local = drop
    assert A.shape == (unknown.sum(), unknown.sum())
    np.testing.assert_array_equal(local[unknown], np.arange(unknown.sum()))
    assert np.all(local[~unknown] == -1)


def test_matrix_is_symmetric(drop):
    A = drop[4]
    assert abs(A - A.T).max() == 0.0  # f_ij = f_ji and equal masses: exactly symmetric


def test_diagonal_positive_and_row_sums(drop):
    pairs, m, rho, unknown, A, local = drop
    d = A.diagonal()
    assert np.all(d > 0.0)
    off = A - sp.diags(d)
    assert off.max() <= 0.0  # an M-matrix: non-positive off-diagonals
    rows = np.asarray(A.sum(axis=1)).ravel()
    touches_dirichlet = op.any_neighbour(pairs.start, pairs.j, ~unknown)[unknown]
    assert touches_dirichlet.any() and (~touches_dirichlet).any()
    assert np.all(rows >= -1e-13 * d)
    np.testing.assert_allclose(rows[~touches_dirichlet], 0.0, atol=1e-13 * d.max())
    assert np.all(rows[touches_dirichlet] > 0.0)
    # exactly the coefficients of the Dirichlet neighbours, which left the columns
    i = np.repeat(np.arange(len(rho)), pairs.count)
    known = ~unknown[pairs.j] & unknown[i]
    ref = np.bincount(local[i[known]], weights=-2.0 * m[pairs.j[known]] * pairs.f[known], minlength=len(d))
    np.testing.assert_allclose(rows, ref, rtol=1e-9, atol=1e-13 * d.max())


def test_matrix_is_minus_rho_times_the_laplacian(drop):
    """Slow twin: A p = -rho_i lap p_i of (10) at the unknowns when the known pressures are 0."""
    pairs, m, rho, unknown, A, local = drop
    p = np.random.default_rng(2).normal(size=len(rho))
    p[~unknown] = 0.0
    i = np.repeat(np.arange(len(rho)), np.diff(pairs.start))
    lap = 2.0 / rho * np.bincount(i, weights=m[pairs.j] * (p[i] - p[pairs.j]) * pairs.f, minlength=len(rho))
    ref = -(rho * lap)[unknown]
    assert np.abs(A @ p[unknown] - ref).max() < 1e-12 * np.abs(ref).max()


# -- the solvers ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small_system():
    # ~1000 unknowns: more than AMG's max_coarse (500), so AMG really builds a hierarchy
    x = lattice(32, 32, jitter=0.05, seed=1)
    pairs, m, rho = system(x)
    unknown = x[:, 1] < x[:, 1].max() - 0.6 * L0  # Dirichlet top row
    A, _ = assembly.fluid_matrix(pairs, m, unknown)
    x_true = np.random.default_rng(3).normal(size=A.shape[0])
    return A, x_true, A @ x_true


@pytest.mark.parametrize("solver", ["bicgstab", "gmres", "direct"])
@pytest.mark.parametrize("precond", ["amg", "sa-amg", "ilu", "jacobi", "none"])
def test_solve_recovers_known_solution(small_system, solver, precond):
    A, x_true, b = small_system
    tol = 1e-10
    cfg = SolverSettings(solver=solver, preconditioner=precond, tolerance=tol, max_iterations=500)
    x, report = pressure.Solver(A, cfg).solve(b, np.zeros_like(b))
    assert report.converged
    res = np.linalg.norm(b - A @ x) / np.linalg.norm(b)
    assert res <= tol
    assert report.residual == pytest.approx(res, rel=1e-6, abs=1e-16)
    assert 0 <= report.iterations <= 500
    # cond(A) ~ 1.3e3, so the error is at most ~1e-7; measured <= 5.4e-8 (bicgstab, none)
    assert np.linalg.norm(x - x_true) / np.linalg.norm(x_true) < 1e-6


def test_solve_reports_failure_when_out_of_iterations(small_system):
    A, x_true, b = small_system
    cfg = SolverSettings(solver="bicgstab", preconditioner="none", tolerance=1e-12, max_iterations=3)
    _, report = pressure.Solver(A, cfg).solve(b, np.zeros_like(b))
    assert not report.converged
    assert report.residual > 1e-12


def test_solve_zero_rhs_and_empty_system(small_system):
    A, _, b = small_system
    x, report = pressure.Solver(A, SolverSettings()).solve(np.zeros_like(b), None)
    assert report.converged and np.all(x == 0.0)
    x, report = pressure.Solver(sp.csr_matrix((0, 0)), SolverSettings()).solve(np.zeros(0), np.zeros(0))
    assert report.converged and len(x) == 0


def test_initial_guess_is_used(small_system):
    A, x_true, b = small_system
    cfg = SolverSettings(solver="gmres", preconditioner="jacobi", tolerance=1e-8, max_iterations=500)
    _, cold = pressure.Solver(A, cfg).solve(b, np.zeros_like(b))
    _, warm = pressure.Solver(A, cfg).solve(b, x_true + 1e-9 * np.random.default_rng(0).normal(size=len(b)))
    assert warm.converged and warm.iterations < cold.iterations



def test_preconditioner_cache_keeps_the_amg_source_and_restores_old_and_new_states_bit_for_bit(small_system):
    A, _, b = small_system
    cache = pressure.PreconditionerCache(SolverSettings())
    cache.solver(A)
    bits = (cache.precond @ b).view(np.uint64)
    state = cache.state()
    # the matrix less its kernel tail, not a second whole matrix beside the step's own
    assert len(state["data"]) < A.nnz and state["shape"].tolist() == list(A.shape)
    new = pressure.PreconditionerCache(SolverSettings())
    new.restore(state)
    # a state from before the cache kept its source holds the whole matrix
    old_state = {"data": A.data, "indices": A.indices, "indptr": A.indptr, "shape": np.array(A.shape),
                 "age": state["age"], "first_iterations": state["first_iterations"]}
    old = pressure.PreconditionerCache(SolverSettings())
    old.restore(old_state)
    for restored in (new, old):
        assert np.array_equal((restored.precond @ b).view(np.uint64), bits)
        assert restored.age == cache.age

# -- a parabola: lap p = c with p = 0 on the top row ---------------------------------------------
def test_poisson_column_gives_a_parabola():
    """A column periodic in x (12 l0 wide, 30 rows), p = 0 on the top row, lap p = c elsewhere.

    The free bottom edge of the lattice acts as dp/dy = 0 at y = 0 (half a spacing below the
    bottom row), so p = c/2 (y^2 - y_top^2). Measured: max error 0.74 % of c y_top^2 / 2 in the
    interior (rows more than r_e from either end), 0.98 % over all rows (both halve with l0/H);
    the interior curvature from a quadratic fit is c (1 + 6.0e-4), the lattice moment error.
    """
    nx, ny = 12, 30  # 12 l0 > 3 r_e: three cells across the periodic axis
    x = lattice(nx, ny)
    pairs, m, rho = system(x, Box(np.zeros(2), np.array([nx * L0, 10.0]), np.array([True, False])))
    y = x[:, 1]
    y_top = y.max()
    unknown = y < y_top - 0.5 * L0
    A, _ = assembly.fluid_matrix(pairs, m, unknown)
    c = 2.0
    cfg = SolverSettings(solver="bicgstab", preconditioner="amg", tolerance=1e-12, max_iterations=500)
    p_u, report = pressure.Solver(A, cfg).solve(-(rho * c)[unknown], np.zeros(unknown.sum()))
    assert report.converged
    p = np.zeros(len(x))
    p[unknown] = p_u
    exact = 0.5 * c * (y**2 - y_top**2)
    scale = 0.5 * c * y_top**2
    # no x dependence: every column is the same to round-off
    assert np.ptp(p.reshape(ny, nx), axis=1).max() < 1e-10 * scale
    inner = (y > R_E) & (y < y_top - R_E)
    assert np.abs(p - exact)[inner].max() < 0.015 * scale
    assert np.abs(p - exact).max() < 0.02 * scale
    curvature = 2.0 * np.polyfit(y[inner], p[inner], 2)[0]
    assert curvature == pytest.approx(c, rel=2e-3)


def test_bicgstab_reports_at_least_one_iteration():
    x = lattice(10, 12, jitter=0.1, seed=0)
    pairs, m, rho = system(x)
    unknown = x[:, 1] < x[:, 1].max() - 0.6 * L0
    A, _ = assembly.fluid_matrix(pairs, m, unknown)  # 110 unknowns < max_coarse: AMG is exact
    b = A @ np.random.default_rng(1).normal(size=A.shape[0])
    cfg = SolverSettings(solver="bicgstab", preconditioner="amg", tolerance=1e-10, max_iterations=500)
    x_, report = pressure.Solver(A, cfg).solve(b, np.zeros_like(b))
    assert report.converged and np.linalg.norm(b - A @ x_) <= 1e-10 * np.linalg.norm(b)
    assert report.iterations >= 1


@pytest.mark.parametrize("mirror", [True, False])
def test_assembled_matrix_is_its_sparse_algebra_twin(mirror):
    """The one-sweep assembly of (4) against the same matrix written as sparse algebra: the
    fluid part plus diag(B 1) - B G_p over the unknowns, plus the mirror's diagonal. The paper's
    case at l0 = 0.02 after 30 steps (the cylinder entering the water, so the ghosts' rows reach
    the surface and the bodies' points), both surface conditions. Measured: equal to 7.6e-16 of
    the largest entry, with the same pattern; bound 1e-13."""
    from helpers import example_model

    cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.02", "time.dt=0.001",
                               f"isph.surface_pressure={'mirror' if mirror else 'zero'}")
    model.dynamic_bodies[0].v[1] = -1.0
    for _ in range(30):
        model.advance(cfg.time.dt)
    P, c, B, q, wq = model.particles, model.c, model.boundary, model.pairs, model.wpairs
    unknown = ~model.sparse if mirror else ~P.surface
    assert 0 < P.surface.sum() < P.n
    G_p = model.ghosts.G_p
    offset = np.zeros(B.size)
    system = assembly.assemble(c, P, q, unknown, np.zeros(P.n), mirror, wq, B.w, G_p, offset)

    fluid, _ = assembly.fluid_matrix(q, P.m, unknown)
    Bik = sp.csr_matrix((-2.0 * P.rho[np.repeat(np.arange(P.n), np.diff(wq.start))] * B.w[wq.j] * wq.f, wq.j, wq.start),
                        shape=(P.n, B.size))
    W = sp.diags(np.asarray(Bik.sum(axis=1)).ravel()) - Bik @ G_p
    twin = fluid + W.tocsr()[unknown][:, unknown]
    if mirror:
        weight = op.coefficient_sum(q.start, q.j, q.f, P.m) + c.rho0 * op.coefficient_sum(wq.start, wq.j, wq.f, B.w)
        near = op.any_neighbour(q.start, q.j, P.surface)
        twin = twin + sp.diags(np.where(near, 4.0 * np.maximum(c.lattice_f_sum - weight, 0.0), 0.0)[unknown])
    difference = abs(system.A - twin).max()
    assert difference <= 1e-13 * abs(twin).max(), difference / abs(twin).max()
    assert system.A.nnz == twin.tocsr().nnz
