"""Why still water at low viscosity stirs itself, and the two method options that act on it.

The symmetric gradient (9), (19) holds a zero-order part -(2 p_i / rho_i) grad_i sum_j V_j W_ij.
Linearised about a lattice under a pressure p, it moves particle displacements xi by
xi'' = -(2 p V / rho) D(k) xi, with D(k) = sum_R (1 - cos k.R) Hess W(R) the dynamical matrix of
the pair function W. A negative eigenvalue lambda of D grows at sigma = sqrt(2 p |lambda| / rho)
(lambda in units of l0^-4 V^-1). The tests below check the sign of that eigenvalue on the square
start lattice and on a hexagonal one, that 'consistent' takes the zero-order part out where
the kernel is complete and leaves the free surface's rows on the symmetric form, and that the
constant shifting form acts in still water, where Lind's velocity form does nothing. The last
ones linearise the whole step about still water over a floor and read its growth rates: the
window in r_e where neither the sliding mode nor the first row's gravity mode grows.
"""

import numpy as np
import pytest

from igcbsph import config
from igcbsph.walls import ghosts
from igcbsph.fluid.kernels import KERNEL_IDS, dwdr, smoothing_length
from igcbsph.setup.build import build_model

from helpers import EXAMPLES, example_model, half_plane_lattice


def dynamical_matrix_min(kernel, lattice, ratio=3.3, n_k=25):
    """Smallest eigenvalue of D(k) over the Brillouin zone, l0 = 1 (square) or equal area (hex)."""
    kind = KERNEL_IDS[kernel]
    h = smoothing_length(kind, ratio)
    n = int(np.ceil(ratio)) + 2
    cells = [(a, b) for a in range(-n, n + 1) for b in range(-n, n + 1)]
    if lattice == "square":
        R = np.array(cells, dtype=float)
    else:
        s = np.sqrt(2.0 / np.sqrt(3.0))
        R = np.array([(a + 0.5 * b, b * np.sqrt(3.0) / 2.0) for a, b in cells]) * s
    r = np.hypot(R[:, 0], R[:, 1])
    keep = (r > 0) & (r < ratio)
    R, r = R[keep], r[keep]
    eps = 1e-6
    d1 = np.array([dwdr(q, h, kind) for q in r])
    d2 = np.array([(dwdr(q + eps, h, kind) - dwdr(q - eps, h, kind)) / (2 * eps) for q in r])
    e = R / r[:, None]
    ee = e[:, :, None] * e[:, None, :]
    hess = d2[:, None, None] * ee + (d1 / r)[:, None, None] * (np.eye(2) - ee)
    lowest = np.inf
    for kx in np.linspace(0.0, np.pi, n_k):
        for ky in np.linspace(0.0, np.pi, n_k):
            c = 1.0 - np.cos(R @ np.array([kx, ky]))
            lowest = min(lowest, np.linalg.eigvalsh(np.tensordot(c, hess, axes=1))[0])
    return lowest


def test_square_lattice_is_a_saddle_of_the_zero_order_term_and_the_hexagonal_is_not():
    # the quintic at r_e = 3.3 l0: the square lattice has a sliding-rows mode of negative
    # stiffness, so the absolute pressure makes it grow; the hexagonal lattice has none
    square = dynamical_matrix_min("quintic", "square")
    hexagonal = dynamical_matrix_min("quintic", "hex")
    assert square < -1e-3
    assert hexagonal > -1e-9
    # the growth rate it predicts 2 rows above the floor of a 0.4 m deep tank at l0 = 0.01
    # (p / rho = g (0.4 - 0.025)) is of the order of the 22 /s measured there (KE x8000 in 0.2 s)
    l0 = 0.01
    sigma = np.sqrt(2.0 * 9.8 * 0.375 * abs(square)) / l0
    assert 15.0 < sigma < 35.0
    # no kernel the solver offers makes the square lattice stable at the paper's support, but
    # the quintic is stable in a window of wider supports (3.6-3.9 l0, h = 1.2-1.3 l0)
    for kernel in ("wendland2", "cubic"):
        assert dynamical_matrix_min(kernel, "square") < 0.0
    for ratio in (3.65, 3.75, 3.85):
        assert dynamical_matrix_min("quintic", "square", ratio=ratio) > -1e-9
    assert dynamical_matrix_min("quintic", "square", ratio=3.5) < -1e-4


