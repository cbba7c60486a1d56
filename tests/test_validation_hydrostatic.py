"""Still water in a mesh tank: hydrostatic pressure, wall force, no penetration.

Water 0.5 m wide and H = 0.3 m deep. The test runs l0 = 0.01 m (1,500 particles) instead of the
example's 5 mm, at dt = 1e-3 s (CFL 0.25 h / sqrt(2 g H) = 1.1e-3 s), to the same thresholds.
"""

import numpy as np
import pytest

from helpers import example_model, particles_inside_parts

RHO, G, H, W = 1000.0, 9.8, 0.3, 0.5


def run(n_ip, end=2.0):
    cfg, model = example_model(
        "hydrostatic_tank.toml", "fluid.spacing=0.01", "time.dt=0.001", f"time.end={end}",
        f"wall.0.integration_points={n_ip}",
    )
    dt, l0 = cfg.time.dt, cfg.fluid.spacing
    errors, near_errors, forces, speeds, inside = [], [], [], [], 0
    while model.time < end - 1e-9:
        model.advance(dt)
        P = model.particles
        inside = max(inside, particles_inside_parts(model))
        if model.time >= 1.0 - 1e-9:
            speeds.append(np.linalg.norm(P.u, axis=1).max())
        if model.time >= 1.5 - 1e-9 and model.step % 50 == 0:  # snapshots every 0.05 s
            err = np.abs(P.p - RHO * G * (H - P.x[:, 1])) / (RHO * G * H)
            x, y = P.x[:, 0], P.x[:, 1]
            near = (x < 3 * l0) | (x > W - 3 * l0) | (y < 3 * l0)
            errors.append(err.mean())
            near_errors.append(err[near].mean())
            forces.append(model.forces[0][1])
    return dict(error=np.mean(errors), near=np.mean(near_errors), force=np.array(forces),
                speed=max(speeds), inside=inside, weight=RHO * G * W * H)


@pytest.fixture(scope="module", params=[1, 4], ids=["1ip", "4ip"])
def still_water(request):
    return run(request.param)


@pytest.mark.slow
def test_pressure_is_hydrostatic(still_water, request):
    """Mean |p - rho g (H - y)| / (rho g H), 1.5-2 s: bounds 2 % overall and 5 % within 3 l0 of
    the walls. Measured: 1 point 0.042 % and 0.038 %, regression bounds 0.1 % and 0.1 % (margins
    2.4 and 2.6); 4 points 0.115 % and 0.103 %, regression bounds 0.3 % and 0.3 % (margins 2.6
    and 2.9)."""
    assert still_water["error"] <= 0.02
    assert still_water["near"] <= 0.05
    regression = {1: 1e-3, 4: 3e-3}[request.node.callspec.params["still_water"]]
    assert still_water["error"] <= regression, f"mean error {still_water['error']:.2e}: the regression bound"
    assert still_water["near"] <= regression, f"near-wall error {still_water['near']:.2e}: the regression bound"


@pytest.mark.slow
def test_walls_carry_the_weight(still_water, request):
    # the fluid pushes the walls down: fy of the walls is minus the weight of the water
    # bound 1 %; measured 1 point 1.7e-6, regression bound 5e-6 (margin 2.9); 4 points 1.15e-4,
    # regression bound 3e-4 (margin 2.6)
    rel = np.abs(-still_water["force"] / still_water["weight"] - 1.0)
    assert rel.max() <= 0.01
    regression = {1: 5e-6, 4: 3e-4}[request.node.callspec.params["still_water"]]
    assert rel.max() <= regression, f"wall force off the weight by {rel.max():.2e}: the regression bound"


@pytest.mark.slow
def test_water_comes_to_rest_and_stays_out_of_the_walls(still_water, request):
    # fastest particle after 1 s: bound 0.01 sqrt(g H); measured 1 point 3.8e-4 sqrt(g H),
    # regression bound 1e-3 (margin 2.6); 4 points 5.3e-3 (within 2 of the bound, none needed)
    assert still_water["speed"] < 0.01 * np.sqrt(G * H)
    if request.node.callspec.params["still_water"] == 1:
        assert still_water["speed"] < 1e-3 * np.sqrt(G * H), "the regression bound"
    assert still_water["inside"] == 0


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
