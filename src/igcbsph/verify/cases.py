"""The verification cases. Each runs packaged examples (through Context.simulate), measures and
records checks against its reference, with the published or analytic tolerance the validation
asks for as the bound at both levels; the quick level runs coarser where the bound holds there
(the report's introduction)."""

import math
import shutil
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from scipy.optimize import curve_fit

from ..config.problem import Probe
from ..plot import make_figures
from ..run.probes import Probes
from ..run.results import read_results
from ..walls.surface import inside
from . import reference as ref
from .audit import audited_step


@dataclass
class Spec:
    title: str
    reference: str
    function: object
    known_failure: str = ""
    minutes: float = 1.0  # about how long the full level takes on one core (the longest start first)
    quick: bool = True  # False: the case runs at the full level only
    failing: tuple = ()  # of a known failure: the starts of the labels of the checks that fail (empty: any)


CASES = {}


def case(name, title, reference, known_failure="", minutes=1.0, quick=True, failing=()):
    def register(function):
        CASES[name] = Spec(title, reference, function, known_failure, minutes, quick, tuple(failing))
        return function

    return register


def particles_inside(model):
    """Fluid particles inside any wall or body cell now."""
    B = model.boundary
    return sum(int(inside(model.particles.x, B.part_segments(p)).sum()) for p in B.parts) if B else 0


def gravity(cfg):
    return float(np.linalg.norm(cfg.physics.gravity))


def every(seconds, dt):
    return max(int(round(seconds / dt)), 1)


# ============================================================ hydrostatic tank

@case("hydrostatic", "Hydrostatic tank", "p = rho g (H - y) under the free surface; the walls carry the water's weight",
      known_failure="with 4 integration points a cell at nu = 1e-6 the particles next to the side walls slide along "
                    "them, faster and faster, and the water does not come to rest (README, Validation: still water)",
      failing=("fastest particle from 1 s / sqrt(g H), 4 point(s), nu = 1e-06",), minutes=12)
def hydrostatic(ctx):
    """Still water 0.5 m wide and 0.3 m deep from rest, 2 s: the mean and the near-wall (within
    3 l0) |p - rho g (H - y)| / (rho g H) over the snapshots of 1.5-2 s, with 1 and 4 integration
    points a cell, at nu = 1e-3 and 1e-6; the wall force against the weight; the fastest
    particle from 1 s on, the water having come to rest. Convergence: 1 point, nu = 1e-3, at
    three spacings."""
    l0 = ctx.pick(0.005, 0.01)
    fig, ax = plt.subplots(figsize=(5, 4))
    for n_ip in (1, 4):
        for nu in (1e-3, 1e-6):
            r = _hydrostatic_run(ctx, l0, n_ip, nu)
            tag = f"{n_ip} point(s), nu = {nu:g}"
            ctx.check(f"mean pressure error / (rho g H), {tag}", r["error"], 0.02, 0.02, "%")
            ctx.check(f"near-wall pressure error / (rho g H), {tag}", r["near"], 0.05, 0.05, "%")
            ctx.check(f"|wall force / weight - 1|, {tag}", r["force"], 0.01, 0.01, "%")
            ctx.check(f"particles inside the walls, {tag}", r["inside"], 0, 0)
            ctx.check(f"fastest particle from 1 s / sqrt(g H), {tag}", r["speed"], 0.01, 0.01)
            ax.plot(r["p"], r["y"], ".", ms=2, label=tag)
    ax.plot([0, 1], [1, 0], "k-", lw=1, label="rho g (H - y)")
    ax.set(xlabel="p / (rho g H)", ylabel="y / H", title=f"hydrostatic tank at 2 s, l0 = {l0:g} m")
    ax.legend(fontsize=7)
    ctx.save(fig, "profile")
    if not ctx.quick:
        spacings = (0.02, 0.01, 0.005)
        errors = [_hydrostatic_run(ctx, s, 1, 1e-3)["error"] if s != l0 else None for s in spacings]
        errors[-1] = ctx.outcome.checks[0].value  # the 1 point, nu = 1e-3 run above
        ctx.converge("mean pressure error / (rho g H), 1 point, nu = 1e-3", spacings, errors)


def _hydrostatic_run(ctx, l0, n_ip, nu):
    dt = 0.1 * l0
    sets = {"fluid.spacing": l0, "time.dt": dt, "time.end": 2.0, "wall.0.integration_points": n_ip,
            "fluid.viscosity": nu, "output.every": 0.5}
    cfg = ctx.case("hydrostatic_tank.toml", sets)
    rho, g = cfg.fluid.density, gravity(cfg)
    W, H = cfg.fluid.region[0].size
    errors, near, forces, state = [], [], [], {"inside": 0, "speed": 0.0}

    def each_step(model):
        P = model.particles
        if model.step % 100 == 0:
            state["inside"] = max(state["inside"], particles_inside(model))
        if model.time >= 1.0 - 1e-9:
            state["speed"] = max(state["speed"], float(np.linalg.norm(P.u, axis=1).max()) / math.sqrt(g * H))
        if model.time >= 1.5 - 1e-9 and model.step % every(0.05, dt) == 0:
            err = np.abs(P.p - ref.hydrostatic_pressure(P.x[:, 1], rho, g, H)) / (rho * g * H)
            x, y = P.x[:, 0], P.x[:, 1]
            wall = (x < 3 * l0) | (x > W - 3 * l0) | (y < 3 * l0)
            errors.append(err.mean())
            near.append(err[wall].mean())
            forces.append(abs(-model.forces[0][1] / (rho * g * W * H) - 1.0))
            state["p"], state["y"] = P.p / (rho * g * H), P.x[:, 1] / H

    ctx.simulate(f"l0 = {l0:g}, {n_ip} point(s), nu = {nu:g}", "hydrostatic_tank.toml", sets, each_step)
    return dict(error=np.mean(errors), near=np.mean(near), force=max(forces), **state)


# ============================================================ fixed submerged cylinder

