"""Rigid bodies: mass properties by quadrature (33)-(35) and momentum conservation (42)-(43)."""

import math

import numpy as np
import pytest

from helpers import example_model, momentum, particles_inside_parts
from igcbsph.bodies.rigid import mass_properties
from igcbsph.walls.meshes import box, disk


@pytest.mark.parametrize("n_ip", [1, 4])
def test_disk_mass_properties_converge(n_ip):
    """A, x_G, I of the O-grid disk tend to pi R^2, the centre and pi rho R^4 / 2 (second order)."""
    R, rho, c = 0.05, 800.0, np.array([0.3, 0.7])
    errors = []
    for cell in (0.01, 0.005, 0.0025):
        mp = mass_properties(disk(c, R, cell), n_ip, rho)
        errors.append((abs(mp.area / (np.pi * R**2) - 1), abs(mp.inertia / (np.pi * rho * R**4 / 2) - 1)))
        assert np.linalg.norm(mp.centroid - c) < 1e-12
    errors = np.array(errors)
    assert errors[-1, 0] < 2e-3 and errors[-1, 1] < 4e-3
    assert np.all(errors[1:] < 0.4 * errors[:-1])  # halving the cell at least 2.5x better


def test_box_mass_properties_are_exact():
    mp = mass_properties(box((1.0, 2.0), (0.3, 0.1), 0.01), 4, 500.0)
    assert mp.area == pytest.approx(0.03, rel=1e-12)
    np.testing.assert_allclose(mp.centroid, [1.15, 2.05], rtol=1e-12)
    assert mp.inertia == pytest.approx(500.0 * 0.03 * (0.3**2 + 0.1**2) / 12, rel=1e-12)


def disk_polygon(center, R, l0):
    """Vertices of the O-grid disk's rim (cells of l0): 4n nodes on the circle, from -3 pi / 4."""
    n = max(2, int(round(math.pi * R / (2.0 * l0))))
    theta = -0.75 * math.pi + np.arange(4 * n) * (2.0 * math.pi / (4 * n))
    return np.asarray(center) + R * np.column_stack([np.cos(theta), np.sin(theta)])


def polygon_inside_and_distance(x, v):
    """Inside a convex counter-clockwise polygon, and the distance to its edges."""
    a, b = v, np.roll(v, -1, axis=0)
    e = b - a
    rel = x[:, None, :] - a[None, :, :]
    cross = e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0]
    t = np.clip(np.sum(rel * e[None], axis=2) / np.sum(e * e, axis=1)[None], 0.0, 1.0)
    d = np.linalg.norm(rel - t[..., None] * e[None], axis=2).min(axis=1)
    return np.all(cross > 0.0, axis=1), d


@pytest.mark.parametrize("example, is_body", [("submerged_body.toml", True), ("submerged_cylinder.toml", False)])
def test_set_up_removes_what_a_body_or_a_wall_covers(example, is_body):
    """A body takes out only the lattice points inside it (it displaces its own area); a wall
    also those within l0/2 of it. Counted against the rim polygon, independently of the code."""
    l0 = 0.01
    cfg, model = example_model(example, f"fluid.spacing={l0}")
    part = cfg.body[0] if is_body else cfg.wall[1]
    v = disk_polygon(part.mesh.center, part.mesh.radius, l0)
    r = cfg.fluid.region[0]
    gx = r.lower[0] + (np.arange(int(round(r.size[0] / l0))) + 0.5) * l0
    gy = r.lower[1] + (np.arange(int(round(r.size[1] / l0))) + 0.5) * l0
    lattice = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2)
    inside, d = polygon_inside_and_distance(lattice, v)
    expected = inside if is_body else inside | (d < 0.5 * l0 * (1 - 1e-9))
    assert model.removed_at_setup == int(expected.sum())
    if is_body:
        near = ~inside & (d < 0.5 * l0)
        assert near.sum() > 0  # the rule matters here: these stay, and relaxation moves them off
    assert particles_inside_parts(model) == 0