def periodic_model(*overrides, jitter=0.0):
    cfg = config.load(EXAMPLES / "taylor_green.toml", ["physics.gravity=[0.0, 0.0]", *overrides])
    model = build_model(cfg)
    if jitter:
        rng = np.random.default_rng(1)
        model.particles.x = model.particles.x + jitter * model.c.l0 * (2.0 * rng.random(model.particles.x.shape) - 1.0)
        model.wrap_periodic()
        model.update_neighbours()
    return model


def pressure_acceleration(model, p):
    """The corrector's -grad p / rho for a pressure field p, from u* = 0 and dt = 1."""
    return model.corrector(np.zeros_like(model.particles.u), p, 1.0)


def test_consistent_gradient_of_a_uniform_pressure_is_zero_on_a_disordered_lattice():
    # zero-order consistency: a uniform pressure pushes nothing, however the particles lie
    symmetric = periodic_model("isph.gradient=symmetric", jitter=0.1)
    consistent = periodic_model("isph.gradient=consistent", jitter=0.1)
    assert np.allclose(symmetric.particles.x, consistent.particles.x)
    p = np.full(symmetric.particles.n, 1.0e4)
    a_sym = pressure_acceleration(symmetric, p)
    a_con = pressure_acceleration(consistent, p)
    scale = 1.0e4 / (symmetric.c.rho0 * symmetric.c.l0)  # p / (rho l0), the size of a pressure force
    assert np.abs(a_sym).max() > 0.05 * scale  # the symmetric form does push
    assert np.abs(a_con).max() < 1e-10 * scale
    # and for a linear pressure the two differ by exactly the zero-order part's sum
    x = symmetric.particles.x
    p = 1.0e4 + 500.0 * x[:, 0]
    residual = symmetric.particles.m @ (pressure_acceleration(consistent, p) - pressure_acceleration(symmetric, p))
    assert np.allclose(residual, consistent.internal_force, rtol=1e-9, atol=1e-12 * scale)
    assert symmetric.internal_force.tolist() == [0.0, 0.0]


@pytest.mark.parametrize("radius", [3.3, 3.75])
def test_consistent_gradient_keeps_the_symmetric_form_under_the_free_surface(radius):
    # in still water the surface particles and their neighbours keep (19) as the paper has it,
    # the mirror-completed difference form; deeper down the two differ by the zero-order part
    overrides = ("fluid.spacing=0.02", "fluid.relaxation_steps=0", f"kernel.radius={radius}")
    cfg_s = config.load(EXAMPLES / "hydrostatic_tank.toml", [*overrides, "isph.gradient=symmetric"])
    cfg_c = config.load(EXAMPLES / "hydrostatic_tank.toml", [*overrides, "isph.gradient=consistent"])
    sym, con = build_model(cfg_s), build_model(cfg_c)
    P = sym.particles
    H = P.x[:, 1].max() + 0.5 * sym.c.l0
    p = 1000.0 * 9.8 * (H - P.x[:, 1])
    a_sym, a_con = pressure_acceleration(sym, p), pressure_acceleration(con, p)
    top = P.x[:, 1] > H - 0.5 * sym.c.l0 - sym.c.r_e  # the surface row and the rows within r_e of it
    assert np.array_equal(a_sym[top], a_con[top])
    assert np.abs(a_sym[~top] - a_con[~top]).max() > 0.0