@case("submerged_cylinder", "Fixed submerged cylinder", "Archimedes: the fluid's force on the cylinder is rho g pi R^2 upward")
def submerged_cylinder(ctx):
    """A fixed disk mesh under still water: the fluid's force on it averaged once the start-up
    wave has died down, against rho g pi R^2; its sideways part is zero by symmetry."""
    l0, dt, end = ctx.pick(0.005, 0.01), ctx.pick(5e-4, 1e-3), ctx.pick(2.0, 1.5)
    sets = {"fluid.spacing": l0, "time.dt": dt, "time.end": end, "output.every": 0.5}
    cfg = ctx.case("submerged_cylinder.toml", sets)
    R = cfg.wall[1].mesh.radius
    archimedes = cfg.fluid.density * gravity(cfg) * math.pi * R**2
    t, f, state = [], [], {"inside": 0}

    def each_step(model):
        t.append(model.time)
        f.append(model.forces[1][:2])
        if model.step % 100 == 0:
            state["inside"] = max(state["inside"], particles_inside(model))

    ctx.simulate(f"l0 = {l0:g} (R = {R / l0:g} l0)", "submerged_cylinder.toml", sets, each_step)
    t, f = np.array(t), np.array(f) / archimedes
    window = t >= 1.0 - 1e-9
    ctx.check(f"|mean fy / (rho g pi R^2) - 1|, {t[window][0]:.1f}-{end:g} s", abs(f[window, 1].mean() - 1.0), 0.02, 0.02, "%")
    ctx.check("|mean fx| / (rho g pi R^2)", abs(f[window, 0].mean()), 0.01, 0.01, "%")
    ctx.check("particles inside the cylinder or the tank", state["inside"], 0, 0)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(t, f[:, 1], lw=0.8, label="fy")
    ax.axhline(1.0, color="k", lw=1, label="Archimedes")
    ax.axvspan(t[window][0], end, color="0.9", label="averaged")
    ax.set(xlabel="t [s]", ylabel="fy / (rho g pi R^2)", ylim=(0.8, 1.2), title=f"fixed submerged cylinder, l0 = {l0:g} m")
    ax.legend(fontsize=8)
    ctx.save(fig, "force")


# ============================================================ dam break: the front

MAX_SHIFT = 0.3  # T: the most the fitted time shift may be (the measured gate took a moment to open)


def fitted_shift(T, Z, measured):
    """The time shift s in [0, 2 MAX_SHIFT] (grid 0.001) that fits Z(T - s) to the measured
    (T, Z) by least squares, and the relative errors there."""
    shifts = np.arange(0.0, 2.0 * MAX_SHIFT + 1e-9, 0.001)
    rel = np.array([np.interp(measured[:, 0] - s, T, Z) / measured[:, 1] - 1.0 for s in shifts])
    best = int(np.argmin(np.sum(rel * rel, axis=1)))
    return float(shifts[best]), rel[best]


@case("dam_break", "Dam break: the surge front", "Martin & Moyce (1952), n^2 = 2: the front Z = z/a against T = t sqrt(2 g / a)")
def dam_break(ctx):
    """A column a wide and 2a high released at rest on a dry floor, at nu = 1e-6. The front (the
    foremost particle plus l0/2) against the measurement over 0.8 <= T <= 3, after the time shift
    fitted by least squares (at most 0.3 in T); no particle in the walls; the largest density.
    Convergence: the same at a/20, a/40, a/80, and how far the front moves between them."""
    data = ref.table("martin_moyce1952_n2_2.csv")
    measured = np.column_stack([data["T"], data["Z"]])
    measured = measured[(measured[:, 0] >= 0.8) & (measured[:, 0] <= 3.0)]
    levels = ctx.pick((20, 40, 80), (20,))
    fig, ax = plt.subplots(figsize=(5, 4))
    runs = []
    for n in levels:
        a = 0.1  # the example's column width [m]
        l0 = a / n
        sets = {"fluid.spacing": l0, "time.dt": 0.1 * l0, "output.every": 0.02}
        cfg = ctx.case("dam_break.toml", sets)
        g = gravity(cfg)
        scale = math.sqrt(2.0 * g / a)
        sets["time.end"] = round((measured[-1, 0] + 0.05) / scale, 4)
        T, Z, state = [], [], {"inside": 0, "rho": 0.0}

        def each_step(model):
            T.append(model.time * scale)
            Z.append((model.particles.x[:, 0].max() + 0.5 * l0) / a)
            state["rho"] = max(state["rho"], float(model.particles.rho.max()) / cfg.fluid.density)
            if model.step % 20 == 0:
                state["inside"] = max(state["inside"], particles_inside(model))

        ctx.simulate(f"a/{n}", "dam_break.toml", sets, each_step)
        T, Z = np.array(T), np.array(Z)
        shift, rel = fitted_shift(T, Z, measured)
        ctx.check(f"fitted time shift in T, a/{n}", shift, MAX_SHIFT, MAX_SHIFT)
        ctx.check(f"largest front error after the shift, 0.8 <= T <= 3, a/{n}", np.abs(rel).max(), 0.10, 0.10, "%")
        ctx.check(f"particles inside the walls, a/{n}", state["inside"], 0, 0)
        ctx.check(f"largest density / rho0 - 1, a/{n}", state["rho"] - 1.0, 0.15, 0.15, "%")
        runs.append((l0, T, Z, np.abs(rel).max()))
        ax.plot(T + shift, Z, lw=1, label=f"a/{n}, shifted by {shift:.3f}")
    ax.plot(data["T"], data["Z"], "ko", label="Martin & Moyce (1952)")
    ax.set(xlabel="T = t sqrt(2 g / a)", ylabel="Z = z / a", xlim=(0, 3.5), title="dam break, n^2 = 2")
    ax.legend(fontsize=8)
    ctx.save(fig, "front")
    if len(runs) == 3:
        ctx.converge("largest front error after the shift", [r[0] for r in runs], [r[3] for r in runs])
        grid = np.linspace(0.8 - MAX_SHIFT, measured[-1, 0], 200)
        fronts = [np.interp(grid, r[1], r[2]) for r in runs]
        moved = [float(np.abs(b - a).max()) for a, b in zip(fronts, fronts[1:])]
        ctx.converge("largest change of the front Z from the next coarser spacing", [r[0] for r in runs[1:]], moved)
        ctx.check("front change a/40 to a/80 over the change a/20 to a/40 (below 1: converging)", moved[1] / moved[0], 1.0, None)


# ============================================================ dam break against a wall: the pressure

@case("dam_break_impact", "Dam break against a wall: the wall pressure",
      "Buchner (2002), sensor P1 0.2 H up the far wall: p / (rho g H) against T = t sqrt(g / H)")
