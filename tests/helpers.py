"""Shared helpers of the validation tests: load an example, step it, measure."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from igcbsph import config
from igcbsph.setup.build import build_model
from igcbsph.walls.surface import inside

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


def particles_inside_parts(model):
    """Number of fluid particles inside any wall or body cell now."""
    B = model.boundary
    return sum(int(inside(model.particles.x, B.part_segments(p)).sum()) for p in B.parts)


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


def momentum(model):
    """Linear momentum of the fluid and the bodies the fluid moves."""
    P = model.particles
    total = (P.m[:, None] * P.u).sum(axis=0)
    for b in model.dynamic_bodies:
        total = total + b.mass * b.v
    return total


def audited_step(cfg, model, advance=None):
    """Advance one step of dt (by advance(), default model.advance(dt)); return (change, expected,
    scale) of the fluid + dynamic-body momentum.

    expected = dt (weight of the fluid and of the dynamic bodies - the fluid's and the contacts'
    force on every part that is not a dynamic body (fixed and sliding walls, prescribed bodies) +
    the fluid's internal force). A dynamic body's degree of freedom held now (before its release, or not free in the
    case) is a support: its weight and the fluid's force on it leave that component out of the
    body's momentum, so that component of the force counts as a wall's (and of its weight not at
    all). scale: the sum of the magnitudes the balance is made of, dt (|weight| + |each part's
    force| + |internal force|) + sum m |du| over the particles and dynamic bodies (the pair forces
    cancel to the round-off of this last sum, the only scale of a periodic case without walls)."""
    P = model.particles
    dt = cfg.time.dt
    g = np.array(cfg.physics.gravity, dtype=float)
    n, u0 = P.n, P.u.copy()
    v0 = [b.v.copy() for b in model.dynamic_bodies]
    before = momentum(model)
    if advance is None:
        model.advance(dt)
    else:
        advance()
    assert P.n == n, "particles were added or removed"
    fluid_weight = P.m.sum() * g
    force = fluid_weight + model.internal_force
    magnitudes = np.abs(fluid_weight).sum() + np.abs(model.internal_force).sum()
    dynamic = {b.part for b in model.dynamic_bodies}
    loads = model.with_contact(model.forces)  # the fluid's and the contacts' force on each part
    for part, f in enumerate(loads):
        magnitudes += np.abs(f[:2]).sum()
        if part not in dynamic:
            force = force - np.array(f[:2])
    for b in model.dynamic_bodies:
        free = b.active[:2]
        force = force + np.where(free, b.mass * g, -np.array(loads[b.part][:2]))
        magnitudes += np.abs(b.mass * g).sum()
    kicks = (P.m * np.linalg.norm(P.u - u0, axis=1)).sum()
    kicks += sum(b.mass * np.linalg.norm(b.v - v) for b, v in zip(model.dynamic_bodies, v0))
    return momentum(model) - before, dt * force, dt * magnitudes + kicks