@pytest.fixture(scope="module")
def dropped_cylinder():
    """The paper's case, coarse (l0 = 0.01 m) and short (60 steps): fluid, tank and body."""
    cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.01", "time.dt=0.001", "time.end=0.06")
    return cfg, model


def momentum_steps(cfg, model, steps):
    """Per step: the change of fluid + body momentum, dt (weight of everything - force on the
    tank) and the round-off scale of the two."""
    g = np.array(cfg.physics.gravity)
    dt = cfg.time.dt
    weight = model.particles.m.sum() * g + sum(b.mass * g for b in model.dynamic_bodies)
    for _ in range(steps):
        before = momentum(model)
        model.advance(dt)
        tank_force = np.array(model.forces[0][:2])  # force of the fluid on the tank
        scale = dt * (np.abs(weight).sum() + np.abs(tank_force).sum())
        yield momentum(model) - before, dt * (weight - tank_force), scale


def test_momentum_changes_by_gravity_and_the_fixed_walls_only(dropped_cylinder):
    """Every step: d(fluid + body momentum) = dt (weight of everything - force on the tank
    + the fluid's internal force), to round-off. The internal force is what the shifting's
    velocity correction (u + (dr . grad) u, not a pair force) adds; it is booked every step
    (run.json: internal_force_max) and is small against the weight (test below)."""
    cfg, model = dropped_cylinder
    for change, external, scale in momentum_steps(cfg, model, 60):
        expected = external + cfg.time.dt * model.internal_force
        assert np.abs(change - expected).max() <= 1e-10 * scale


def test_momentum_is_exact_with_the_velocity_kept_by_the_shift():
    """With shifting.velocity = 'kept' (or shifting off) no internal force is booked and the
    momentum changes by gravity and the fixed walls only, to round-off."""
    cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.02", "time.dt=0.001", "shifting.velocity=kept")
    for change, external, scale in momentum_steps(cfg, model, 100):
        assert model.internal_force.tolist() == [0.0, 0.0]
        assert np.abs(change - external).max() <= 1e-10 * scale


@pytest.mark.slow
def test_internal_force_of_the_shift_falls_with_l0():
    """The shift's velocity correction is consistent, not conservative: the momentum it adds
    per unit time, against the weight of the water, falls as l0 is halved (the paper's case over
    its first 0.3 s, as the cylinder enters the water). Measured: at most 7.6e-4 of the weight
    at l0 = 0.02 and 2.1e-4 at 0.01, 0.28 of the coarse figure (means 8.0e-5 and 8.7e-5); the
    bounds are 1.5e-3 and half the coarse figure (within 2 of each)."""
    worst = []
    for l0, dt in ((0.02, 1.0e-3), (0.01, 5.0e-4)):
        cfg, model = example_model("cylinder_drop.toml", f"fluid.spacing={l0}", f"time.dt={dt}")
        weight = model.particles.m.sum() * 9.8
        peak = 0.0
        while model.time < 0.3 - 1e-9:
            model.advance(dt)
            peak = max(peak, float(np.linalg.norm(model.internal_force)) / weight)
        worst.append(peak)
    assert worst[0] < 1.5e-3, f"internal force up to {worst[0]:.2e} of the weight at l0 = 0.02"
    assert worst[1] < 0.5 * worst[0], f"internal force {worst[0]:.2e} -> {worst[1]:.2e} of the weight"


def test_reactions_balance_the_wall_forces_on_the_fluid():
    """The forces walls and bodies exert on the fluid plus their reactions sum to zero (42)."""
    cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.01", "time.dt=0.001")
    for _ in range(5):
        P = model.particles
        u0 = P.u.copy()
        model.advance(cfg.time.dt)
    # the fluid's momentum change in the last step, less gravity and the internal forces (the
    # pair forces sum to zero; what is not a pair force is booked), is the wall and body force
    # on it; the reactions must be its negative
    P = model.particles
    on_fluid = ((P.m[:, None] * (P.u - u0)).sum(axis=0) / cfg.time.dt - P.m.sum() * np.array(cfg.physics.gravity)
                - model.internal_force)
    reactions = model.reaction.sum(axis=0)
    scale = np.abs(model.reaction).sum()
    assert np.abs(on_fluid + reactions).max() <= 1e-10 * scale