def dam_break_impact(ctx):
    """A column H = 0.6 m high and 2H wide, the far wall at 5.366 H, nu = 1e-6. The probe P1's
    pressure, as its running mean over 0.1 in T (one step's ISPH wall pressure swings by up to 0.4
    rho g H), against the measurement: the plateau over 3.5 <= T <= 5, and the time it first
    reaches half the measured plateau."""
    data = ref.table("buchner2002_p1.csv")
    Tm, Pm = data["T"], data["P"]
    n = 40
    sets = {"fluid.spacing": 0.6 / n, "time.dt": 5e-4, "output.every": 0.1}
    cfg = ctx.case("dam_break_impact.toml", sets)
    H, g, rho = 0.6, gravity(cfg), cfg.fluid.density
    scale = math.sqrt(g / H)
    sets["time.end"] = round(5.1 / scale, 4)
    probe = Probes(cfg.probe, cfg.fluid.spacing)
    T, P = [], []

    def each_step(model):
        T.append(model.time * scale)
        P.append(probe.sample(model.particles, model.c)[0][3] / (rho * g * H))

    ctx.simulate(f"H/{n}", "dam_break_impact.toml", sets, each_step)
    T, P = np.array(T), np.array(P)
    k = int(round(0.1 / (T[1] - T[0])))
    mean = np.convolve(P, np.ones(k) / k, mode="same")

    def plateau(t, p):
        return float(p[(t >= 3.5) & (t <= 5.0)].mean())

    def first_crossing(t, p, level):
        i = int(np.argmax(p >= level))
        if p[i] < level:
            return math.inf
        return float(t[i - 1] + (level - p[i - 1]) / (p[i] - p[i - 1]) * (t[i] - t[i - 1]))

    measured_plateau = plateau(Tm, Pm)
    half = 0.5 * measured_plateau
    ctx.check("|plateau / measured - 1|, 3.5 <= T <= 5", abs(plateau(T, mean) / measured_plateau - 1.0), 0.15, 0.15, "%")
    ctx.check("|first rise to half the plateau / measured - 1|",
              abs(first_crossing(T, mean, half) / first_crossing(Tm, Pm, half) - 1.0), 0.05, 0.05, "%")
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(T, P, color="0.8", lw=0.5, label="P1, each step")
    ax.plot(T, mean, lw=1.2, label="P1, running mean over 0.1")
    ax.plot(Tm, Pm, "k.", ms=3, label="Buchner (2002)")
    ax.set(xlabel="T = t sqrt(g / H)", ylabel="p / (rho g H)", xlim=(1.5, 5.1), ylim=(-0.3, 1.2),
           title=f"wall pressure 0.2 H up the far wall, H/{n}")
    ax.legend(fontsize=8)
    ctx.save(fig, "pressure")


# ============================================================ lid-driven cavity

@case("cavity", "Lid-driven cavity, Re = 100", "Ghia, Ghia & Shin (1982), Tables I and II: u on x = 0.5 and v on y = 0.5",
      minutes=10)
def cavity(ctx):
    """The unit square with its lid at 1 m/s, nu = 0.01: the centreline velocities (Shepard
    interpolation, averaged over 15-20 s every 0.25 s) against Ghia et al. at every table point
    at least r_e from the walls; the largest difference in lid speeds. Convergence at three
    spacings."""
    U, V = ref.table("ghia1982_re100_u.csv"), ref.table("ghia1982_re100_v.csv")
    levels = ctx.pick((32, 48, 64), (32,))
    fig, (au, av) = plt.subplots(1, 2, figsize=(8, 4))
    errors = []
    for n in levels:
        l0 = 1.0 / n
        sets = {"fluid.spacing": l0, "time.dt": 0.16 * l0, "time.end": 20.0, "output.every": 5.0}
        cfg = ctx.case("lid_driven_cavity.toml", sets)
        r_e = cfg.kernel.radius * l0
        keep_u = (U["y"] >= r_e) & (U["y"] <= 1.0 - r_e)
        keep_v = (V["x"] >= r_e) & (V["x"] <= 1.0 - r_e)
        yu, xv = np.linspace(0.0, 1.0, 101), np.linspace(0.0, 1.0, 101)
        points = np.concatenate([np.column_stack([np.full_like(yu, 0.5), yu]), np.column_stack([xv, np.full_like(xv, 0.5)])])
        probes = Probes([Probe(name=f"p{k}", type="point", position=tuple(p)) for k, p in enumerate(points)], l0)
        total, count = np.zeros((len(points), 2)), [0]

        def each_step(model):
            if model.time >= 15.0 - 1e-9 and model.step % every(0.25, sets["time.dt"]) == 0:
                total[:] += np.array([row[4:6] for row in probes.sample(model.particles, model.c)])
                count[0] += 1

        ctx.simulate(f"{n} x {n}", "lid_driven_cavity.toml", sets, each_step)
        lid = cfg.wall[1].motion.surface_velocity[0]
        mean = total / count[0] / lid
        u_line, v_line = mean[: len(yu), 0], mean[len(yu):, 1]
        du = np.abs(np.interp(U["y"][keep_u], yu, u_line) - U["u"][keep_u]).max()
        dv = np.abs(np.interp(V["x"][keep_v], xv, v_line) - V["v"][keep_v]).max()
        ctx.check(f"largest |u - u_Ghia| / lid speed on x = 0.5, {n} x {n}", du, 0.05, 0.05)
        ctx.check(f"largest |v - v_Ghia| / lid speed on y = 0.5, {n} x {n}", dv, 0.05, 0.05)
        errors.append(max(du, dv))
        au.plot(u_line, yu, lw=1, label=f"{n} x {n}")
        av.plot(xv, v_line, lw=1, label=f"{n} x {n}")
    au.plot(U["u"], U["y"], "ko", ms=4, label="Ghia et al.")
    av.plot(V["x"], V["v"], "ko", ms=4, label="Ghia et al.")
    au.set(xlabel="u / U", ylabel="y", title="x = 0.5")
    av.set(xlabel="x", ylabel="v / U", title="y = 0.5")
    au.legend(fontsize=8)
    ctx.save(fig, "centrelines")
    if len(levels) == 3:
        ctx.converge("largest centreline difference / lid speed", [1.0 / n for n in levels], errors)


# ============================================================ Couette and Poiseuille start-up

STARTUP = (0.05, 0.1, 0.2)  # nu t / L^2 of the start-up comparisons
STEADY = 0.8  # nu t / L^2 of the steady comparison (the transient left is below 0.04 %)
CHANNEL_CHECKED = 16  # L / l0 of the run held to the bounds, at both levels


