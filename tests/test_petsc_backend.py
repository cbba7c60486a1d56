"""poisson.backend = 'petsc' against the default on the same Poisson matrices: the same pressure to
the solve's tolerance. Skipped where petsc4py does not import (README: the PETSc backend)."""

from dataclasses import replace

import numpy as np
import pytest

from helpers import captured_system, example_model
from igcbsph.errors import CaseError
from igcbsph.pressure import petsc
from igcbsph.pressure.solvers import Solver, SolverSettings

needs_petsc = pytest.mark.skipif(not petsc.available(), reason="petsc4py does not import (README: the PETSc backend)")


@pytest.fixture(scope="module")
def tank_system():
    # walls make (4) unsymmetric; 1,500 unknowns
    return captured_system("hydrostatic_tank.toml", "fluid.spacing=0.01", "time.dt=0.001")


@needs_petsc
@pytest.mark.parametrize("solver, preconditioner", [("bicgstab", "amg"), ("gmres", "amg"), ("bicgstab", "sa-amg"),
                                                    ("bicgstab", "ilu"), ("direct", "amg")])
def test_petsc_solves_the_same_system_to_the_tolerance(tank_system, solver, preconditioner):
    """Both backends' pressures meet |b - A p| <= tolerance |b|, so they differ by a p whose
    residual is at most twice the tolerance: checked so, and as a relative difference in p
    (measured at most 1.8e-11 over the five pairs; regression bound 1e-9)."""
    A, b = tank_system
    tol = 1e-10
    default = SolverSettings(solver=solver, preconditioner=preconditioner, tolerance=tol)
    p_scipy, rep_scipy = Solver(A, default).solve(b)
    p_petsc, rep_petsc = Solver(A, replace(default, backend="petsc")).solve(b)
    assert rep_scipy.converged and rep_petsc.converged
    norm_b = np.linalg.norm(b)
    for p in (p_scipy, p_petsc):
        assert np.linalg.norm(b - A @ p) <= max(tol, 1e-12) * norm_b * (1.0 + 1e-6)
    assert np.linalg.norm(A @ (p_petsc - p_scipy)) <= 2.0 * max(tol, 1e-12) * norm_b
    assert np.linalg.norm(p_petsc - p_scipy) <= 1e-9 * np.linalg.norm(p_scipy)


@needs_petsc
def test_boomeramg_is_an_approximate_inverse_and_is_kept_across_matrices(tank_system):
    """One application of the kept BoomerAMG cuts the residual of A x = b severalfold, and a solve
    with a changed matrix reuses it and still meets the tolerance."""
    A, b = tank_system
    settings = SolverSettings(backend="petsc", tolerance=1e-8)
    solver = Solver(A, settings)
    x = solver.apply(b)
    assert np.linalg.norm(b - A @ x) < 0.3 * np.linalg.norm(b)
    changed = (A * 1.01).tocsr()  # a next step's matrix, the kept set-up's no longer
    p, report = Solver(changed, settings, solver.precond).solve(b)
    assert report.converged and np.linalg.norm(b - changed @ p) <= 1e-8 * np.linalg.norm(b) * (1 + 1e-6)


@needs_petsc
def test_a_run_on_petsc_follows_the_default_with_a_floating_body():
    """The paper's case, coarse, 30 steps: the coupling's solves go through the backend's
    preconditioner; the cylinder and the pressures follow the default run to the solves'
    tolerance (1e-8 relative) and its growth over the steps (measured: the cylinder 2.1e-13 m
    apart, the pressures 1.1e-10 relative; regression bounds 1e-11 m and 1e-8)."""
    runs = {}
    for backend in ("scipy", "petsc"):
        cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.02", "time.dt=1e-3",
                                   "fluid.relaxation_steps=5", f"poisson.backend={backend}")
        for _ in range(30):
            model.advance(cfg.time.dt)
        runs[backend] = (model.bodies[0].x.copy(), model.particles.p.copy())
    (xa, pa), (xb, pb) = runs["scipy"], runs["petsc"]
    assert np.abs(xa - xb).max() < 1e-11
    assert np.linalg.norm(pa - pb) <= 1e-8 * np.linalg.norm(pa)


@pytest.mark.skipif(petsc.available(), reason="petsc4py imports here")
def test_the_petsc_backend_without_petsc4py_is_a_case_error():
    with pytest.raises(CaseError, match="poisson.backend = 'petsc': petsc4py does not import"):
        example_model("hydrostatic_tank.toml", "poisson.backend=petsc")