def test_constant_shifting_acts_in_still_water_where_the_velocity_form_does_not():
    # a jittered lattice at rest: Lind's form (|u| = 0) leaves it, the constant form orders it
    for form, moves in (("velocity", False), ("constant", True)):
        model = periodic_model("shifting.enabled=true", f"shifting.form={form}", jitter=0.1)
        model.particles.u[:] = 0.0
        x0 = model.particles.x.copy()
        spread0 = np.std(model.particles.rho)
        for _ in range(20):
            model.shift(1e-3)
            model.update_neighbours()
        assert (np.abs(model.particles.x - x0).max() > 0.01 * model.c.l0) == moves
        if moves:
            assert np.std(model.particles.rho) < 0.5 * spread0
        assert np.abs(model.particles.u).max() == 0.0  # still water stays at rest


@pytest.mark.parametrize("velocity, exact", [("taylor", False), ("kept", True)])
def test_shifting_with_the_velocity_kept_leaves_the_momentum_unchanged(velocity, exact):
    # a jittered lattice in a Taylor-Green field: Lind's Taylor step u + (dr . grad) u changes
    # sum m u, since (dr . grad) u is not antisymmetric in the pairs; carrying u leaves it exact
    model = periodic_model("shifting.enabled=true", "shifting.form=constant", f"shifting.velocity={velocity}", jitter=0.1)
    P = model.particles
    before = P.m @ P.u
    scale = P.m @ np.linalg.norm(P.u, axis=1)
    x0 = P.x.copy()
    model.shift(1e-3)
    assert np.abs(P.x - x0).max() > 1e-3 * model.c.l0  # it did shift
    change = np.abs(P.m @ P.u - before).max() / scale
    if exact:
        assert change <= 1e-14
    else:
        assert change > 1e-8


FLOOR_STRIP = """
[case]
name = "still_strip"
[fluid]
spacing = 0.01
viscosity = 1.0e-6
[[fluid.region]]
shape = "rectangle"
lower = [0.0, 0.0]
size = [0.16, 0.1]
[[wall]]
name = "floor"
[wall.mesh]
type = "box"
lower = [0.0, -0.04]
size = [0.16, 0.04]
[domain]
lower = [0.0, -0.1]
upper = [0.16, 0.3]
periodic = [true, false]
[poisson]
solver = "direct"
[shifting]
enabled = false
[time]
dt = 5.0e-4
end = 1.0
[output]
every = 0.1
"""


def step_growth_rates(path, overrides, settle, damping=0.0):
    """Growth rates ln|mu|/dt of the linearised step about still water, fastest first, with the
    particle rows (y) of each mode's peak displacement.

    The step (3)-(5) maps (x, u) to (x', u'); its Jacobian is taken by finite differences of the
    whole step (neighbours, density, free surface, walls, Poisson solve) after `settle` steps
    from the lattice, with u scaled by exp(-damping dt) after each. A direct solve keeps the
    solver's tolerance out of the differences. Shifting is off in the strip: the default
    shift scales with the fluid's largest speed, which has no derivative at rest (+u and -u
    shift alike), so one-sided differences would read its slope there as a mode.
    """
    import copy

    model = build_model(config.load(path, overrides))
    dt, l0 = 5.0e-4, model.c.l0
    for _ in range(settle):
        model.advance(dt)
        model.particles.u *= np.exp(-damping * dt)
    n = model.particles.n

    def state_after_step(m):
        m.advance(dt)
        return np.concatenate([m.particles.x.ravel() / l0, m.particles.u.ravel() * dt / l0])

    base = state_after_step(copy.deepcopy(model))
    eps = 1e-6
    jacobian = np.empty((4 * n, 4 * n))
    for d in range(4 * n):
        m = copy.deepcopy(model)
        if d < 2 * n:
            m.particles.x.ravel()[d] += eps * l0
        else:
            m.particles.u.ravel()[d - 2 * n] += eps * l0 / dt
        m.update_neighbours()
        jacobian[:, d] = (state_after_step(m) - base) / eps
    mu, vectors = np.linalg.eig(jacobian)
    rate = np.log(np.maximum(np.abs(mu), 1e-300)) / dt
    order = np.argsort(-rate)
    y = model.particles.x[:, 1]
    peak = [y[np.argmax(np.linalg.norm(vectors[: 2 * n, k].reshape(n, 2), axis=1))] for k in order]
    return rate[order], np.array(peak), vectors[: 2 * n, order].reshape(n, 2, -1), model.particles.x


