"""Still water in a mesh tank: hydrostatic pressure, wall force, no penetration.

Water 0.5 m wide and H = 0.3 m deep. The test runs l0 = 0.01 m (1,500 particles) instead of the
example's 5 mm, at dt = 1e-3 s (CFL 0.25 h / sqrt(2 g H) = 1.1e-3 s), to the same thresholds.
"""

import numpy as np
import pytest

from helpers import example_model

RHO, G, H, W = 1000.0, 9.8, 0.3, 0.5


def first_step_slope(*overrides):
    """From a lattice at rest (alpha = 0) the first pressure has the hydrostatic slope."""
    cfg, model = example_model("hydrostatic_tank.toml", "fluid.spacing=0.01", "time.dt=0.001",
                               "isph.alpha=0", *overrides)
    x0 = model.particles.x.copy()
    model.advance(cfg.time.dt)
    P = model.particles
    interior = (x0[:, 0] > 0.1) & (x0[:, 0] < 0.4) & (x0[:, 1] < 0.25)
    return np.polyfit(x0[interior, 1], P.p[interior], 1)[0] / (-RHO * G)


@pytest.mark.parametrize("n_ip", [1, 4])
def test_first_step_has_the_hydrostatic_slope(n_ip):
    """Bound 2 %. Measured: 1 point 1.00005, regression bound 1.5e-4 (margin 3); 4 points
    1.0077 (within 3 of the bound, none needed)."""
    slope = first_step_slope(f"wall.0.integration_points={n_ip}")
    assert slope == pytest.approx(1.0, abs=0.02)
    if n_ip == 1:
        assert slope == pytest.approx(1.0, abs=1.5e-4), f"slope {slope:.6f}: the regression bound"


def test_mirrored_divergence_velocity_doubles_the_first_slope():
    """Confirmed: the paper's mirrored u* in (22) counts the wall twice."""
    assert first_step_slope("igcb.divergence_velocity=mirror") > 1.5


def test_shepard_ghosts_under_read_the_slope():
    """Confirmed: one-sided Shepard ghosts next to the wall give about 0.76 of the slope
    (measured 0.762)."""
    assert first_step_slope("igcb.ghost=shepard") < 0.9


def largest_pressure_errors(steps, *overrides):
    """Largest |p - rho g (H - y)| / (rho g H) over the particles, step by step, from rest."""
    cfg, model = example_model("hydrostatic_tank.toml", "fluid.spacing=0.01", "time.dt=0.001", *overrides)
    worst = []
    for _ in range(steps):
        model.advance(cfg.time.dt)
        P = model.particles
        worst.append(float(np.abs(P.p - RHO * G * (H - P.x[:, 1])).max() / (RHO * G * H)))
    return np.array(worst)


@pytest.mark.parametrize("overrides", [("wall.0.integration_points=1",), ("wall.0.integration_points=4",)],
                         ids=["1ip", "4ip"])
def test_no_odd_even_pressure_oscillation_at_the_corners(overrides):
    """With 2x2 Gauss points the wall part of (18) gives the particles next to a wall 1.6 % too
    much density (2.3 % in a corner: a half lattice sum plus the exact wall integral is not the
    full lattice sum, which the one-point rule reproduces). Under the paper's (25) the corners
    then start an odd-even pressure oscillation (the example at l0 = 0.005 blew up at step 339),
    so the default is the projection form. From step 21 to 60 the worst particle must stay within
    10 % of rho g H (measured on the defaults: 1 point 0.48 %, regression bound 1.2 % (margin
    2.5); 4 points 7.3 %, within the bound; at r_e = 3.3 l0 with igcb.neumann = "auto", (25) at
    one point: 1 point 0.44 %, 4 points 4.8 %; 4 points under (25), igcb.neumann = "paper":
    244 %)."""
    worst = largest_pressure_errors(60, *overrides)
    assert worst[20:].max() < 0.10, f"largest error {worst[20:].max():.3f} of rho g H (steps 21-60)"
    if overrides == ("wall.0.integration_points=1",):
        assert worst[20:].max() < 0.012, f"largest error {worst[20:].max():.4f} of rho g H: the regression bound"