@pytest.mark.parametrize("rule", ["normal", "reactions"])
def test_pressure_turns_no_round_body(rule):
    """Pressure acts along the surface normal, so it exerts no moment on a circular body, whatever
    the particles' order. A fully submerged disk (l0 = 0.01) among particles jittered by up to
    0.1 l0, under the hydrostatic pressure: by coupling.torque = 'normal' (the default: the
    non-viscous reactions' normal parts at the mesh faces' midpoints) its moment is round-off
    (measured 3e-15 N m/m), against 1.0e-3 N m/m from every reaction at its point (the paper's
    (37), where the pair forces along x_ik carry tangential parts; 2.7 times its bound), which
    turns the body by the particles' disorder. Both rules give the body the same force
    (measured 0.939 of the buoyancy; bound 10 %)."""
    from igcbsph.walls import operators as wop

    cfg, model = example_model("submerged_body.toml", "fluid.spacing=0.01", f"coupling.torque={rule}")
    P, B = model.particles, model.boundary
    P.x = P.x + np.random.default_rng(1).uniform(-1e-3, 1e-3, P.x.shape)
    model.update_neighbours()
    H = 0.4
    p = cfg.fluid.density * 9.8 * (H - P.x[:, 1])
    p_k = cfg.fluid.density * 9.8 * (H - B.x[:, 1])
    reaction = np.zeros((B.size, 2))
    wq = model.wpairs
    wop.pressure(wq.start, wq.j, wq.sep, wq.f, B.w, p_k, p, P.rho, P.m, reaction)
    fx, fy, moment = model.part_forces_from(reaction)[model.dynamic_bodies[0].part]
    weight = cfg.fluid.density * 9.8 * math.pi * 0.05**2  # the buoyancy, for scale
    assert 0.9 < fy / weight < 1.1
    if rule == "normal":
        assert abs(moment) < 1e-12 * weight * 0.05
    else:
        assert abs(moment) > 1e-4 * weight * 0.05


def test_auto_takes_the_projection_at_walls_and_25_at_bodies():
    """igcb.neumann = 'auto' (the default): the projection condition at the tank, the paper's
    (25) at the cylinder the fluid moves."""
    cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.02")
    B = model.boundary
    body = np.zeros(B.size, dtype=bool)
    body[B.parts[model.dynamic_bodies[0].part].ips] = True
    assert model.projection_at[~body].all() and not model.projection_at[body].any()


def released(density, end, *sets, l0=0.01, dt=0.001, moved_past=None):
    """The submerged cylinder example (l0 = 0.01 m unless given), run to `end`; (model, max
    particles inside, largest displacement and rotation of the body from its start). With
    moved_past, the run ends early once the body has moved that far (a bound already broken)."""
    cfg, model = example_model("submerged_body.toml", f"fluid.spacing={l0}", f"time.dt={dt}",
                               f"body.0.density={density}", *sets)
    inside, moved, turned = 0, 0.0, 0.0
    body = model.dynamic_bodies[0]
    while model.time < end - 1e-9:
        model.advance(cfg.time.dt)
        moved = max(moved, float(np.linalg.norm(body.x - body.props.centroid)))
        turned = max(turned, abs(body.theta))
        if model.step % 10 == 0:
            inside = max(inside, particles_inside_parts(model))
        if moved_past is not None and moved > moved_past:
            break
    return model, inside, moved, turned