def _channel(ctx, example, levels):
    fig, ax = plt.subplots(figsize=(5, 4))
    results = []
    for n in levels:
        l0 = 1.0 / n
        sets = {"fluid.spacing": l0, "time.dt": 1.28 * l0 * l0, "output.every": 0.5}
        cfg = ctx.case(example, sets)
        nu = cfg.fluid.viscosity
        bottom, top = cfg.wall[0].mesh, cfg.wall[1].mesh
        L = top.lower[1] - (bottom.lower[1] + bottom.size[1])
        sets["time.end"] = STEADY * L * L / nu
        if example == "couette.toml":
            U = cfg.wall[1].motion.surface_velocity[0]
            exact, scale = (lambda y, t: ref.couette(y, t, U, L, nu)), U
        else:
            F = cfg.physics.gravity[0]
            exact, scale = (lambda y, t: ref.poiseuille(y, t, F, L, nu)), F * L**2 / (8.0 * nu)
        times = [tau * L * L / nu for tau in STARTUP + (STEADY,)]
        errors, profiles = [], []

        def each_step(model):
            if any(abs(model.time - t) < 0.5 * sets["time.dt"] for t in times):
                P = model.particles
                t = math.inf if len(errors) == len(STARTUP) else model.time
                errors.append(float(np.abs(P.u[:, 0] - exact(P.x[:, 1], t)).max() / scale))
                profiles.append((model.time, P.x[:, 1].copy(), P.u[:, 0] / scale))

        ctx.simulate(f"L/{n}", example, sets, each_step)
        if n == CHANNEL_CHECKED:  # the others serve the convergence study
            for tau, e in zip(STARTUP, errors):
                ctx.check(f"largest |u - u_exact| / u_max at nu t / L^2 = {tau}, L/{n}", e, 0.02, 0.02, "%")
            ctx.check(f"largest |u - u_steady| / u_max at nu t / L^2 = {STEADY}, L/{n}", errors[-1], 0.01, 0.01, "%")
        results.append((l0, errors[: len(STARTUP)]))
        if n == CHANNEL_CHECKED:
            y = np.linspace(0.0, L, 101)
            for (t, yp, up), tau in zip(profiles, STARTUP + (STEADY,)):
                line, = ax.plot(exact(y, t) / scale, y / L, lw=1)
                ax.plot(up, yp / L, ".", ms=2, color=line.get_color(), label=f"nu t / L^2 = {tau}")
            ax.set(xlabel="u / u_max", ylabel="y / L", title=f"{example[:-5]} start-up, L/{n} (lines: exact)")
            ax.legend(fontsize=8)
    ctx.save(fig, "profiles")
    for (coarse_l0, coarse), (fine_l0, fine) in zip(results, results[1:]):
        ratio = max(f / c for f, c in zip(fine, coarse))
        ctx.check(f"largest start-up error ratio L/{1 / fine_l0:g} over L/{1 / coarse_l0:g} (below 1: converging)", ratio, 1.0, 1.0)
    return [(l0, max(e)) for l0, e in results]


@case("couette", "Couette start-up", "the Fourier series of the start-up of plane Couette flow")
def couette(ctx):
    """The upper plate set moving at t = 0 over a gap L = 1 m, nu = 0.1: the velocity of every
    particle against the series at three start-up times and at steady state, at L/16; each
    start-up error smaller there than at L/8."""
    _channel(ctx, "couette.toml", (8, 16))


@case("poiseuille", "Poiseuille start-up", "the Fourier series of the start-up of plane Poiseuille flow")
def poiseuille(ctx):
    """A body force drives the fluid between plates L = 1 m apart from rest, nu = 0.1: the
    velocity of every particle against the series at three start-up times and at steady state,
    at L/16; each start-up error smaller there than at L/8 (and at L/32 than at L/16).
    Convergence of the start-up error at L/8, L/16 and L/32."""
    results = _channel(ctx, "poiseuille.toml", ctx.pick((8, 16, 32), (8, 16)))
    if len(results) == 3:
        ctx.converge("largest start-up error / u_max", [r[0] for r in results], [r[1] for r in results])


# ============================================================ Taylor-Green vortex

@case("taylor_green", "Taylor-Green vortex, Re = 100", "u_max ~ exp(-8 pi^2 t / Re): the rate 0.7896 1/s")
def taylor_green(ctx):
    """The periodic vortex of wavelength 1 at Re = 100 for 1 s: the decay rate of the largest
    speed fitted over the run, against 8 pi^2 / Re."""
    l0 = ctx.pick(0.01, 0.02)
    sets = {"fluid.spacing": l0, "time.dt": 0.1 * l0}
    cfg = ctx.case("taylor_green.toml", sets)
    rate = ref.taylor_green_rate(cfg.fluid.viscosity)
    t, speed = [], []

    def each_step(model):
        t.append(model.time)
        speed.append(np.linalg.norm(model.particles.u, axis=1).max())

    ctx.simulate(f"l0 = {l0:g}", "taylor_green.toml", sets, each_step)
    t, speed = np.array(t), np.array(speed)
    fitted = -np.polyfit(t, np.log(speed), 1)[0]
    ctx.check("|decay rate / (8 pi^2 / Re) - 1|", abs(fitted / rate - 1.0), 0.03, 0.03, "%")
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.semilogy(t, speed / speed[0], label=f"igcbsph, l0 = {l0:g} (rate {fitted:.4f} 1/s)")
    ax.semilogy(t, np.exp(-rate * t), "k--", label=f"exp(-8 pi^2 t / Re) (rate {rate:.4f} 1/s)")
    ax.set(xlabel="t [s]", ylabel="u_max / u_max(0)", title="Taylor-Green vortex, Re = 100")
    ax.legend(fontsize=8)
    ctx.save(fig, "decay")


# ============================================================ standing wave

