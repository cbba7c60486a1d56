"""Validation of the mesh walls in flow (the walls issue): Couette and Poiseuille start-up,
lid-driven cavity at Re = 100, dam break.

Every case runs its example file (config.load with overrides) at a coarser resolution where
needed, steps the model with Model.advance and compares with an analytic solution or a
published measurement (tests/reference_data.py). Thresholds are the issue's.

The dam break is compared after a time shift fitted in the test by least squares (the release
of the measured column took a moment; the simulated one starts at once).
"""

import math
from pathlib import Path

import numpy as np
import pytest

from igcbsph import config
from igcbsph.fluid.kernels import w
from igcbsph.setup.build import build_model
from igcbsph.verify.cases import MAX_SHIFT, fitted_shift
from igcbsph.verify.reference import couette, poiseuille
from igcbsph.walls.surface import inside
from reference_data import GHIA_RE100_U, GHIA_RE100_V, MARTIN_MOYCE_N2_2

EXAMPLES = Path(__file__).resolve().parents[1] / "src" / "igcbsph" / "examples"


@pytest.fixture(scope="module", autouse=True)
def one_numba_thread():
    """These cases are small (at most 3,200 particles): on a busy 2-core machine the parallel
    kernels' thread start-up cost 10-30x the work (dam break at a/20: 98 s on 2 threads, 3 s on
    one), so they run on one thread and the setting is restored after the module."""
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def example(name, *overrides):
    cfg = config.load(EXAMPLES / name, list(overrides))
    model = build_model(cfg)
    # a lattice row lost at set-up would change the case (see couette.toml on the spacings)
    assert model.removed_at_setup == 0, f"{name}: {model.removed_at_setup} particles removed at set-up"
    return cfg, model


def advance_to(model, t, dt):
    n = int(round(t / dt))
    while model.step < n:
        model.advance(dt)


def particles_in_walls(model):
    B = model.boundary
    return sum(int(inside(model.particles.x, B.part_segments(p)).sum()) for p in B.parts)


# ============================================================ channels: Couette, Poiseuille
# Both examples: gap L = 1 m between the faces of two box walls, nu = 0.1 m^2/s.
STARTUP = (0.05, 0.1, 0.2)  # nu t / L^2 of the three start-up comparisons
STEADY = 0.8  # nu t / L^2 of the steady-state comparison (transient left < 0.04 %)
CHANNEL_RUNS = ((0.125, 0.02), (0.0625, 0.005))  # (l0, dt): L/8 and L/16, dt ~ l0^2 (viscous limit)
STARTUP_TOL, STEADY_TOL = 0.02, 0.01  # of the maximum speed


def gap(cfg):
    bottom, top = cfg.wall[0].mesh, cfg.wall[1].mesh
    return top.lower[1] - (bottom.lower[1] + bottom.size[1])


def channel_errors(name, l0, dt):
    """Max |u_x - u_exact| / u_max over the particles at the start-up times and at steady state."""
    cfg, model = example(name, f"fluid.spacing={l0}", f"time.dt={dt}")
    nu, L = cfg.fluid.viscosity, gap(cfg)
    if name == "couette.toml":
        U = cfg.wall[1].motion.surface_velocity[0]
        exact, scale = (lambda y, t: couette(y, t, U, L, nu)), U
    else:
        F = cfg.physics.gravity[0]
        exact, scale = (lambda y, t: poiseuille(y, t, F, L, nu)), F * L**2 / (8.0 * nu)
    errors = []
    for k, tau in enumerate(STARTUP + (STEADY,)):
        advance_to(model, tau * L**2 / nu, dt)
        P = model.particles
        t = math.inf if k == len(STARTUP) else model.time  # steady state: against the steady profile
        errors.append(float(np.abs(P.u[:, 0] - exact(P.x[:, 1], t)).max() / scale))
    return {"startup": errors[:-1], "steady": errors[-1]}


@pytest.fixture(scope="module", params=["couette.toml", "poiseuille.toml"], ids=["couette", "poiseuille"])
def channel(request):
    return {l0: channel_errors(request.param, l0, dt) for l0, dt in CHANNEL_RUNS}


@pytest.mark.slow
def test_channel_startup_profiles_within_2_percent(channel):
    # measured at L/16: Couette 0.30 %, Poiseuille 0.73 % (the largest of the three times; within
    # 7 of the bound)
    fine = channel[CHANNEL_RUNS[-1][0]]
    assert max(fine["startup"]) <= STARTUP_TOL, f"start-up errors {fine['startup']} (tolerance {STARTUP_TOL})"