@pytest.mark.slow
@pytest.mark.parametrize(
    "radius, settle, low, high, where",
    [
        # the bulk sliding mode of the zero-order part: sigma ~ sqrt(depth), rows 1-4 and up
        (3.3, 400, 8.0, 16.0, "bulk"),
        # gone in the bulk, but the first row zig-zags normal to the floor, driven by gravity
        (3.75, 400, 7.0, 13.0, "first row"),
    ],
)
def test_still_water_over_a_floor_grows_where_the_support_is_outside_its_window(tmp_path, radius, settle, low, high, where):
    """The linearised step of still water 0.1 m deep over a periodic floor (l0 = 0.01, 160
    particles, nu = 1e-6) has a real growing mode at r_e = 3.3 l0 (measured 11.7 /s, rows 2-5;
    the 0.4 m deep floor grows at 22 /s, as sqrt(depth)) and at 3.75 l0 (measured 9.6 /s, the
    first row moving up and down in turn, k = pi / l0, at any depth). The bounds hold each rate
    within about 35 %; a rate this size doubles an error every 0.06-0.07 s."""
    path = tmp_path / "strip.toml"
    path.write_text(FLOOR_STRIP)
    rate, peak, modes, x = step_growth_rates(path, [f"kernel.radius={radius}"], settle)
    assert low < rate[0] < high, f"fastest growth {rate[0]:.2f} /s"
    if where == "first row":
        assert peak[0] < 0.01
        row = np.flatnonzero(x[:, 1] < 0.01)
        row = row[np.argsort(x[row, 0])]
        dy = np.real(modes[row, 1, 0])
        assert np.all(np.sign(dy[1:]) == -np.sign(dy[:-1])), "first row does not alternate"
        assert np.abs(np.real(modes[row, 0, 0])).max() < 0.01 * np.abs(dy).max()
    else:
        assert peak[0] > 0.01


@pytest.mark.slow
def test_still_water_over_a_floor_is_linearly_quiet_at_3_65(tmp_path):
    """At r_e = 3.65 l0 neither mode is there: at nu = 1e-3 no mode of the step grows (measured
    fastest -0.05 /s, a decay); at nu = 1e-6 the fastest is a slow oscillation of the four rows
    over the floor (measured 1.36 /s at 5.6 rad/s), ten times slower than the modes above."""
    path = tmp_path / "strip.toml"
    path.write_text(FLOOR_STRIP)
    rate, _, _, _ = step_growth_rates(path, ["kernel.radius=3.65", "fluid.viscosity=1e-3"], 1000)
    assert rate[0] < 0.1, f"fastest growth {rate[0]:.3f} /s at nu = 1e-3"
    rate, _, _, _ = step_growth_rates(path, ["kernel.radius=3.65"], 1000)
    assert rate[0] < 2.0, f"fastest growth {rate[0]:.3f} /s at nu = 1e-6"


# the floor strip closed into a tank 0.16 m wide with slip walls, at r_e = 3.65 l0
SMALL_TANK = [
    "wall.0.mesh.type=tank", "wall.0.mesh.lower=[0.0, 0.0]", "wall.0.mesh.size=[0.16, 0.2]",
    "wall.0.condition=slip", "domain.lower=[-0.1, -0.1]", "domain.upper=[0.26, 0.3]",
    "domain.periodic=[false, false]", "kernel.radius=3.65",
]