@case("standing_wave", "Standing wave", "linear theory: omega^2 = g k tanh(k H) for the first mode of the tank", minutes=8)
def standing_wave(ctx):
    """The first mode of a tank L = 1 m long with water H = 0.5 m deep, amplitude 1 cm, slip
    walls, nu = 1e-6, started with its linear velocity field, for 6 s (5 periods): the surface's
    cos(k x) part (the topmost particle of each column) every 0.05 s, fitted by least squares
    with A exp(-gamma t) sin(omega t + phi). Its omega against linear theory, and the amplitude
    the fit keeps after 5 periods (a wave at this viscosity keeps nearly all of it)."""
    l0 = ctx.pick(0.01, 0.02)
    sets = {"fluid.spacing": l0, "output.every": 0.5}
    cfg = ctx.case("standing_wave.toml", sets)
    (L, H), g = cfg.fluid.region[0].size, gravity(cfg)
    k = math.pi / L
    omega0 = ref.standing_wave_frequency(g, k, H)
    amplitude0 = 0.01  # m, the example's
    dt = cfg.time.dt
    t, a = [], []

    def each_step(model):
        if model.step % every(0.05, dt) == 0:
            x = model.particles.x
            col = np.floor(x[:, 0] / l0).astype(int)
            cols = np.unique(col)
            tops = np.array([x[col == c, 1].max() for c in cols])
            t.append(model.time)
            a.append(2.0 * np.mean((tops - tops.mean()) * np.cos(k * (cols + 0.5) * l0)))

    ctx.simulate(f"l0 = {l0:g}", "standing_wave.toml", sets, each_step)
    t, a = np.array(t), np.array(a)

    def wave(t, amp, gamma, omega, phase):
        return amp * np.exp(-gamma * t) * np.sin(omega * t + phase)

    (amp, gamma, omega, phase), _ = curve_fit(wave, t, a, p0=[amplitude0, 0.0, omega0, 0.0])
    kept = math.exp(-gamma * 5 * 2 * math.pi / omega)
    ctx.check("|omega / linear theory - 1|", abs(omega / omega0 - 1.0), 0.02, 0.02, "%")
    ctx.check("amplitude lost over 5 periods, 1 - A(5 T) / A(0)", max(1.0 - kept, 0.0), 0.2, 0.2, "%")
    ctx.check("amplitude gained over 5 periods, A(5 T) / A(0) - 1", max(kept - 1.0, 0.0), 0.02, 0.02, "%")
    ctx.check("|fitted start amplitude / 1 cm - 1|", abs(amp / amplitude0 - 1.0), 0.1, 0.1, "%")
    ctx.note(f"omega {omega:.4f} rad/s against {omega0:.4f}; {kept:.3f} of the amplitude after 5 periods.")
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, a * 100, ".", ms=3, label=f"igcbsph, l0 = {l0:g} m")
    fine = np.linspace(0.0, t[-1], 600)
    ax.plot(fine, wave(fine, amp, gamma, omega, phase) * 100, lw=1, label="fit A exp(-gamma t) sin(omega t + phi)")
    ax.plot(fine, amplitude0 * np.sin(omega0 * fine) * 100, "k--", lw=0.8, label="linear theory, no damping")
    ax.set(xlabel="t [s]", ylabel="cos(k x) part of the surface [cm]", title="standing wave, first mode")
    ax.legend(fontsize=7, loc="lower left")
    ctx.save(fig, "amplitude")


# ============================================================ elliptical drop

@case("elliptical_drop", "Elliptical drop", "Monaghan (1994): the semi-axes from the ODE of the free drop")
def elliptical_drop(ctx):
    """A circular drop of radius 1 m under u = A x, v = -A y (A = 100 1/s), no gravity, to
    t = 0.0076 s: the semi-major axis (the topmost and the lowest particle plus l0/2) against the
    ODE's."""
    l0 = ctx.pick(0.0125, 0.05)
    sets = {"fluid.spacing": l0, "time.dt": ctx.pick(2.5e-5, 5e-5)}  # the CFL limit at A = 100 1/s
    _, model = ctx.simulate(f"l0 = {l0:g}", "elliptical_drop.toml", sets)
    a, b = ref.elliptical_drop(model.time)
    x = model.particles.x
    top, bottom = x[:, 1].max() + 0.5 * l0, -x[:, 1].min() + 0.5 * l0
    ctx.check("|top / b - 1| (semi-major axis, top)", abs(top / b - 1.0), 0.02, 0.02, "%")
    ctx.check("|bottom / b - 1| (semi-major axis, bottom)", abs(bottom / b - 1.0), 0.02, 0.02, "%")
    fig, ax = plt.subplots(figsize=(4, 5))
    ax.plot(x[:, 0], x[:, 1], ".", ms=1, label=f"igcbsph, t = {model.time:.4f} s")
    s = np.linspace(0, 2 * np.pi, 200)
    ax.plot(a * np.cos(s), b * np.sin(s), "k-", lw=1, label="the ODE's ellipse")
    ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title=f"elliptical drop, l0 = {l0:g} m")
    ax.legend(fontsize=8, loc="upper right")
    ctx.save(fig, "shape")


# ============================================================ the paper's case

@case("cylinder_drop", "The paper's cylinder drop",
      "Archimedes: a disk of 800 kg/m^3 floats with 80 % of its area under the mean free surface", minutes=45)
def cylinder_drop(ctx):
    """The paper's case (examples/cylinder_drop.toml): the cylinder released with its lowest
    point on the still surface sinks, is pushed back up and settles. Over the last 2 s: its draft
    (the mean free surface less its lowest point) against Archimedes' draft, and the mean fluid
    force against its weight; no particle inside it. The mean free surface is the median, over the
    columns of width l0 between x = 0.1 and 0.7 m and more than 3 R from the cylinder's axis, of
    the topmost particle plus l0/2 (a lattice's surface), sampled every 0.05 s. Figures: its
    trajectory and forces, and the pressure at 0.5, 1, 1.5 and 2 s as in the paper's Fig. 3."""
    l0, dt, end, window = ctx.pick(0.005, 0.02), ctx.pick(5e-4, 1e-3), ctx.pick(10.0, 4.0), 2.0
    sets = {"fluid.spacing": l0, "time.dt": dt, "time.end": end, "output.every": 0.05}
    cfg = ctx.case("cylinder_drop.toml", sets)
    R, ratio = cfg.body[0].mesh.radius, cfg.body[0].density / cfg.fluid.density
    axis = cfg.body[0].mesh.center[0]
    columns = [x for x in np.arange(0.5 * l0, 0.8, l0) if 0.1 <= x <= 0.7 and abs(x - axis) > 3 * R]
    drafts, forces, state = [], [], {"inside": 0}

    def each_step(model):
        body = model.dynamic_bodies[0]
        if model.step % 50 == 0:
            state["inside"] = max(state["inside"], particles_inside(model))
        if model.time >= end - window - 1e-9:
            forces.append(model.forces[body.part][1] / (body.mass * gravity(cfg)))
            if model.step % every(0.05, dt) == 0:
                x, y = model.particles.x[:, 0], model.particles.x[:, 1]
                tops = [y[np.abs(x - c) < 0.5 * l0].max() for c in columns if np.any(np.abs(x - c) < 0.5 * l0)]
                drafts.append(np.median(tops) + 0.5 * l0 - (body.x[1] - R))

    ctx.simulate(f"l0 = {l0:g} (R = {R / l0:g} l0)", "cylinder_drop.toml", sets, each_step)
    archimedes = ref.floating_draft(R, ratio)
    ctx.check(f"|mean draft / Archimedes' draft - 1|, last {window:g} s", abs(np.mean(drafts) / archimedes - 1.0), 0.02, 0.02, "%")
    ctx.check(f"|mean fluid force / weight - 1|, last {window:g} s", abs(np.mean(forces) - 1.0), 0.02, 0.02, "%")
    ctx.check("particles inside the cylinder or the tank (every 50 steps)", state["inside"], 0, 0)
    ctx.note(f"Archimedes' draft {archimedes / R:.4f} R; measured {np.mean(drafts) / R:.4f} R over the last {window:g} s.")
    _run_figures(ctx, ctx.outcome.runs[-1].out, ("snapshots.png", "bodies.png", "body_forces.png"))