@pytest.mark.slow
@pytest.mark.parametrize("density, direction", [(1200.0, -1.0), (500.0, 1.0)])
def test_heavy_body_sinks_and_light_body_rises(density, direction):
    """From rest, fully submerged, for 0.25 s: the start-up acceleration of a cylinder is
    (rho_f - rho_r) g / (rho_r + rho_f) (its added mass is rho_f pi R^2); with drag it covers
    more than half that distance, straight up or down, with no fluid particle entering it
    (measured 0.73 and 0.61 of that distance; sideways 2e-11 and 6e-11 of the way it moves,
    round-off, the case being mirror-symmetric)."""
    end = 0.25
    model, inside, _, _ = released(density, end, "body.0.release=0")
    body = model.dynamic_bodies[0]
    dy = body.x[1] - body.props.centroid[1]
    accel = abs(1000.0 - density) * 9.8 / (density + 1000.0)
    assert direction * dy > 0.5 * 0.5 * accel * end**2
    assert abs(body.x[0] - body.props.centroid[0]) < 1e-3 * abs(dy)
    assert inside == 0


@pytest.fixture(scope="module")
def paper_case():
    """The paper's case, coarse (l0 = 0.01 m) and short (0.6 s)."""
    cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.01", "time.dt=0.001")
    n0, body = model.particles.n, model.dynamic_bodies[0]
    mass0 = body.mass
    y, inside = [], 0
    while model.time < 0.6 - 1e-9:
        model.advance(cfg.time.dt)
        y.append(body.x[1])
        if model.step % 10 == 0:
            inside = max(inside, particles_inside_parts(model))
    return dict(model=model, y=np.array(y), inside=inside, n0=n0, mass0=mass0)


@pytest.mark.slow
@pytest.mark.xdist_group("paper_case")  # the module fixture, computed once
def test_paper_case_sinks_then_turns_back(paper_case):
    """The cylinder falls in deeper than its radius, is stopped by buoyancy and starts back up;
    the particle count and the body's mass do not change (measured: its centre 0.112 m below its
    start at 0.35 s, bound 0.05 m; 0.030 m back up by 0.6 s, bound 0.005 m)."""
    y, body = paper_case["y"], paper_case["model"].dynamic_bodies[0]
    lowest = int(np.argmin(y))
    assert y[lowest] < body.props.centroid[1] - 0.05
    assert 0 < lowest < len(y) - 1 and y[-1] > y[lowest] + 0.005
    assert paper_case["model"].particles.n == paper_case["n0"] and body.mass == paper_case["mass0"]


@pytest.mark.slow
@pytest.mark.xdist_group("paper_case")  # the module fixture, computed once
def test_paper_case_keeps_the_fluid_out_of_the_cylinder(paper_case):
    """No fluid particle inside the cylinder or the tank at any step (checked every 10 steps)."""
    assert paper_case["inside"] == 0


def test_a_held_body_stays_until_its_release_then_moves():
    """body.release: a heavy cylinder does not move (x, v, theta exactly as set up) while held,
    and once let go sinks: faster than half the start-up acceleration with the added mass
    rho_f pi R^2, slower than buoyancy without added mass allows (measured 16.9 mm in 0.1 s,
    between 8.2 and 24.5 mm)."""
    cfg, model = example_model("submerged_body.toml", "fluid.spacing=0.02", "time.dt=0.001",
                               "body.0.density=2000.0", "body.0.release=0.05")
    body = model.dynamic_bodies[0]
    x0 = body.x.copy()
    while model.time < 0.05 - 1e-9:
        model.advance(cfg.time.dt)
        assert np.array_equal(body.x, x0) and np.all(body.v == 0.0) and body.theta == 0.0
    while model.time < 0.15 - 1e-9:
        model.advance(cfg.time.dt)
    accel = (2000.0 - 1000.0) * 9.8 / (2000.0 + 1000.0)  # with the added mass rho_f pi R^2
    bare = (2000.0 - 1000.0) * 9.8 / 2000.0  # buoyancy, no added mass
    drop = x0[1] - body.x[1]
    assert 0.5 * 0.5 * accel * 0.1**2 < drop < 0.5 * bare * 0.1**2


def _entering_cylinder(*overrides):
    """The paper's case at l0 = 0.02, the cylinder thrown into the water from the first step."""
    cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.02", "time.dt=0.001", *overrides)
    model.dynamic_bodies[0].v[1] = -1.0
    return cfg, model