@pytest.mark.slow
@pytest.mark.parametrize(
    "overrides, corner",
    [
        (["igcb.neumann=paper", "igcb.ghost=hybrid", "isph.alpha=0.005"], True),
        (["igcb.neumann=projection", "igcb.projection_velocity=wall"], False),
    ],
    ids=["paper", "projection-wall"],
)
def test_floor_corner_mode_of_a_small_tank(tmp_path, overrides, corner):
    """Still water 0.1 m deep in a tank 0.16 m wide (l0 = 0.01, r_e = 3.65 l0, nu = 1e-6, slip
    walls), settled for 0.5 s under a damping of 10 /s. Under the paper's (25) the fastest mode of
    the step is the particle in each floor corner oscillating (measured 3.43 /s at 47 rad/s):
    nothing in (25) resists its motion into the walls. With the projection condition read at
    the wall it is gone, and the fastest mode is a slow oscillation of the water (measured
    0.29 /s at 4.9 rad/s). This is what blows up the standing wave under (25) at 2.4 s."""
    path = tmp_path / "strip.toml"
    path.write_text(FLOOR_STRIP)
    rate, _, modes, x = step_growth_rates(path, [*SMALL_TANK, *overrides], 1000, damping=10.0)
    peak = np.argmax(np.linalg.norm(np.abs(modes[:, :, 0]), axis=1))
    at_corner = min(np.hypot(x[peak, 0] - cx, x[peak, 1]) for cx in (0.0, 0.16)) < 0.01
    if corner:
        assert 2.0 < rate[0] < 5.0 and at_corner, f"fastest {rate[0]:.2f} /s at {x[peak]}"
    else:
        assert rate[0] < 1.0, f"fastest {rate[0]:.2f} /s at {x[peak]}"


# the defaults (r_e = 3.65 l0, the projection condition read at the wall, linear ghosts wherever
# their fit is well posed) with ten times the paper's density term
STILL_WATER_METHOD = ["isph.alpha=0.05"]


def still_tank(end, *overrides):
    """The hydrostatic example at l0 = 0.01 and its dt = 5e-4, nu = 1e-6, sampled by still_rows."""
    cfg, model = example_model("hydrostatic_tank.toml", "fluid.spacing=0.01", "fluid.viscosity=1e-6", *overrides)
    return still_rows(model, cfg.time.dt, end, l0=0.01, H=0.3)


def still_rows(model, dt, end, l0, H):
    """Step still water of depth H to `end`: per 100 steps from 2 s on, the fastest and rms
    speeds over sqrt(g H), the kinetic energy, the mean pressure error over rho g H and the free
    surface's largest move in l0."""
    U = np.sqrt(9.8 * H)
    top = model.particles.x[:, 1] > H - l0  # the surface row at the start
    y0 = model.particles.x[top, 1].copy()
    rows = []
    while model.time < end - 1e-9:
        model.advance(dt)
        P = model.particles
        if model.time >= 2.0 - 1e-9 and model.step % 100 == 0:
            speed = np.linalg.norm(P.u, axis=1)
            err = np.abs(P.p - 1000.0 * 9.8 * (H - P.x[:, 1])).mean() / (1000.0 * 9.8 * H)
            rows.append((model.time, speed.max() / U, np.sqrt(np.mean(speed**2)) / U,
                         0.5 * float(P.m @ speed**2), err, np.abs(P.x[top, 1] - y0).max() / l0))
    return np.array(rows)