def _run_figures(ctx, out, names):
    """Figures `igcbsph plot` draws of a run, copied into the report's figures."""
    dest = ctx.work / "figures" / f"{ctx.outcome.name}-plot"
    make_figures(out, dest=dest)
    for name in names:
        if (dest / name).exists():
            target = f"{ctx.outcome.name}-{name}"
            shutil.move(dest / name, ctx.work / "figures" / target)
            ctx.outcome.figures.append(target)
    shutil.rmtree(dest, ignore_errors=True)


# ============================================================ neutral buoyancy

@case("neutral_buoyancy", "Neutrally buoyant cylinder",
      "a body of the water's density, held still and released under still water, stays where it is",
      known_failure="at r_e = 3.65 l0 the fluid holds the released cylinder just under its weight and it sinks "
                    "(README, Validation: the neutral cylinder)", failing=("largest displacement",))
def neutral_buoyancy(ctx):
    """The submerged cylinder of density 1000 kg/m^3, held for 0.5 s, then free: the largest
    displacement of its centroid and its largest rotation in the 2 s after release."""
    l0, dt = ctx.pick(0.005, 0.01), ctx.pick(5e-4, 1e-3)
    sets = {"fluid.spacing": l0, "time.dt": dt, "time.end": 2.5, "body.0.density": 1000.0, "output.every": 0.5}
    t, moved, turned = [], [], []

    def each_step(model):
        body = model.dynamic_bodies[0]
        t.append(model.time)
        moved.append(float(np.linalg.norm(body.x - body.props.centroid)) / l0)
        turned.append(math.degrees(abs(body.theta)))

    ctx.simulate(f"l0 = {l0:g}", "submerged_body.toml", sets, each_step)
    ctx.check("largest displacement / l0", max(moved), 0.1, 0.1)
    ctx.check("largest rotation [deg]", max(turned), 0.1, 0.1)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(t, moved, label="|x - x0| / l0")
    ax.plot(t, turned, label="|theta| [deg]")
    ax.axhline(0.1, color="k", lw=1, ls="--", label="bound")
    ax.set(xlabel="t [s]", title=f"neutrally buoyant cylinder, l0 = {l0:g} m (free from 0.5 s)")
    ax.legend(fontsize=8)
    ctx.save(fig, "motion")


# ============================================================ momentum balance

@case("momentum", "Momentum balance", "d(fluid + bodies momentum) = dt (weight - the force on the fixed walls), to round-off")
def momentum(ctx):
    """Every step of the paper's case (coarse, through the cylinder's entry) and of the sinking
    disk (coarse, through its landing, contacts active): the change of the fluid's and the bodies'
    momentum against dt times gravity less the force on the tank and the fluid's internal force,
    relative to the sum of the magnitudes the balance is made of."""
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for example, end, label in (("cylinder_drop.toml", ctx.pick(0.5, 0.2), "paper case"),
                                ("sinking_disk.toml", ctx.pick(1.5, 1.0), "sinking disk (contact)")):
        sets = {"fluid.spacing": 0.02, "time.dt": 1e-3, "time.end": end, "output.every": 0.1}
        cfg = ctx.case(example, sets)
        t, residual, touching = [], [], [0]

        def step(sim):
            change, expected, scale = audited_step(cfg, sim.model, sim.step)
            t.append(sim.model.time)
            residual.append(float(np.abs(change - expected).max() / scale))
            touching[0] += bool(sim.model.contact_forces)

        ctx.simulate(f"{label}, l0 = 0.02", example, sets, step=step)
        ctx.check(f"largest relative momentum residual of a step, {label}", max(residual), 1e-10, 1e-10)
        if example == "sinking_disk.toml":
            ctx.note(f"{label}: {touching[0]} of the {len(t)} steps audited had a contact active.")
            ctx.check(f"steps audited with a contact active, {label}: none (1) or some (0)", float(touching[0] == 0), 0, 0)
        ax.semilogy(t, np.maximum(residual, 1e-20), lw=0.8, label=label)
    ax.axhline(1e-10, color="k", ls="--", lw=1, label="bound")
    ax.set(xlabel="t [s]", ylabel="|residual| / scale", title="momentum balance per step, l0 = 0.02 m")
    ax.legend(fontsize=8)
    ctx.save(fig, "residual")


# ============================================================ contact

def _last(table, column, seconds):
    values = getattr(table, column)
    return values[table.time > table.time[-1] - seconds]


def _results(ctx):
    return read_results(ctx.outcome.runs[-1].out)