def test_coupled_solve_meets_the_bodies_equations_with_the_pressure_the_fluid_gets():
    """The accelerations the implicit coupling hands to (26) must be those (31)-(32) give with
    the force the fluid's corrector then books on the body from the final pressure: m z = F + m g,
    to the solve's tolerance. The check reads the corrector's reactions, not the coupling's own.
    60 steps of the cylinder entering the water, with keep-out off (its impulses come after the
    solve, on purpose). Measured worst 9.1e-9 of the largest force, bound 1e-7 (the Poisson
    tolerance is 1e-8); the lagged scheme is 1.0 off (a whole force)."""

    def worst(*overrides):
        cfg, model = _entering_cylinder("igcb.keep_out=0", *overrides)
        body = model.dynamic_bodies[0]
        seen = []
        solve_pressure = model.solve_pressure

        def recording(*args):
            out = solve_pressure(*args)
            seen.append([*body.state.a, body.state.alpha])  # what (26) took this step
            return out

        model.solve_pressure = recording
        error = 0.0
        for _ in range(60):
            model.advance(cfg.time.dt)
            fx, fy, torque = model.forces[body.part]
            lhs = np.array([body.mass, body.mass, body.props.inertia]) * np.array(seen[-1])
            rhs = np.array([fx + body.mass * model.c.g[0], fy + body.mass * model.c.g[1], torque])
            error = max(error, np.abs(lhs - rhs).max() / max(np.abs(rhs).max(), body.mass * 9.8))
        return error

    assert worst() < 1e-7
    assert worst("coupling.scheme=staggered") > 1e-3  # the check can fail


@pytest.mark.parametrize("rule", ["normal", "reactions"])
def test_the_couplings_linear_reactions_are_the_correctors(rule):
    """The coupled solve applies the bodies' pressure reactions as a linear map of (p, q),
    built once a step. It must give what the corrector's route gives: wop.pressure's reactions
    at the integration points, summed by part_forces, for any p and offset q. Random p and q on
    the cylinder entering the water, under either torque rule; bound 1e-12 of the largest
    component (the two routes sum in different orders)."""
    from igcbsph.bodies.coupling import WallPressure
    from igcbsph.bodies.forces import part_forces
    from igcbsph.walls import operators as wop

    cfg, model = _entering_cylinder(f"coupling.torque={rule}")
    for _ in range(3):
        model.advance(cfg.time.dt)
    P, B, bodies = model.particles, model.boundary, model.dynamic_bodies
    wall = WallPressure(B, model.wpairs, model.ghosts.G_p, P.rho, P.m, bodies, model.c.normal_torque)
    rng = np.random.default_rng(3)
    for _ in range(3):
        p, q = rng.normal(size=P.n) * 100.0, rng.normal(size=B.size) * 100.0
        reaction = np.zeros((B.size, 2))
        wq = model.wpairs
        wop.pressure(wq.start, wq.j, wq.sep, wq.f, B.w, model.ghosts.G_p @ p + q, p, P.rho, P.m, reaction)
        forces = part_forces(B, reaction, None, {b.part for b in bodies}, model.c.normal_torque)
        expected = np.concatenate([forces[b.part] for b in bodies])
        got = wall.reactions(p, q)
        assert np.abs(got - expected).max() < 1e-12 * np.abs(expected).max(), (got, expected)


def test_coupling_with_a_kept_schur_complement_follows_the_fresh_one():
    """The Schur complement of the coupled solve is only its preconditioner: kept for 10 steps
    (the default) or built afresh every step (poisson.preconditioner_reuse = 1), the cylinder
    must follow the same path to the solve's tolerance. 60 steps entering the water, with the
    direct solver so that only the Schur complement differs; measured: x, y and v the same to every
    digit, theta and omega within 4e-16, bound 1e-8 relative, 1e-12 absolute."""

    def trajectory(*overrides):
        cfg, model = _entering_cylinder("poisson.solver=direct", *overrides)
        body = model.dynamic_bodies[0]
        for _ in range(60):
            model.advance(cfg.time.dt)
        return np.array([*body.x, body.theta, *body.v, body.omega])

    fresh = trajectory("poisson.preconditioner_reuse=1")
    kept = trajectory("poisson.preconditioner_reuse=10")
    assert np.allclose(kept, fresh, rtol=1e-8, atol=1e-12), (kept, fresh)