@pytest.mark.slow(seconds=150)
def test_still_water_at_water_viscosity_stays_still_on_the_defaults():
    """Still water at nu = 1e-6 in the hydrostatic example's tank (l0 = 0.01 instead of 0.005, to
    6 s instead of 20, for time) on the defaults, against the bounds set for the example: from
    2 s on the fastest particle at most 0.005 sqrt(g H) and the rms speed at most 0.001 sqrt(g H),
    the mean pressure error at most 0.5 % of rho g H, the surface within 0.5 l0 of its start.
    Measured with the default shifting: fastest 1.31e-3 sqrt(g H) (at 2 s, 5.5e-4 by 6 s), rms
    1.9e-4 sqrt(g H), pressure error 0.04 %, surface 0.12 l0, kinetic energy 5.3e-6 J/m over 2-4 s
    and 3.6e-6 over 4-6 s (without shifting: 1.18e-3, 1.8e-4, 0.04 %, 0.14 l0, 5.6e-6 and 4.0e-6);
    the regression bound on the fastest is 1.5e-3 (1.3 times the figure without shifting), on
    the pressure error 0.1 % (measured 0.043 %, margin 2.3). With
    igcb.dry_pressure = 'clipped' (the air's pressure by the sign of the fit alone) the contact
    lines stir: 9.1e-3 sqrt(g H) at 3.9 s; on alpha = 0.005 with the extrapolated wall pressure
    (the defaults before) 1.16e-3 here, but at the example's own l0 = 0.005 the targets held to
    about 5 s only. With 'hybrid' ghosts (Shepard under the surface, where the kernel sum is below
    beta) the fastest particle reaches 4.5e-3 sqrt(g H) by 3.5 s (README, still water)."""
    r = still_tank(6.0)
    t, fastest, rms, ke, err, surface = r.T
    assert fastest.max() <= 0.005 and rms.max() <= 0.001, f"fastest {fastest.max():.2e}, rms {rms.max():.2e} sqrt(gH)"
    assert fastest.max() <= 1.5e-3, f"fastest {fastest.max():.2e} sqrt(gH): the regression bound"
    assert err.mean() <= 0.005, f"pressure error {err.mean():.2e} of rho g H"
    assert err.mean() <= 1e-3, f"pressure error {err.mean():.2e} of rho g H: the regression bound"
    assert surface.max() <= 0.5, f"surface moved {surface.max():.2f} l0"


# water 0.8 m deep over a floor, periodic across 0.16 m, on the defaults but for the viscosity
DEEP_FLOOR = """
[case]
name = "deep_floor"
[fluid]
spacing = 0.02
viscosity = 1.0e-6
[[fluid.region]]
shape = "rectangle"
lower = [0.0, 0.0]
size = [0.16, 0.8]
[[wall]]
name = "floor"
[wall.mesh]
type = "box"
lower = [0.0, -0.08]
size = [0.16, 0.08]
[domain]
lower = [0.0, -0.2]
upper = [0.16, 1.0]
periodic = [true, false]
[time]
dt = 5.0e-4
end = 4.0
[output]
every = 0.1
"""


