"""The projection's wall condition reads u* at the wall (the standing wave that shows why is the
verification case standing_wave).

The projection form of (26) takes dp/dn = rho/dt (u*_s - v).n. Taken at the ghost instead of
the wall, u*.n is off by about d/2 d(u.n)/dn, which divided by dt is a spurious wall pressure
gradient wherever the normal velocity varies near the wall: in a standing wave next to the
side walls. Measured (l0 = 0.02, r_e = 3.65 l0, nu = 1e-6), that version trebles the wave's
kinetic energy in 0.6 s; the condition at the wall keeps it.
"""

import numpy as np
import pytest

from helpers import example_model, half_plane_lattice


def test_projection_takes_the_normal_velocity_at_the_wall_not_at_the_ghost():
    # u = c (x, -y) has no divergence, is zero across the left wall and the floor, and its
    # normal part grows linearly off them: the ghosts, l0/2 to 7 l0/2 inside, see c d/2
    cfg, model = example_model(
        "hydrostatic_tank.toml", "fluid.spacing=0.01", "igcb.neumann=projection", "igcb.projection_velocity=wall"
    )
    P, B, c = model.particles, model.boundary, model.c
    rate = 0.1
    u = rate * np.column_stack([P.x[:, 0], -P.x[:, 1]])
    s = B.s
    exact = np.sum(rate * np.column_stack([s[:, 0], -s[:, 1]]) * B.n, axis=1)
    at_wall = np.sum(model.projection_velocity(u) * B.n, axis=1)
    at_ghost = np.sum((model.ghosts.G @ u) * B.n, axis=1)
    # wall points of the left wall and the floor whose fit sees a full half-plane of water
    away, depth = c.r_e + 1.5 * c.l0, 0.3
    flat = ((np.abs(s[:, 0]) < 1e-12) & (s[:, 1] > away) & (s[:, 1] < depth - away)) | (
        (np.abs(s[:, 1]) < 1e-12) & (s[:, 0] > away) & (s[:, 0] < 0.5 - away)
    )
    assert flat.sum() > 100
    assert np.abs(at_wall[flat] - exact[flat]).max() < 1e-9 * rate  # exact: measured 9e-18 rate, round-off
    # the ghost's value is off by c times its distance from the wall
    off = np.abs(at_ghost[flat] - exact[flat])
    assert np.allclose(off, rate * 0.5 * B.d[flat], rtol=0.02)


def test_the_wall_fit_does_not_extrapolate_a_film():
    """The wall's fit is centred WALL_FIT_CENTRE l0 off the wall and evaluated at it. From a
    lattice filling the half-plane its weights' magnitudes sum to 1.57 (3.65 l0); from one row of
    particles, slightly disordered (a film on a body's top), the fit across the row is ill-posed
    and the sum is 16.8, so the row's noise in u* would reach the wall that many times over and,
    divided by dt, throw the film off. Such a row takes the Shepard value at the centre; one in
    between is a blend of the two."""
    from igcbsph.walls.ghosts import MLS, interpolation
    from igcbsph.walls.conditions import FIT_GAIN, WALL_FIT_CENTRE
    from igcbsph.fluid.neighbours import find_pairs

    l0, r_e = 0.01, 0.0365
    lattice, kernel, h, box = half_plane_lattice(l0, r_e)  # wall at y = 0
    row = lattice[lattice[:, 1] < l0] + np.random.default_rng(5).normal(0.0, 0.05 * l0, (21, 2))
    centre = np.array([[0.005, WALL_FIT_CENTRE * l0]])
    at = np.array([[0.0, -WALL_FIT_CENTRE * l0]])
    full = np.ones(1)  # the walls' part completes the kernel sum in both

    def rows(x, gain):
        q = find_pairs(centre, x, r_e, h, kernel, box)
        vol = np.full(len(x), l0 * l0)
        G, _ = interpolation(q, len(x), vol, full, MLS, 0.95, at=at, gain=gain)
        return G.toarray()[0]

    mls, guarded = rows(lattice, (np.inf, np.inf)), rows(lattice, FIT_GAIN)
    assert abs(np.abs(mls).sum() - 1.57) < 0.01 and np.array_equal(mls, guarded)
    mls, guarded = rows(row, (np.inf, np.inf)), rows(row, FIT_GAIN)
    assert abs(np.abs(mls).sum() - 16.8) < 0.1
    assert np.isclose(guarded.sum(), 1.0) and (guarded >= 0.0).all()  # the Shepard row
    # in between: the row whose MLS gain sits halfway is half MLS, half Shepard
    lo, hi = FIT_GAIN
    half = rows(row, (lo, 2.0 * np.abs(mls).sum() - lo))
    assert np.allclose(half, 0.5 * mls + 0.5 * guarded)


@pytest.mark.slow(seconds=117)
def test_wall_projection_lets_a_cylinder_rise_out_of_the_water():
    """The paper's case at water's viscosity (l0 = 0.01, nu = 1e-6) with the wave's method. As
    the cylinder rises out of the water (0.75-0.85 s) a film of two particles is left on its top;
    with the projection applied at the dry points by it, they reached -1e5 to -3e5 Pa, a force of
    381 N (6 times the body's weight) threw it up to a draft of 0.06 R (centre at 0.547 m) and
    the run failed at 1.0 s. Points whose fit centre holds less than 0.15 of a kernel of water
    take (25) instead. Bounds: the run reaches 1.3 s and the draft stays above 0.6 R (measured
    0.93 R at the highest; equilibrium 1.49 R); the net force on the body in any one step after
    0.5 s stays under 10 of its weights (measured 1.58, within 7 of the bound; 5.8 on
    alpha = 0.005 with the extrapolated wall pressure, 382 on alpha = 0.02 with it, 49.9 when the
    wall fit extrapolates the film on the body's top unguarded; with the air's pressure at the
    points in the air alone it blows up at 0.8 s)."""
    cfg, model = example_model(
        "cylinder_drop.toml", "fluid.spacing=0.01", "fluid.viscosity=1e-6", "kernel.radius=3.65",
        "igcb.neumann=projection", "igcb.projection_velocity=wall",
    )
    body = model.dynamic_bodies[0]
    R, surface = 0.05, 0.5
    mass = body.density * np.pi * R**2
    highest, kick = -np.inf, 0.0
    while model.time < 1.3 - 1e-9:
        v = body.v.copy()
        model.advance(cfg.time.dt)
        if model.time > 0.5:  # it enters the water from a draft of 0 and is deepest near 0.4 s
            highest = max(highest, float(body.x[1]))
            kick = max(kick, mass * float(np.linalg.norm(body.v - v)) / cfg.time.dt)
    lowest_draft = (surface - (highest - R)) / R
    assert lowest_draft > 0.6, f"thrown up to a draft of {lowest_draft:.2f} R"
    weights = kick / (mass * 9.8)
    assert weights < 10.0, f"a step's net force reached {weights:.1f} weights"