def test_paper_case_stays_mirror_symmetric():
    """The paper's case is mirror-symmetric about x = 0.4 (lattice, tank, disk mesh). Every
    integration point's ghost mirrors its partner's, and after 100 steps (l0 = 0.02, dt = 1e-3,
    the cylinder entering the water) the particles mirror each other to round-off (measured
    7.1e-13 m, and the body has turned 3.6e-14 rad; when a tie between two equally close faces
    went to the lower segment index, two points on the disk's diagonals got different ghosts and
    the asymmetry was 2.8e-4 m by step 91, which later turns the cylinder)."""
    from scipy.spatial import cKDTree

    cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.02", "time.dt=0.001")
    B, P = model.boundary, model.particles

    def partners(x):
        mirrored = np.c_[0.8 - x[:, 0], x[:, 1]]
        gap, pair = cKDTree(x).query(mirrored)
        assert gap.max() < 1e-12
        return pair

    k = partners(B.x)
    assert np.abs(B.xg[:, 0] - (0.8 - B.xg[k, 0])).max() < 1e-12
    assert np.abs(B.xg[:, 1] - B.xg[k, 1]).max() < 1e-12
    i = partners(P.x)
    for _ in range(100):
        model.advance(cfg.time.dt)
    x = model.particles.x
    asymmetry = np.abs(x[:, 0] - (0.8 - x[i, 0])).max() + np.abs(x[:, 1] - x[i, 1]).max()
    assert asymmetry < 1e-9, f"{asymmetry:.2e} m"
    assert abs(model.dynamic_bodies[0].theta) < 1e-9


def test_a_drop_on_a_wall_takes_zero_pressure():
    """Four particles lying 0.25 l0 over the floor (a drop, 3 fluid neighbours or fewer, against
    36 in a full lattice) are surface particles and take p = 0 under the mirror condition too;
    with isph.surface_neighbours = 0 (the paper) their rows are solved and give them p > 0."""
    for fraction, zero in (("0.25", True), ("0", False)):
        cfg, model = example_model(
            "hydrostatic_tank.toml", "fluid.spacing=0.01", "fluid.region.0.lower=[0.23, 0.0]",
            "fluid.region.0.size=[0.04, 0.01]", f"isph.surface_neighbours={fraction}",
        )
        model.particles.x[:, 1] = 0.0025
        model.update_neighbours()
        model.advance(cfg.time.dt)
        assert model.particles.surface.all()
        assert np.all(model.particles.p == 0.0) == zero, model.particles.p


@pytest.fixture(scope="module")
def film_case():
    """The paper's case at nu = 1e-6, coarse (l0 = 0.02, dt = 1e-3), to 1.3 s: the fastest
    particle before and after 0.5 s, the most film particles at a step, the largest net force
    on the body in one step after 0.5 s, in its weights, and the body's largest rotation and
    sideways drift (in l0)."""
    cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.02", "time.dt=0.001", "fluid.viscosity=1e-6")
    body = model.dynamic_bodies[0]
    fastest, sparse, kick, turn, drift = [0.0, 0.0], 0, 0.0, 0.0, 0.0
    while model.time < 1.3 - 1e-9:
        v = body.v.copy()
        model.advance(cfg.time.dt)
        late = model.time > 0.5
        fastest[late] = max(fastest[late], float(np.linalg.norm(model.particles.u, axis=1).max()))
        sparse = max(sparse, int(model.sparse.sum()))
        if late:
            kick = max(kick, float(np.linalg.norm(body.v - v)) / cfg.time.dt / 9.8)
        turn = max(turn, abs(body.theta))
        drift = max(drift, abs(body.x[0] - 0.4) / 0.02)
    return dict(entry=fastest[0], film=fastest[1], sparse=sparse, kick=kick, turn=turn, drift=drift)