@case("dry_bounce", "Dry bounce", "a disk dropped from h0 rebounds to e^2 h0 and rests carried by the floor with m g")
def dry_bounce(ctx):
    """No fluid: a disk dropped 0.1 m onto the floor at e = 0.5 and 0.9. The first rebound's
    height against e^2 h0; at rest (the last 0.2 s) its speed and the floor's force against m g."""
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for e, end in ((0.5, 2.0), (0.9, 4.0)):
        sets = {"contact.restitution": e, "time.end": end}
        cfg, model = ctx.simulate(f"e = {e}", "dry_bounce.toml", sets)
        res = _results(ctx)
        disk, contact = res.bodies["disk"], res.contacts["disk / tank"]
        weight = model.dynamic_bodies[0].mass * gravity(cfg)
        onset = contact.step[0]
        y_on = disk.y[disk.step == onset - 1][0]
        h0 = cfg.body[0].mesh.center[1] - y_on
        breaks = np.flatnonzero(np.diff(contact.step) > 1)
        in_air = (disk.step > contact.step[breaks[0]]) & (disk.step < contact.step[breaks[0] + 1])
        h1 = disk.y[in_air].max() - y_on
        ctx.check(f"|first rebound / (e^2 h0) - 1|, e = {e}", abs(h1 / (e * e * h0) - 1.0), 0.05, 0.05, "%")
        ctx.check(f"largest speed at rest [m/s], last 0.2 s, e = {e}",
                  np.hypot(_last(disk, "vx", 0.2), _last(disk, "vy", 0.2)).max(), 1e-5, 1e-5)
        ctx.check(f"largest |floor force / m g - 1| at rest, e = {e}", np.abs(_last(contact, "fy", 0.2) / weight - 1.0).max(), 0.005, 0.005, "%")
        ax.plot(disk.time, (disk.y - y_on) / h0, lw=1, label=f"e = {e}")
        ax.axhline(e * e, color=ax.lines[-1].get_color(), ls="--", lw=0.8)
    ax.set(xlabel="t [s]", ylabel="height above contact / h0", title="dry bounce (dashed: e^2)")
    ax.legend(fontsize=8)
    ctx.save(fig, "height")


@case("dry_friction", "Dry friction", "Coulomb: a box sliding on the floor slows at mu g and stops after v0^2 / (2 mu g)")
def dry_friction(ctx):
    """No fluid: a box launched at 1 m/s along the floor, mu = 0.3. Its deceleration while it
    slides (0.9 to 0.1 v0), the mean friction force, and its stopping distance."""
    cfg, model = ctx.simulate("mu = 0.3", "dry_friction.toml", {})
    res = _results(ctx)
    box, contact = res.bodies["box"], res.contacts["box / tank"]
    g, mu, v0 = gravity(cfg), cfg.contact.friction, cfg.body[0].velocity[0]
    sliding = (box.vx < 0.9 * v0) & (box.vx > 0.1 * v0)
    slope = np.polyfit(box.time[sliding], box.vx[sliding], 1)[0]
    ctx.check("|deceleration / (mu g) - 1|", abs(-slope / (mu * g) - 1.0), 0.05, 0.05, "%")
    on = np.isin(contact.step, box.step[sliding])
    ctx.check("|mean friction / (mu m g) - 1|", abs(-contact.fx[on].mean() / (mu * model.dynamic_bodies[0].mass * g) - 1.0), 0.05, 0.05, "%")
    x0 = cfg.body[0].mesh.lower[0] + 0.5 * cfg.body[0].mesh.size[0]
    ctx.check("|stopping distance / (v0^2 / (2 mu g)) - 1|", abs((box.x[-1] - x0) / (v0 * v0 / (2 * mu * g)) - 1.0), 0.05, 0.05, "%")
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(box.time, box.vx, label="box")
    ax.plot(box.time, np.maximum(v0 - mu * g * (box.time - box.time[sliding][0]) - (v0 - box.vx[sliding][0]), 0.0), "k--", lw=1, label="slope mu g")
    ax.set(xlabel="t [s]", ylabel="vx [m/s]", title="dry friction, mu = 0.3")
    ax.legend(fontsize=8)
    ctx.save(fig, "speed")


@case("dry_stack", "Dry stack", "two boxes at rest: the floor carries 2 m g, the lower box m g from the upper")
def dry_stack(ctx):
    """No fluid: two equal boxes stacked on the floor, 3 s. From 1 s: the floor's and the
    between-boxes contact forces against 2 m g and m g, and how far either box moves."""
    cfg, model = ctx.simulate("two boxes", "dry_stack.toml", {})
    res = _results(ctx)
    weight = model.dynamic_bodies[0].mass * gravity(cfg)
    floor, between = res.contacts["lower / tank"], res.contacts["lower / upper"]
    settled = res.bodies["lower"].time[-1] - 1.0
    ctx.check("largest |floor force / (2 m g) - 1| from 1 s", np.abs(_last(floor, "fy", settled) / (2 * weight) - 1.0).max(), 0.005, 0.005, "%")
    ctx.check("largest |force between the boxes / (m g) - 1| from 1 s", np.abs(-_last(between, "fy", settled) / weight - 1.0).max(), 0.005, 0.005, "%")
    drift = max(max(np.ptp(_last(res.bodies[n], "x", settled)), np.ptp(_last(res.bodies[n], "y", settled))) for n in ("lower", "upper"))
    ctx.check("largest movement of either box from 1 s [m]", drift, 1e-7, 1e-7)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(floor.time, floor.fy / weight, label="floor on the lower box")
    ax.plot(between.time, -between.fy / weight, label="upper box on the lower")
    ax.set(xlabel="t [s]", ylabel="force / (m g)", ylim=(0, 3), title="dry stack")
    ax.legend(fontsize=8)
    ctx.save(fig, "forces")


@case("sinking_disk", "Sinking disk", "a disk of 2000 kg/m^3 rests on the floor with (rho_b - rho_w) g A")
def sinking_disk(ctx):
    """A disk of 2000 kg/m^3 released under water at 0.2 s sinks and lands. Over
    the last second (to 2.5 s; 2 s at the quick level): the floor's contact force against its
    weight less its buoyancy, how far it moves; no particle inside it at the end."""
    # the full spacing at both levels: at l0 = 0.01 (R = 5 l0) the resting disk starts to roll
    # once round-off has broken the case's symmetry
    l0, dt = 0.005, 5e-4
    sets = {"fluid.spacing": l0, "time.dt": dt, "time.end": ctx.pick(2.5, 2.0)}
    cfg, model = ctx.simulate(f"l0 = {l0:g}", "sinking_disk.toml", sets)
    res = _results(ctx)
    disk, contact = res.bodies["disk"], res.contacts["disk / tank"]
    area = model.dynamic_bodies[0].mass / cfg.body[0].density
    expected = (cfg.body[0].density - cfg.fluid.density) * gravity(cfg) * area
    last_second = contact.time > contact.time[-1] - 1.0
    ctx.check("|mean floor force over the last second / ((rho_b - rho_w) g A) - 1|", abs(contact.fy[last_second].mean() / expected - 1.0), 0.02, 0.02, "%")
    moved = np.hypot(np.ptp(_last(disk, "x", 1.0)), np.ptp(_last(disk, "y", 1.0))) / l0
    ctx.check("movement over the last second / l0", moved, 0.25, 0.25)
    ctx.check("particles inside the disk or the tank at the end", particles_inside(model), 0, 0)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(contact.time, contact.fy / expected, lw=0.8, label="floor on the disk")
    ax.axhline(1.0, color="k", lw=1, label="(rho_b - rho_w) g A")
    ax.set(xlabel="t [s]", ylabel="force / ((rho_b - rho_w) g A)", ylim=(0, 3), title=f"sinking disk, l0 = {l0:g} m")
    ax.legend(fontsize=8)
    ctx.save(fig, "force")


