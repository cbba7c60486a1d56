"""pressure.multigrid against what it replaces: the products against scipy's and the V-cycle
against pyamg's own preconditioner, bit for bit on a Poisson matrix (4) of a run; the hybrid
Gauss-Seidel sweep of its large levels against its definition and as a smoother against pyamg's;
and the same bits whatever the number of threads."""

import numba
import numpy as np
import pyamg
import pytest

from helpers import captured_system
from igcbsph.pressure import multigrid
from igcbsph.pressure.solvers import sparsified


@pytest.fixture(scope="module")
def paper_system():
    # the paper's case, coarse: a floating body and the free surface; 4,000 unknowns, 3 levels
    return captured_system("cylinder_drop.toml", "fluid.spacing=0.01", "time.dt=0.001")


def bits(a):
    return np.ascontiguousarray(a).view(np.int64)


def test_products_are_scipys_bit_for_bit(paper_system):
    A, b = paper_system
    x = np.random.default_rng(1).standard_normal(A.shape[0])
    assert np.array_equal(bits(multigrid.matvec(A, x)), bits(A @ x))
    assert np.array_equal(bits(multigrid.residual(A, x, b)), bits(b - A @ x))
    assert np.array_equal(bits(multigrid.operator(A) @ x), bits(A @ x))


def test_v_cycle_is_pyamgs_bit_for_bit(paper_system):
    A, _ = paper_system
    ml = pyamg.ruge_stuben_solver(sparsified(A), max_coarse=500, coarse_solver="splu")
    assert len(ml.levels) >= 3  # the recursion is exercised
    r = np.random.default_rng(2).standard_normal(A.shape[0])
    assert np.array_equal(bits(multigrid.VCycle(ml)(r)), bits(ml.aspreconditioner(cycle="V") @ r))


def test_a_single_level_is_the_coarse_solve(paper_system):
    A, _ = paper_system
    small = A[:400, :400].tocsr()
    ml = pyamg.ruge_stuben_solver(small, max_coarse=500, coarse_solver="splu")
    assert len(ml.levels) == 1
    r = np.random.default_rng(3).standard_normal(400)
    y = multigrid.VCycle(ml)(r)
    assert np.linalg.norm(small @ y - r) <= 1e-10 * np.linalg.norm(r)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="one thread only")
def test_the_same_bits_on_one_thread_and_on_all(paper_system):
    A, b = paper_system
    ml = pyamg.ruge_stuben_solver(sparsified(A), max_coarse=500, coarse_solver="splu")
    r = np.random.default_rng(4).standard_normal(A.shape[0])
    runs = []
    before = numba.get_num_threads()
    try:
        for threads in (1, numba.config.NUMBA_NUM_THREADS):
            numba.set_num_threads(threads)
            runs.append((multigrid.residual(A, r, b), multigrid.VCycle(ml)(r), multigrid.VCycle(ml, block_rows=500)(r)))
    finally:
        numba.set_num_threads(before)
    for one, many in zip(*runs):
        assert np.array_equal(bits(one), bits(many))


def test_levels_smooth_in_blocks_from_two_blocks_of_rows():
    assert multigrid.block_bounds(2 * multigrid.BLOCK_ROWS - 1) is None  # pyamg's serial sweep
    assert multigrid.block_bounds(100, block_rows=30).tolist() == [0, 33, 66, 100]
    assert multigrid.BLOCK_ROWS >= 12000  # every validation case and the main job: pyamg's sweeps


def reference_hybrid_sweep(A, x, b, bounds, forward):
    """The hybrid sweep by its definition, row by row in Python: Gauss-Seidel within a block,
    the other blocks' values as the sweep found them."""
    x = x.copy()
    x_start = x.copy()
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        for i in range(lo, hi) if forward else range(hi - 1, lo - 1, -1):
            s, diag = 0.0, 0.0
            for q in range(A.indptr[i], A.indptr[i + 1]):
                j = A.indices[q]
                if j == i:
                    diag = A.data[q]
                else:
                    s += A.data[q] * (x[j] if lo <= j < hi else x_start[j])
            x[i] = (b[i] - s) / diag
    return x