@pytest.mark.slow
def test_deep_still_water_over_a_periodic_floor_stays_still_on_the_defaults(tmp_path):
    """The deepest still water of the set (0.8 m, the pressure level that drives the zero-order
    mode highest) at nu = 1e-6, l0 = 0.02 instead of 0.01 and to 4 s instead of 20, for time.
    The example's bounds from 2 s on: fastest 0.005 sqrt(g H), rms 0.001 sqrt(g H), mean pressure
    error 0.5 % of rho g H, surface within 0.5 l0, and the kinetic energy over 3-4 s no larger
    than over 2-3 s. Measured: fastest 2.6e-5 sqrt(g H), rms 4.2e-6 sqrt(g H), pressure error
    0.027 %, surface 0.063 l0, kinetic energy 2.7e-9 J/m over 2-3 s and 7.2e-11 over 3-4 s (it
    halves every 0.2 s); the regression bounds: on the fastest 1e-4 (margin 4), on the rms
    1e-5 (margin 2.4), on the pressure error 0.06 % (measured 0.0266 %, margin 2.3), on the
    kinetic energy over 3-4 s a tenth of that over 2-3 s (measured 0.027, margin 3.7).
    At l0 = 0.01 over 20 s by hand: fastest 7.4e-7 sqrt(g H), kinetic energy 3.4e-13 J/m over
    2-4 s and 1.9e-20 over 18-20 s, pressure error 0.012 % over 10-20 s, surface 0.062 l0
    (README, still water)."""
    path = tmp_path / "deep_floor.toml"
    path.write_text(DEEP_FLOOR)
    cfg = config.load(path, [])
    t, fastest, rms, ke, err, surface = still_rows(build_model(cfg), cfg.time.dt, cfg.time.end, l0=0.02, H=0.8).T
    assert fastest.max() <= 0.005 and rms.max() <= 0.001, f"fastest {fastest.max():.2e}, rms {rms.max():.2e} sqrt(gH)"
    assert fastest.max() <= 1e-4, f"fastest {fastest.max():.2e} sqrt(gH): the regression bound"
    assert rms.max() <= 1e-5, f"rms {rms.max():.2e} sqrt(gH): the regression bound"
    assert ke[t >= 3.0].mean() <= ke[t < 3.0].mean(), f"kinetic energy {ke[t < 3.0].mean():.2e} -> {ke[t >= 3.0].mean():.2e} J/m"
    assert ke[t >= 3.0].mean() <= 0.1 * ke[t < 3.0].mean(), f"kinetic energy {ke[t < 3.0].mean():.2e} -> {ke[t >= 3.0].mean():.2e} J/m: the regression bound"
    assert err.mean() <= 0.005, f"pressure error {err.mean():.2e} of rho g H"
    assert err.mean() <= 6e-4, f"pressure error {err.mean():.2e} of rho g H: the regression bound"
    assert surface.max() <= 0.5, f"surface moved {surface.max():.2f} l0"



@pytest.mark.slow
@pytest.mark.parametrize("dry, low, high", [("extrapolated", -1.0, -0.08), ("atmospheric", -0.04, 0.2), ("clipped", -0.04, 0.2)])
def test_dry_wall_points_at_the_air_pressure_stop_the_contact_line_sinking(dry, low, high):
    """The hydrostatic tank at l0 = 0.02, nu = 1e-6, to 2.5 s: the top row's corner particles by
    the side walls. The wall points above the water line have ghosts whose linear fit
    extrapolates the hydrostatic profile past the surface, to suctions of some 30 Pa (at
    l0 = 0.01) that pull the contact-line particle down the wall: measured -0.106 l0 at 2.5 s
    (-0.113 l0 on alpha = 0.005, -0.163 l0 by 4 s). With those points at the air's pressure
    it moves +0.048 l0 ('atmospheric') or +0.133 l0 ('clipped'; on alpha = 0.005, +0.012 l0
    with the points in the air alone and +0.086 l0 clipped). Bounds: a sink past 0.08 l0 with
    the extrapolation; with the air's pressure no sink past 0.04 l0 and no rise past 0.2 l0 (1.5
    times the largest rise measured)."""
    cfg, model = example_model("hydrostatic_tank.toml", "fluid.spacing=0.02", "fluid.viscosity=1e-6", f"igcb.dry_pressure={dry}")
    P, l0 = model.particles, 0.02
    top = np.flatnonzero(P.x[:, 1] > 0.3 - l0)
    corners = top[[np.argmin(P.x[top, 0]), np.argmax(P.x[top, 0])]]
    y0 = P.x[corners, 1].copy()
    while model.time < 2.5 - 1e-9:
        model.advance(cfg.time.dt)
    move = (P.x[corners, 1] - y0) / l0
    assert np.all((move > low) & (move < high)), f"the corner particles moved {move} l0"