def _half_width(spec):
    """The largest horizontal reach of a body's mesh from its centroid, whatever its angle."""
    return spec.mesh.radius if spec.mesh.type == "disk" else 0.5 * math.hypot(*spec.mesh.size)


def _draft_ratio(spec, level, y, theta, rho_w):
    """Draft over Archimedes' for a floating disk or box at centroid height y and angle theta under
    the free surface at level: for a box, the depth of the water line along its own axis, which
    times its width is the area under water while the line crosses both sides."""
    if spec.mesh.type == "disk":
        return np.mean(level - (y - spec.mesh.radius)) / ref.floating_draft(spec.mesh.radius, spec.density / rho_w)
    height = spec.mesh.size[1]
    return np.mean(0.5 * height + (level - y) / np.cos(theta)) / (spec.density / rho_w * height)


@case("three_bodies", "Three bodies", "Archimedes' drafts for the two that float; (rho_b - rho_w) g A on the floor for the heavy one",
      minutes=30, quick=False)
def three_bodies(ctx):
    """A disk of 500 kg/m^3, a box of 800 and a disk of 1500 dropped at staggered times into one
    tank (examples/three_bodies.toml) float, collide and sink, at the example's own resolution.
    The drops set the tank's first sloshing mode going (period T1 = 2 pi / omega, omega^2 =
    g k tanh(k H), k = pi / L), which the viscosity damps over tens of seconds; the floating
    bodies ride it to the end. So the drafts are averaged over the last two periods T1, where
    the mode's heave cancels from the mean (over one second it does not), against Archimedes',
    with the mean free surface from the columns more than 0.05 m clear of every body; rest is
    the position averaged over one period, which must move less than l0 from the period
    before (the bodies ride the sloshing and do not drift). Also: the floor's force on the heavy
    disk over the last second against its weight less its buoyancy, every body touching another
    at some step, and the momentum balance at every step."""
    cfg = ctx.case("three_bodies.toml", {})
    l0, dt, end, rho_w, g = cfg.fluid.spacing, cfg.time.dt, cfg.time.end, cfg.fluid.density, gravity(cfg)
    length, depth = cfg.fluid.region[0].size
    period = 2.0 * math.pi / ref.standing_wave_frequency(g, math.pi / length, depth)
    span = 2.0 * period
    columns = [x for x in np.arange(0.5 * l0, length, l0) if 0.05 <= x <= length - 0.05]
    reach = {spec.name: _half_width(spec) + 0.05 for spec in cfg.body}
    levels, residual = [], []

    def step(sim):
        change, expected, scale = audited_step(cfg, sim.model, sim.step)
        residual.append(float(np.abs(change - expected).max() / scale))
        model = sim.model
        if model.time >= end - span - 1e-9 and model.step % every(0.05, dt) == 0:
            x, y = model.particles.x[:, 0], model.particles.x[:, 1]
            clear = [c for c in columns if all(abs(c - b.x[0]) > reach[b.name] for b in model.dynamic_bodies)]
            tops = [y[np.abs(x - c) < 0.5 * l0].max() for c in clear if np.any(np.abs(x - c) < 0.5 * l0)]
            levels.append((model.time, np.median(tops) + 0.5 * l0))

    _, model = ctx.simulate(f"l0 = {l0:g}", "three_bodies.toml", {}, step=step)
    res = _results(ctx)
    t_level, level = np.array(levels).T
    for spec in cfg.body:
        b = res.bodies[spec.name]
        last, before = b.time > b.time[-1] - period, (b.time > b.time[-1] - 2 * period) & (b.time <= b.time[-1] - period)
        drift = math.hypot(b.x[last].mean() - b.x[before].mean(), b.y[last].mean() - b.y[before].mean()) / l0
        ctx.check(f"drift of the position averaged over a period T1, over the last one / l0, {spec.name}", drift, 1.0, 1.0)
        if spec.density < rho_w:
            ratio = _draft_ratio(spec, level, np.interp(t_level, b.time, b.y), np.interp(t_level, b.time, b.theta), rho_w)
            ctx.check(f"|mean draft / Archimedes' draft - 1|, last two periods T1, {spec.name}", abs(ratio - 1.0), 0.02, 0.02, "%")
        else:
            body = next(x for x in model.dynamic_bodies if x.name == spec.name)
            expected = (spec.density - rho_w) * g * body.mass / spec.density
            contact = res.contacts[f"{spec.name} / tank"]
            on = contact.time > contact.time[-1] - 1.0
            ctx.check(f"|mean floor force over the last second / ((rho_b - rho_w) g A) - 1|, {spec.name}",
                      abs(contact.fy[on].mean() / expected - 1.0), 0.02, 0.02, "%")
    names = {spec.name for spec in cfg.body}
    touched = set().union(*(pair for pair in (set(key.split(" / ")) for key in res.contacts) if pair <= names))
    ctx.check("bodies that never touched another body", len(names - touched), 0, 0)
    ctx.note(f"T1 = {period:.3f} s; the drafts from {len(levels)} levels over the last {span:.2f} s")
    ctx.check("largest relative momentum residual of a step", max(residual), 1e-10, 1e-10)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for name, b in res.bodies.items():
        ax.plot(b.time, b.y, lw=1, label=name)
    ax.plot(t_level, level, "k.", ms=2, label="mean free surface")
    ax.set(xlabel="t [s]", ylabel="y [m] (centroids)", title=f"three bodies, l0 = {l0:g} m")
    ax.legend(fontsize=8)
    ctx.save(fig, "heights")
    _run_figures(ctx, ctx.outcome.runs[-1].out, ("snapshots.png", "contacts.png"))
