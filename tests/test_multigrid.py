"""pressure.multigrid against what it replaces: the products against scipy's and the V-cycle
against pyamg's own preconditioner, bit for bit on a Poisson matrix (4) of a run, and the same
bits whatever the number of threads."""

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
            runs.append((multigrid.residual(A, r, b), multigrid.VCycle(ml)(r)))
    finally:
        numba.set_num_threads(before)
    for one, many in zip(*runs):
        assert np.array_equal(bits(one), bits(many))


def test_a_hierarchy_smoothing_otherwise_is_refused(paper_system):
    A, _ = paper_system
    ml = pyamg.ruge_stuben_solver(sparsified(A), max_coarse=500, presmoother="jacobi")
    with pytest.raises(ValueError, match="symmetric Gauss-Seidel"):
        multigrid.VCycle(ml)