def test_linear_ghosts_are_shepard_where_their_fit_is_ill_posed():
    """With igcb.ghost = 'mls' the model's ghost rows carry the wall fit's guard: a ghost over the
    water of a tank (jittered by 0.05 l0) whose linear fit has weights' magnitudes summing past 6
    (an extrapolation into the air) gets the Shepard row, non-negative and summing to one; the
    linear rows with sums up to 3 (the bulk) are left as they are."""
    cfg, model = example_model("hydrostatic_tank.toml", "fluid.spacing=0.02", *STILL_WATER_METHOD)
    P = model.particles
    P.x += 0.05 * 0.02 * np.random.default_rng(1).uniform(-1.0, 1.0, P.x.shape)
    model.update_neighbours()
    B, g = model.boundary, model.gpairs
    vol = P.m / P.rho
    unguarded, _ = ghosts.interpolation(g, P.n, vol, np.ones(B.size), ghosts.MLS, model.c.beta)
    gain = np.asarray(abs(unguarded).sum(axis=1)).ravel()
    ill = gain > 6.0
    assert ill.sum() >= 4, "no ill-posed ghost row to test"
    G = model.ghosts.G.toarray()
    assert (G[ill] >= 0.0).all() and np.allclose(G[ill].sum(axis=1), 1.0)
    U = unguarded.toarray()
    linear = (gain > 0.0) & (gain <= 3.0) & np.isclose(U @ P.x[:, 1], B.xg[:, 1], rtol=0.0, atol=1e-12)
    assert linear.sum() > 100
    assert np.allclose(G[linear], U[linear], rtol=0.0, atol=1e-15)


def test_linear_ghosts_across_a_film_are_shepard():
    """A film on a wall: one row of particles 0.5 l0 off the wall, disordered by 0.15 l0 across
    the row and 0.05 l0 along it, and a ghost 0.5 l0 off the row (3.65 l0, 20 draws). The row's
    linear fit across the film is nearly ill-posed: its weights' magnitudes sum to 5.5 (median),
    inside the gain guard's blend, so the gain-guarded row still moves by 0.07 under a 0.01 l0
    jitter of the film. The film's spread along the normal (0.15 l0) is under FIT_SPREAD, so the
    model's row is Shepard, non-negative and summing to one, and moves by 0.015. A ghost of
    a lattice filling the half-plane (spread 0.5 l0 and more) keeps its linear row."""
    from igcbsph.walls.conditions import FIT_GAIN, FIT_SPREAD
    from igcbsph.fluid.neighbours import find_pairs

    l0, r_e = 0.01, 0.0365
    lattice, kernel, h, box = half_plane_lattice(l0, r_e)
    normal, spread = np.array([[0.0, 1.0]]), (FIT_SPREAD[0] * l0, FIT_SPREAD[1] * l0)
    ghost = np.array([[0.003, 1.0 * l0]])

    guards = {"none": {}, "gain": {"gain": FIT_GAIN}, "model": {"gain": FIT_GAIN, "normal": normal, "spread": spread}}

    def row(x, guard):
        q = find_pairs(ghost, x, r_e, h, kernel, box)
        kw = guards[guard]
        G, _ = ghosts.interpolation(q, len(x), np.full(len(x), l0 * l0), np.ones(1), ghosts.MLS, 0.95, **kw)
        return G.toarray()[0]

    full, full_model = row(lattice, "gain"), row(lattice, "model")
    assert np.array_equal(full, full_model) and np.isclose(full @ lattice[:, 1], ghost[0, 1])
    gains, moves = [], {"gain": [], "model": []}
    for seed in range(20):
        rng = np.random.default_rng(seed)
        film = lattice[lattice[:, 1] < l0].copy()
        film += rng.normal(0.0, 1.0, film.shape) * np.array([0.05, 0.15]) * l0
        jittered = film + rng.normal(0.0, 0.01 * l0, film.shape)
        gains.append(np.abs(row(film, "none")).sum())
        model_row = row(film, "model")
        assert (model_row >= 0.0).all() and np.isclose(model_row.sum(), 1.0)
        for guard in moves:
            moves[guard].append(np.abs(row(film, guard) - row(jittered, guard)).sum())
    assert FIT_GAIN[0] < np.median(gains) < FIT_GAIN[1], f"median gain {np.median(gains):.2f}"
    assert np.mean(moves["gain"]) > 3.0 * np.mean(moves["model"]), moves
