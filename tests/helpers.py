"""Shared helpers of the validation tests: load an example, step it, measure."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from igcbsph import config
from igcbsph.setup.build import build_model
from igcbsph.verify.audit import audited_step, momentum  # noqa: F401  (the tests' shared audit)
from igcbsph.verify.cases import particles_inside as particles_inside_parts  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "src" / "igcbsph" / "examples"


def igcbsph(*args, cwd, timeout=300):
    """The command line as a user runs it: a subprocess (one numba thread), its exit code and output."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), NUMBA_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "igcbsph.cli", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def example_model(name, *overrides):
    cfg = config.load(EXAMPLES / name, list(overrides))
    return cfg, build_model(cfg)


def half_plane_lattice(l0=0.01, r_e=0.0365):
    """A square lattice over a wall at y = 0 (21 columns, 8 rows) with the quintic kernel's
    constants: (lattice, kernel, h, box)."""
    from igcbsph.fluid.kernels import KERNEL_IDS, smoothing_length
    from igcbsph.fluid.neighbours import Box

    kernel = KERNEL_IDS["quintic"]
    box = Box(np.array([-1.0, -1.0]), np.array([2.0, 2.0]), np.zeros(2, dtype=np.bool_))
    ix, iy = np.meshgrid(np.arange(-10, 11), np.arange(0, 8))
    lattice = np.column_stack([(ix.ravel() + 0.5) * l0, (iy.ravel() + 0.5) * l0])
    return lattice, kernel, smoothing_length(kernel, r_e), box


def captured_system(name, *overrides, steps=3):
    """(A, b) of the Poisson system (4) that a run of the example assembled in its last step."""
    from igcbsph import model as model_module

    seen = []
    assemble = model_module.assembly.assemble

    def keep(*args, **kwargs):
        seen.append(assemble(*args, **kwargs))
        return seen[-1]

    cfg, model = example_model(name, *overrides)
    model_module.assembly.assemble = keep
    try:
        for _ in range(steps):
            model.advance(cfg.time.dt)
    finally:
        model_module.assembly.assemble = assemble
    system = seen[-1]
    return system.A, system.b[system.unknown]
