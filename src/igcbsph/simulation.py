"""The driver: builds the model from the case, runs it to the end time, and calls the writers."""

import copy
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .errors import CaseError, RunFailure
from .model import Model, constants_from
from .output import SnapshotSeries, particle_cells, write_json
from .particles import from_regions
from .boundary import assemble, covered, walls_from_config
from .schema import to_dict


def build_model(cfg) -> Model:
    c = constants_from(cfg)
    particles = from_regions(cfg.fluid.region, cfg.fluid.spacing, cfg.fluid.density)
    check_inside_domain(particles.x, cfg, "at set-up")
    parts = walls_from_config(cfg, particles.x, c.l0, c.r_e)
    removed = 0
    if parts:
        hit = covered(particles.x, parts, c.l0)
        removed = int(hit.sum())
        particles = particles.subset(~hit)
        if particles.n == 0:
            raise CaseError("every fluid particle lies inside a wall: check fluid.region against the walls")
    boundary = assemble(parts, c.r_e) if parts else None
    model = Model(particles, c, cfg.poisson, boundary, cfg.igcb)
    model.removed_at_setup = removed
    return model


def check_inside_domain(x, cfg, when):
    lo = np.array(cfg.domain.lower)
    hi = np.array(cfg.domain.upper)
    out = np.any((x < lo) | (x > hi), axis=1)
    if out.any():
        k = int(np.argmax(out))
        msg = f"particle {k} at ({x[k, 0]:.4g}, {x[k, 1]:.4g}) is outside the domain {tuple(lo)}-{tuple(hi)} {when}"
        raise (CaseError if when == "at set-up" else RunFailure)(msg)


@dataclass
class RunStats:
    steps: int = 0
    wall_time: float = 0.0
    phases: dict = field(default_factory=dict)
    poisson_iterations: list = field(default_factory=list)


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


class Simulation:
    """Runs a model to cfg.time.end, writing a snapshot every cfg.output.every seconds."""

    def __init__(self, cfg, out: Path, quiet=False, stream=sys.stdout):
        self.cfg = cfg
        self.out = Path(out)
        self.quiet = quiet
        self.stream = stream
        self.model = build_model(cfg)
        self.stats = RunStats()

    def snapshot(self, series, particles, t):
        P = particles
        series.write(
            t,
            P.x,
            particle_cells(P.n),
            point_data={
                "pressure": P.p.astype(np.float64),
                "velocity": P.u.astype(np.float64),
                "density": P.rho.astype(np.float64),
                "mass": P.m.astype(np.float64),
                "free_surface": P.surface.astype(np.float64),
            },
        )

    def run(self):
        cfg, model = self.cfg, self.model
        dt = cfg.time.dt
        n_steps = int(round(cfg.time.end / dt))
        every = max(int(round(cfg.output.every / dt)), 1)
        series = SnapshotSeries(self.out, "particles")
        self.snapshot(series, model.particles, 0.0)
        last_good, last_good_t = copy.deepcopy(model.particles), model.time
        status, failure = "completed", None
        t_start = t_print = time.perf_counter()
        try:
            while model.step < n_steps:
                k = model.step + 1
                report = model.advance(dt)
                self._record(report)
                self._guard(model)
                last_good, last_good_t = copy.deepcopy(model.particles), model.time
                if k % every == 0 or k == n_steps:
                    self.snapshot(series, model.particles, model.time)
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
            if series.entries[-1][0] != last_good_t:
                self.snapshot(series, last_good, last_good_t)  # the last good state stays on disk
        finally:
            self.stats.wall_time = time.perf_counter() - t_start
            self.stats.steps = model.step
            self.write_run_json(status, failure)
        if failure:
            raise RunFailure(failure)
        return self.stats

    def _record(self, report):
        for k, v in report.phases.items():
            self.stats.phases[k] = self.stats.phases.get(k, 0.0) + v
        self.stats.poisson_iterations.append(report.poisson.iterations)

    def _guard(self, model):
        P = model.particles
        for name in ("x", "u", "p"):
            a = getattr(P, name)
            if not np.all(np.isfinite(a)):
                k = int(np.argmax(~np.isfinite(a).reshape(len(a), -1).all(axis=1)))
                raise RunFailure(f"non-finite {name} at particle {k}")
        check_inside_domain(P.x, self.cfg, "")

    def write_run_json(self, status, failure):
        it = np.array(self.stats.poisson_iterations, dtype=np.int64)
        limits = time_step_limits(self.cfg, self.model)
        write_json(
            self.out / "run.json",
            {
                "igcbsph": __version__,
                "status": status,
                "failure": failure,
                "case": to_dict(self.cfg),
                "particles": int(self.model.particles.n),
                "steps": int(self.stats.steps),
                "time": float(self.model.time),
                "wall_time": float(self.stats.wall_time),
                "phases": {k: float(v) for k, v in self.stats.phases.items()},
                "poisson_iterations": {
                    "total": int(it.sum()),
                    "mean": float(it.mean()) if len(it) else 0.0,
                    "max": int(it.max()) if len(it) else 0,
                    "last": int(it[-1]) if len(it) else 0,
                },
                "dt_limits": limits,
            },
        )