@pytest.mark.slow
def test_channel_steady_profile_within_1_percent(channel, request):
    # measured at L/16: Couette 0.081 %, regression bound 0.2 % (margin 2.5); Poiseuille 0.74 %
    # (within 2 of the bound, none needed)
    fine = channel[CHANNEL_RUNS[-1][0]]
    assert fine["steady"] <= STEADY_TOL, f"steady error {fine['steady']:.4f} (tolerance {STEADY_TOL})"
    if request.node.callspec.params["channel"] == "couette.toml":
        assert fine["steady"] <= 2e-3, f"steady error {fine['steady']:.5f}: the regression bound"


@pytest.mark.slow
def test_channel_error_shrinks_when_l0_is_halved(channel):
    # at each start-up time; not at steady state, where Couette's linear profile is exact to
    # the transient left at nu t / L^2 = 0.8 (2.4e-4) at both resolutions
    coarse, fine = (channel[l0]["startup"] for l0, _ in CHANNEL_RUNS)
    for tau, c, f in zip(STARTUP, coarse, fine):
        assert f < c, f"nu t / L^2 = {tau}: error {c:.4g} at L/8, {f:.4g} at L/16: does not shrink"


# ============================================================ lid-driven cavity, Re = 100
CAVITY_L0, CAVITY_DT = 1.0 / 32.0, 5.0e-3  # 32 x 32 particles (the example: 100 x 100)
CAVITY_AVERAGE = (15.0, 20.0)  # s: time average of the steady state
CAVITY_TOL = 0.05  # of the lid speed


def shepard(model, points, component):
    """Shepard-normalised SPH interpolation sum V_j u_j W / sum V_j W of the particle velocity."""
    P, c = model.particles, model.c
    out = np.empty(len(points))
    for k, q in enumerate(points):
        r = np.linalg.norm(P.x - q, axis=1)
        near = np.nonzero(r < c.r_e)[0]
        wv = np.array([w(float(s), c.h, c.kernel) for s in r[near]]) * P.m[near] / P.rho[near]
        out[k] = np.sum(wv * P.u[near, component]) / np.sum(wv)
    return out


@pytest.mark.slow
def test_cavity_centreline_velocities_match_ghia():
    cfg, model = example("lid_driven_cavity.toml", f"fluid.spacing={CAVITY_L0}", f"time.dt={CAVITY_DT}",
                         f"time.end={CAVITY_AVERAGE[1]}")
    u_at = np.column_stack([np.full(len(GHIA_RE100_U), 0.5), GHIA_RE100_U[:, 0]])
    v_at = np.column_stack([GHIA_RE100_V[:, 0], np.full(len(GHIA_RE100_V), 0.5)])
    u_sum, v_sum, n = 0.0, 0.0, 0
    advance_to(model, CAVITY_AVERAGE[0], CAVITY_DT)
    while model.time < CAVITY_AVERAGE[1] - 1e-9:
        for _ in range(int(round(0.25 / CAVITY_DT))):  # a sample every 0.25 s
            model.advance(CAVITY_DT)
        u_sum = u_sum + shepard(model, u_at, 0)
        v_sum = v_sum + shepard(model, v_at, 1)
        n += 1
    lid = cfg.wall[1].motion.surface_velocity[0]
    du = np.abs(u_sum / n - GHIA_RE100_U[:, 1]) / lid
    dv = np.abs(v_sum / n - GHIA_RE100_V[:, 1]) / lid
    # measured (README, validation, "now"): 0.0134 and 0.0241 of the lid speed, within 4 of the bound
    assert du.max() <= CAVITY_TOL and dv.max() <= CAVITY_TOL, f"u errors {du}, v errors {dv} (tolerance {CAVITY_TOL})"


# ============================================================ dam break, n^2 = 2
A, G = 0.1, 9.8  # column width [m] (dam_break.toml), gravity
DAM_RUNS = ((0.005, 5.0e-4), (0.0025, 2.5e-4), (0.00125, 1.25e-4))  # (l0, dt): a/20, a/40 (the example), a/80
DAM_WINDOW = (0.8, 3.0)  # T range of the comparison
DAM_REF = MARTIN_MOYCE_N2_2[(MARTIN_MOYCE_N2_2[:, 0] >= DAM_WINDOW[0]) & (MARTIN_MOYCE_N2_2[:, 0] <= DAM_WINDOW[1])]
DAM_TOL = 0.10
DAM_REGRESSION = 0.04  # the front errors measured on the defaults are 0.020, 0.026 and 0.018