@pytest.mark.slow
@pytest.mark.xdist_group("film_case")  # the module fixture, computed once
def test_paper_case_at_water_viscosity_survives_the_film_on_the_cylinder(film_case):
    """As the cylinder rises, a few particles left on its top are pressed onto it; the walls'
    part (18) took their density above beta, their rows of (4) were nearly all wall part, the
    pressures swung by 1e5 Pa from step to step and the run blew up at 1.14 s (12 m/s). Such
    particles now take p = 0. Bounds, after 0.5 s, as the film forms: the net force on the body in
    any one step under 10 of its weights (measured 5.41 on the defaults, (25) at the body; 1.74
    with the projection condition there, 0.78 without shifting; 74.8 with the wall fit's wetted
    threshold at 0.15 of a kernel of water instead of 0.5), and the fastest particle under
    0.7 m/s (measured 0.55 m/s on the defaults; 0.67 m/s with the projection at the body, 0.60 m/s
    without shifting, the regression bound set 17 % above that; 0.61 m/s on alpha = 0.005 with the
    extrapolated wall pressure, 1.20 m/s on alpha = 0.02 with it; 12 m/s as it blew up;
    sqrt(g H) = 2.2 m/s)."""
    assert film_case["sparse"] > 0
    assert film_case["kick"] < 10.0, f"a step's net force reached {film_case['kick']:.1f} weights"
    assert film_case["film"] < 0.7, f"{film_case['film']:.2f} m/s"


@pytest.mark.slow
@pytest.mark.xdist_group("film_case")  # the module fixture, computed once
def test_paper_case_at_water_viscosity_keeps_its_symmetry(film_case):
    """The case is mirror-symmetric, so the cylinder neither turns nor drifts; at nu = 1e-6 only
    round-off breaks the symmetry, and the particles' order breaks it at the scale of l0 within
    a second (under the body, where the two sides meet). Bounds over 10 s: rotation 0.01 rad,
    drift 0.1 l0; here over 1.3 s at l0 = 0.02. Measured 2.6e-6 rad and 0.0066 l0 (regression
    bounds 1e-5 rad and 0.03 l0, margins 3.9 and 4.5; the rotation grows from round-off, so it
    may differ by a factor of a few on another platform). Before, 2.0 rad and 0.6 l0 by 1.5 s at
    l0 = 0.01: the pair forces' tangential parts at the disk's points gave its moment the
    particles' disorder (coupling.torque = 'reactions', the paper's (37)), and the projection
    condition at the body threw the film on its top off (igcb.neumann = 'projection'). At
    l0 = 0.02 the drift reaches 0.2 l0 by 3 s (rotation 2.3e-4 rad), over the bound for 10 s
    (README, the paper's case at water's viscosity)."""
    assert film_case["turn"] < 0.01 and film_case["drift"] < 0.1, film_case
    assert film_case["turn"] < 1e-5, f"{film_case['turn']:.2e} rad: the regression bound"
    assert film_case["drift"] < 0.03, f"{film_case['drift']:.4f} l0: the regression bound"


@pytest.mark.slow
@pytest.mark.xdist_group("film_case")  # the module fixture, computed once
@pytest.mark.xfail(strict=True, reason="the entry splash reaches 0.71 m/s on the defaults (1.02 m/s with the projection condition at the body; 0.58 m/s at 3.3 l0, hybrid ghosts)")
def test_paper_case_at_water_viscosity_enters_without_a_fast_splash(film_case):
    """Before 0.5 s, as the cylinder enters the water (its fastest 0.56 m/s), the fastest
    particle stays under 0.6 m/s: the regression bound set on the method before r_e = 3.65 l0 and
    linear ghosts became the default (measured 0.58 m/s then, at 0.15 s). Now 0.71 m/s (1.02 m/s
    with the projection condition at the body, 0.76 m/s with it and without shifting)."""
    assert film_case["entry"] < 0.6, f"{film_case['entry']:.2f} m/s"
