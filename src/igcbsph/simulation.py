"""The driver: builds the model from the case, runs it to the end time, and calls the writers."""

import copy
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .boundary import assemble, bodies_from_config, covered, walls_from_config
from .errors import CaseError, RunFailure
from .model import Model, constants_from
from .output import CsvLog, SnapshotSeries, particle_cells, write_json
from .particles import from_regions
from .relax import free_surface_of_lattice, relax
from .schema import to_dict


def build_model(cfg) -> Model:
    """Particles on their lattice, walls and bodies as integration points, and the model."""
    c = constants_from(cfg)
    particles = from_regions(cfg.fluid.region, cfg.fluid.spacing, cfg.fluid.density)
    check_inside_domain(particles.x, cfg, "at set-up")
    parts = walls_from_config(cfg, c.l0, c.r_e)
    body_parts, bodies = bodies_from_config(cfg, c.l0, c.r_e, len(parts))
    parts += body_parts
    removed = 0
    lattice_x, lattice_m = particles.x, particles.m
    if parts:
        hit = covered(particles.x, parts, c.l0)
        removed = int(hit.sum())
        particles = particles.subset(~hit)
        if particles.n == 0:
            raise CaseError("every fluid particle lies inside a wall or body: check fluid.region against them")
    boundary = assemble(parts, c.r_e) if parts else None
    if boundary is not None and bodies:
        from .boundary import overlapping

        pair = overlapping(boundary)
        if pair:
            raise CaseError(f"body '{pair[0]}' overlaps '{pair[1]}' at the start")
    model = Model(particles, c, cfg.poisson, boundary, cfg.igcb, bodies, cfg.coupling)
    if boundary is not None and cfg.fluid.relaxation_steps > 0 and removed > 0:
        frozen = free_surface_of_lattice(lattice_x, lattice_m, boundary, c)[~hit]
        relax(model, frozen, cfg.fluid.relaxation_steps)
    model.removed_at_setup = removed
    return model


def check_inside_domain(x, cfg, when):
    lo = np.array(cfg.domain.lower)
    hi = np.array(cfg.domain.upper)
    out = np.any((x < lo) | (x > hi), axis=1)
    if out.any():
        k = int(np.argmax(out))
        msg = (f"particle {k} at ({x[k, 0]:.4g}, {x[k, 1]:.4g}) is outside the domain "
               f"({lo[0]:g}, {lo[1]:g})-({hi[0]:g}, {hi[1]:g})")
        if when == "at set-up":
            raise CaseError(f"fluid.region: {msg} at set-up")
        raise RunFailure(msg)


def time_step_limits(cfg, model) -> dict:
    """CFL and viscous limits of dt (Cummins & Rudman 1999; Morris et al. 1997)."""
    c = model.c
    u = cfg.time.velocity_scale
    if u == 0.0:
        x = model.particles.x
        depth = float(x[:, 1].max() - x[:, 1].min()) if len(x) else 0.0
        u = max(float(np.abs(model.particles.u).max(initial=0.0)) * math.sqrt(2), math.sqrt(2 * np.linalg.norm(c.g) * depth))
    cfl = 0.25 * c.h / u if u > 0 else math.inf
    visc = 0.125 * c.h**2 / c.nu if c.nu > 0 else math.inf
    return {"velocity_scale": u, "cfl": cfl, "viscous": visc}


@dataclass
class RunStats:
    steps: int = 0
    wall_time: float = 0.0
    phases: dict = field(default_factory=dict)
    poisson_iterations: list = field(default_factory=list)


class Writers:
    """Everything a run leaves in OUT: snapshots (.pvd/.vtu) and per-step tables (.csv)."""

    def __init__(self, out: Path, model: Model):
        self.out = out
        self.particles = SnapshotSeries(out, "particles")
        B = model.boundary
        self.wall_parts = [k for k, p in enumerate(B.parts) if k not in {b.part for b in model.all_bodies}] if B else []
        self.body_list = model.all_bodies
        self.walls = SnapshotSeries(out, "walls") if self.wall_parts else None
        self.bodies = SnapshotSeries(out, "bodies") if self.body_list else None
        self.walls_csv = CsvLog(out / "walls.csv", ["step", "time", "wall", "fx", "fy", "torque"]) if self.wall_parts else None
        self.bodies_csv = (
            CsvLog(out / "bodies.csv", ["step", "time", "body", "x", "y", "theta", "vx", "vy", "omega", "fx", "fy", "torque"])
            if self.body_list
            else None
        )

    def snapshot(self, model, particles, t):
        P = particles
        self.particles.write(
            t, P.x, particle_cells(P.n),
            point_data={
                "pressure": P.p.astype(np.float64),
                "velocity": P.u.astype(np.float64),
                "density": P.rho.astype(np.float64),
                "mass": P.m.astype(np.float64),
                "free_surface": P.surface.astype(np.float64),
            },
        )
        if self.walls:
            self._meshes(self.walls, model, self.wall_parts, t)
        if self.bodies:
            self._meshes(self.bodies, model, [b.part for b in self.body_list], t)

    def _meshes(self, series, model, part_ids, t):
        """The cells of the given parts where they are now, with the integration-point pressure."""
        from .motion import place

        B = model.boundary
        p_wall = getattr(model, "p_wall", np.zeros(B.size))
        pts, cells, pressure = [], [], []
        offset = 0
        for k in part_ids:
            part = B.parts[k]
            pts.append(place(part.mesh.points, part.ref0, part.state))
            cp = np.zeros(len(part.mesh.cells))
            cnt = np.zeros(len(part.mesh.cells))
            np.add.at(cp, B.cell[part.ips], p_wall[part.ips])
            np.add.at(cnt, B.cell[part.ips], 1.0)
            cells.append(("quad" if part.mesh.cell_type == "quad" else "triangle", part.mesh.cells + offset))
            pressure.append(np.where(cnt > 0, cp / np.maximum(cnt, 1), 0.0))
            offset += len(part.mesh.points)
        series.write(t, np.concatenate(pts), cells, cell_data={"pressure": pressure})

    def rows(self, model):
        """One row per wall and per body for the step just taken."""
        k, t = model.step, model.time
        for w in self.wall_parts:
            fx, fy, tq = model.forces[w]
            self.walls_csv.row([k, t, model.boundary.parts[w].name, fx, fy, tq])
        for b in self.body_list:
            fx, fy, tq = model.forces[b.part]
            s = model.boundary.parts[b.part].state
            x = b.props.centroid + s.c
            self.bodies_csv.row([k, t, b.name, x[0], x[1], s.theta, s.v[0], s.v[1], s.omega, fx, fy, tq])

    def flush(self):
        for log in (self.walls_csv, self.bodies_csv):
            if log:
                log.flush()


