"""A fixed cylinder (disk mesh) fully submerged in still water: Archimedes' force.

The test runs l0 = 0.01 m (the example: 5 mm) and averages the force over 1 <= t <= 1.5 s,
after the start-up wave has died down.
"""

import numpy as np
import pytest

from helpers import example_model, particles_inside_parts

RHO, G, R = 1000.0, 9.8, 0.05


@pytest.mark.slow
def test_buoyancy_of_a_fixed_submerged_cylinder():
    cfg, model = example_model("submerged_cylinder.toml", "fluid.spacing=0.01", "time.dt=0.001", "time.end=1.5")
    forces, inside = [], 0
    while model.time < cfg.time.end - 1e-9:
        model.advance(cfg.time.dt)
        if model.time >= 1.0 - 1e-9:
            forces.append(model.forces[1])
        if model.step % 100 == 0:
            inside = max(inside, particles_inside_parts(model))
    fx, fy, _ = np.mean(forces, axis=0)
    archimedes = RHO * G * np.pi * R**2
    # upward: the force of the fluid on the cylinder; measured -0.91 % (within 3 of the bound)
    assert abs(fy / archimedes - 1.0) <= 0.02
    # zero by the case's mirror symmetry: measured 1.1e-11 of Archimedes' force, round-off
    assert abs(fx) <= 0.01 * archimedes
    assert inside == 0