def dam_break(l0, dt):
    """Surge front Z(T) against Martin & Moyce after the fitted shift, and the most particles
    inside the tank wall during the run."""
    cfg, model = example("dam_break.toml", f"fluid.spacing={l0}", f"time.dt={dt}")
    scale = math.sqrt(2.0 * G / A)
    ref = DAM_REF
    T, Z, in_wall = [0.0], [(model.particles.x[:, 0].max() + 0.5 * l0) / A], 0
    rho_max = 0.0
    while T[-1] < ref[-1, 0] + 0.05:
        model.advance(dt)
        T.append(model.time * scale)
        Z.append((model.particles.x[:, 0].max() + 0.5 * l0) / A)
        rho_max = max(rho_max, float(model.particles.rho.max()))
        if model.step % 20 == 0:
            in_wall = max(in_wall, particles_in_walls(model))
    shift, rel = fitted_shift(np.array(T), np.array(Z), ref)
    return {"shift": shift, "error": float(np.abs(rel).max()), "rel": rel, "in_wall": in_wall,
            "rho_max": rho_max / cfg.fluid.density, "T": np.array(T), "Z": np.array(Z)}


@pytest.fixture(scope="module")
def dam():
    return {l0: dam_break(l0, dt) for l0, dt in DAM_RUNS}


@pytest.mark.slow
def test_dam_break_front_matches_martin_moyce_and_converges(dam, record_property):
    """At a/20, a/40 and a/80 the front is within 10 % of Martin & Moyce (n^2 = 2) over
    0.8 <= T <= 3 after a time shift fitted by least squares, at most 0.3 in T; the fitted
    shifts and errors are recorded with the test's result (measured: shifts 0.203, 0.258 and
    0.281; largest errors 2.0, 2.6 and 1.8 %, held by a regression bound of 4 %). Errors this
    size sit at the measurement's own scatter and do not fall with l0, so convergence is checked
    on the front itself: between a/40 and a/80 it moves less than between a/20 and a/40
    (measured 0.027 a against 0.081 a, the largest over 0.5 <= T <= 2.55)."""
    runs = [dam[l0] for l0, _ in DAM_RUNS]
    for (l0, _), r in zip(DAM_RUNS, runs):
        record_property(f"shift_l0_{l0}", r["shift"])
        record_property(f"error_l0_{l0}", r["error"])
    summary = ", ".join(f"a/{A / l0:.0f}: shift {r['shift']:.3f}, error {r['error']:.3f}" for (l0, _), r in zip(DAM_RUNS, runs))
    for r in runs:
        assert r["shift"] <= MAX_SHIFT, f"fitted shift past {MAX_SHIFT}: {summary}"
        assert r["error"] <= DAM_TOL, f"front error past {DAM_TOL}: {summary}"
        assert r["error"] <= DAM_REGRESSION, f"front error past the regression bound {DAM_REGRESSION}: {summary}"
    grid = np.linspace(DAM_WINDOW[0] - MAX_SHIFT, DAM_REF[-1, 0], 200)
    Z = [np.interp(grid, r["T"], r["Z"]) for r in runs]
    moved = [float(np.abs(b - a).max()) for a, b in zip(Z, Z[1:])]
    assert moved[1] < moved[0], f"the front moves by {moved[0]:.4f} a (a/20 to a/40), {moved[1]:.4f} a (a/40 to a/80): {summary}"


@pytest.mark.slow
def test_dam_break_water_stays_out_of_the_walls(dam):
    for l0, _ in DAM_RUNS:
        assert dam[l0]["in_wall"] == 0, f"l0 = {l0}: {dam[l0]['in_wall']} particles inside the tank wall"


@pytest.mark.slow
def test_dam_break_surge_is_not_pressed_into_the_floor(dam):
    """The largest summation density of the run stays within 15 % of rho0 (measured 1.113 at
    a/20, 1.092 at a/40, 1.074 at a/80). With the paper's Neumann condition (25) the toe of the surge is pressed to the
    keep-out distance from the floor and reaches 1.41 and 1.3 rho0."""
    for l0, _ in DAM_RUNS:
        assert dam[l0]["rho_max"] < 1.15, f"l0 = {l0}: density up to {dam[l0]['rho_max']:.3f} rho0"