class Simulation:
    """Runs a model to cfg.time.end, writing a snapshot every cfg.output.every seconds."""

    def __init__(self, cfg, out: Path, quiet=False, stream=sys.stdout):
        self.cfg = cfg
        self.out = Path(out)
        self.quiet = quiet
        self.stream = stream
        self.model = build_model(cfg)
        self.stats = RunStats()

    def run(self):
        cfg, model = self.cfg, self.model
        dt = cfg.time.dt
        n_steps = int(round(cfg.time.end / dt))
        every = max(int(round(cfg.output.every / dt)), 1)
        writers = Writers(self.out, model)
        writers.snapshot(model, model.particles, 0.0)
        last_good, last_good_t = copy.deepcopy(model.particles), model.time
        status, failure = "completed", None
        t_start = t_print = time.perf_counter()
        k = 0
        try:
            while model.step < n_steps:
                k = model.step + 1
                report = model.advance(dt)
                self._record(report)
                self._guard(model)
                writers.rows(model)
                last_good, last_good_t = copy.deepcopy(model.particles), model.time
                if k % every == 0 or k == n_steps:
                    writers.snapshot(model, model.particles, model.time)
                    writers.flush()
                now = time.perf_counter()
                if not self.quiet and (now - t_print > 2.0 or k == n_steps):
                    t_print = now
                    rate = k / (now - t_start)
                    self.stream.write(
                        f"step {k}/{n_steps}  t = {model.time:.4g} s  {rate:.1f} steps/s  "
                        f"left {(n_steps - k) / rate:.0f} s  poisson {report.poisson.iterations} it\n"
                    )
                    self.stream.flush()
        except RunFailure as exc:
            status = "failed"
            failure = f"step {k} (t = {k * dt:.6g} s): {exc}"
            if writers.particles.entries[-1][0] != last_good_t:
                writers.particles.write(last_good_t, last_good.x, particle_cells(last_good.n),
                                        point_data={"pressure": last_good.p, "velocity": last_good.u,
                                                    "density": last_good.rho, "mass": last_good.m,
                                                    "free_surface": last_good.surface.astype(np.float64)})
        finally:
            writers.flush()
            self.stats.wall_time = time.perf_counter() - t_start
            self.stats.steps = model.step
            self.write_run_json(status, failure)
        if failure:
            raise RunFailure(failure)
        return self.stats

    def _record(self, report):
        for name, v in report.phases.items():
            self.stats.phases[name] = self.stats.phases.get(name, 0.0) + v
        self.stats.poisson_iterations.append(report.poisson.iterations)

    def _guard(self, model):
        P = model.particles
        for name in ("x", "u", "p"):
            a = getattr(P, name)
            if not np.all(np.isfinite(a)):
                bad = int(np.argmax(~np.isfinite(a).reshape(len(a), -1).all(axis=1)))
                raise RunFailure(f"non-finite {name} at particle {bad}")
        check_inside_domain(P.x, self.cfg, "")

    def write_run_json(self, status, failure):
        it = np.array(self.stats.poisson_iterations, dtype=np.int64)
        model = self.model
        write_json(
            self.out / "run.json",
            {
                "igcbsph": __version__,
                "status": status,
                "failure": failure,
                "case": to_dict(self.cfg),
                "particles": int(model.particles.n),
                "removed_at_setup": int(model.removed_at_setup),
                "integration_points": int(model.boundary.size) if model.boundary else 0,
                "bodies": [
                    {"name": b.name, "area": b.props.area, "mass": b.mass, "centroid": b.props.centroid.tolist(),
                     "inertia": b.props.inertia}
                    for b in model.all_bodies
                ],
                "steps": int(self.stats.steps),
                "time": float(model.time),
                "wall_time": float(self.stats.wall_time),
                "phases": {name: float(v) for name, v in self.stats.phases.items()},
                "poisson_iterations": {
                    "total": int(it.sum()),
                    "mean": float(it.mean()) if len(it) else 0.0,
                    "max": int(it.max()) if len(it) else 0,
                    "last": int(it[-1]) if len(it) else 0,
                },
                "dt_limits": time_step_limits(self.cfg, model),
            },
        )