def test_hybrid_sweep_is_gauss_seidel_within_blocks_and_their_start_values_across(paper_system):
    A, b = paper_system
    L = sparsified(A)[:600, :600].tocsr()
    rng = np.random.default_rng(5)
    x0, rhs = rng.standard_normal(600), b[:600]
    for bounds in (np.array([0, 600]), np.array([0, 150, 380, 600])):
        for forward in (True, False):
            x = x0.copy()
            multigrid._hybrid_gauss_seidel(L.indptr, L.indices, L.data, x, rhs, bounds, forward, np.empty(600))
            assert np.array_equal(bits(x), bits(reference_hybrid_sweep(L, x0, rhs, bounds, forward)))
    # one block is pyamg's sweep
    x, y = x0.copy(), x0.copy()
    multigrid._hybrid_gauss_seidel(L.indptr, L.indices, L.data, x, rhs, np.array([0, 600]), False, np.empty(600))
    pyamg.amg_core.gauss_seidel(L.indptr, L.indices, L.data, y, rhs, 599, -1, -1)
    assert np.array_equal(bits(x), bits(y))


def test_hybrid_smoothing_contracts_nearly_as_pyamgs(paper_system):
    """The V-cycle as a stationary iteration x <- x + M (b - A x) on the paper's system, its
    4,000-row finest level in 8 blocks and the next in 2 (blocks far smaller than BLOCK_ROWS, so
    more rows sit at a block's edge than in a real run): the residual falls per cycle by a factor
    within 20 % of that with pyamg's serial sweeps (measured 0.0412 against 0.0360), and a
    BiCGSTAB solve preconditioned by it meets 1e-8."""
    import scipy.sparse.linalg as spla

    A, b = paper_system
    ml = pyamg.ruge_stuben_solver(sparsified(A), max_coarse=500, coarse_solver="splu")
    factors = []
    for block_rows in (multigrid.BLOCK_ROWS, 500):
        vc = multigrid.VCycle(ml, block_rows=block_rows)
        assert [bd is None for bd in vc.blocks] == ([True, True] if block_rows == multigrid.BLOCK_ROWS else [False, False])
        x, res = np.zeros_like(b), []
        for _ in range(8):
            x = x + vc(b - A @ x)
            res.append(np.linalg.norm(b - A @ x) / np.linalg.norm(b))
        factors.append((res[-1] / res[2]) ** (1 / 5))
        x, info = spla.bicgstab(A, b, rtol=1e-8, atol=0.0, M=vc.aslinearoperator())
        assert info == 0 and np.linalg.norm(b - A @ x) <= 1e-8 * np.linalg.norm(b)
    assert factors[0] < 0.05
    assert factors[1] <= 1.2 * factors[0]


def test_a_hierarchy_smoothing_otherwise_is_refused(paper_system):
    A, _ = paper_system
    ml = pyamg.ruge_stuben_solver(sparsified(A), max_coarse=500, presmoother="jacobi")
    with pytest.raises(ValueError, match="symmetric Gauss-Seidel"):
        multigrid.VCycle(ml)


def test_sparsified_drops_the_tail_and_keeps_row_sums():
    """The AMG input: off-diagonal entries under 0.005 |a_ii| dropped, the rest kept, and each
    row's dropped sum on its diagonal, so row sums stay. On a random matrix stored unsorted and
    with repeated entries (the assembly stores its rows unsorted); against the dense definition,
    to 1e-14 of the largest entry."""
    from igcbsph.pressure.solvers import AMG_DROP
    import scipy.sparse as sp

    rng = np.random.default_rng(7)
    n, per_row = 60, 12
    rows = np.repeat(np.arange(n), per_row)
    cols = rng.integers(0, n, size=n * per_row)
    vals = rng.standard_normal(n * per_row) * 10.0 ** rng.uniform(-5, 0, size=n * per_row)
    rows, cols = np.concatenate([rows, np.arange(n)]), np.concatenate([cols, np.arange(n)])
    vals = np.concatenate([vals, np.full(n, 20.0)])
    order = rng.permutation(len(rows))
    order = order[np.argsort(rows[order], kind="stable")]  # by row, each row shuffled
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))])
    A = sp.csr_matrix((vals[order], cols[order], indptr), shape=(n, n))  # repeats kept
    assert not A.has_canonical_format
    dense = A.toarray()
    small = (np.abs(dense) < AMG_DROP * np.abs(np.diag(dense))[:, None]) & ~np.eye(n, dtype=bool)
    assert small.sum() > n  # the case drops something
    expected = np.where(small, 0.0, dense)
    expected[np.diag_indices(n)] += np.where(small, dense, 0.0).sum(axis=1)
    S = sparsified(A)
    assert np.abs(S.toarray() - expected).max() < 1e-14 * np.abs(dense).max()
    assert np.allclose(S.sum(axis=1), A.sum(axis=1), rtol=0, atol=1e-13)
    assert S.nnz == np.count_nonzero(expected)
