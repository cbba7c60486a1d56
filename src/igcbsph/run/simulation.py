"""The driver: builds the model from the case, runs it to the end time, and calls the writers."""

import copy
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..config.schema import to_dict
from ..errors import CaseError, RunFailure
from ..setup.build import build_model
from ..setup.checks import (
    check_contact_gaps,
    check_inside_domain,
    check_time_step,
    check_wall_condition,
    time_step_limits,
)
from . import checkpoint
from .output import prepare_out, write_json
from .probes import Probes
from .progress import Progress, RunLog
from .writers import Writers


@dataclass
class RunStats:
    steps: int = 0
    wall_time: float = 0.0
    phases: dict = field(default_factory=dict)
    poisson_iterations: list = field(default_factory=list)
    status: str = "running"
    internal_force_max: float = 0.0  # largest |sum of the fluid's non-pairwise forces| of a step [N/m]
    internal_torque_max: float = 0.0  # largest moment of a step the bodies do not take, coupling.torque [N]


class StopRequests:
    """SIGINT and SIGTERM during a run ask it to stop after the step (a second one stops now)."""

    def __init__(self):
        self.signal = None
        self.saved = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self.saved[sig] = signal.signal(sig, self._handler)
            except ValueError:  # not the main thread: leave the handlers alone
                pass
        return self

    def _handler(self, sig, frame):
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = sig

    def __exit__(self, *exc):
        for sig, old in self.saved.items():
            signal.signal(sig, old)


class Simulation:
    """Runs a model to case.time.end, writing a snapshot every case.output.every seconds and a
    checkpoint every case.output.checkpoint steps into `out` (default: out/CASE_NAME).

    run() takes every step; step() takes one, for scripts that look at the model in between
    (`.model`), and writes what run() would. resume=True continues from out's checkpoint;
    overwrite=True replaces the results of an earlier run there (else they are an error).
    """

    def __init__(self, case, out=None, quiet=False, stream=sys.stdout, resume=False, max_wall_time=None, overwrite=False):
        self.cfg = case
        self.out = Path(out) if out is not None else Path("out") / case.case.name
        if not resume:
            prepare_out(self.out, overwrite)
        elif not self.out.is_dir():
            raise CaseError(f"{self.out}: no such output folder to resume")
        self.quiet = quiet
        self.stream = stream
        self.resumed = resume
        self.max_wall_time = max_wall_time
        self.stop_signal = None
        self.log = RunLog(self.out / "log.txt", append=resume, stream=sys.stderr)
        self.log.header(__version__, case, resumed=resume)
        try:
            self._set_up(resume)
        except CaseError as exc:
            self.log.error(str(exc))
            raise
        self.max_speed = case.guard.max_speed or 10.0 * self.limits["velocity_scale"]
        self.probes = Probes(case.probe, case.fluid.spacing) if case.probe else None
        self.cfl_warned = False
        self.n_steps = int(round(case.time.end / case.time.dt))
        self.writers = None
        self.finished = False

    def _set_up(self, resume):
        """The model, and either the checkpoint's state or the checks of a fresh start."""
        cfg = self.cfg
        self.model = build_model(cfg, relaxation=not resume)
        self.stats = RunStats()
        if resume:
            path = self.out / checkpoint.NAME
            data = checkpoint.read(path)
            checkpoint.check_case(data, to_dict(cfg), path)
            extra = checkpoint.restore(self.model, data)
            self.limits = extra["dt_limits"]
            self.stats = RunStats(extra["steps"], extra["wall_time"], extra["phases"], extra["poisson_iterations"])
            self.log.info(f"resumed from {path.name} at step {self.model.step} (t = {self.model.time:.6g} s)")
        else:
            self.limits = time_step_limits(cfg, self.model)
            check_time_step(cfg, self.limits, self.log)
            check_wall_condition(cfg, self.log)
            check_contact_gaps(self.model, cfg.time.dt, self.log)
            if self.model.removed_at_setup:
                self.log.info(f"{self.model.removed_at_setup} particles inside a body or inside or within l0/2 of a wall removed at set-up")

    def _open(self):
        """The writers, and for a fresh run the state at t = 0: once, before the first step."""
        if self.writers is not None:
            return
        model = self.model
        self.writers = Writers(self.out, model, self.probes, resume=(model.step, model.time) if self.resumed else None)
        if not self.resumed:
            self.writers.snapshot(model, model.particles, 0.0)
            self.writers.probe_rows(model)
            self._checkpoint(self.writers)
        self.last_good, self.last_good_t = copy.deepcopy(model.particles), model.time
        self.progress = Progress(self.stream, self.n_steps, model.step, quiet=self.quiet, log=self.log)
        self.t_start = time.perf_counter()
        self.wall_before = self.stats.wall_time
        self.checkpointed = False

    def step(self):
        """One step: advance the model, check it, write its rows and, on their schedule, a
        snapshot and a checkpoint. A failure leaves the last good state on disk and raises
        RunFailure naming the step; the last step closes the run (run.json, log)."""
        if self.finished:
            raise RunFailure(f"the run in {self.out} has ended ({self.stats.status})")
        self._open()
        cfg, model, writers = self.cfg, self.model, self.writers
        dt = cfg.time.dt
        k = model.step + 1
        try:
            report = model.advance(dt)
            self._record(report)
            self._guard(model, k)
        except RunFailure as exc:
            failure = f"step {k} (t = {k * dt:.6g} s): {exc}"
            self.log.error(f"run failed at {failure}")
            if writers.particles.entries[-1][0] != self.last_good_t:
                writers.particles_only(self.last_good, self.last_good_t)
            self._finish("failed", failure, steps=k - 1)
            raise RunFailure(failure) from None
        t_out = time.perf_counter()
        writers.rows(model)
        self.last_good, self.last_good_t = copy.deepcopy(model.particles), model.time
        if k % max(int(round(cfg.output.every / dt)), 1) == 0 or k == self.n_steps:
            writers.snapshot(model, model.particles, model.time)
            writers.flush()
        self.checkpointed = k % cfg.output.checkpoint == 0 or k == self.n_steps
        if self.checkpointed:
            self.stats.wall_time = self.wall_before + time.perf_counter() - self.t_start
            self._checkpoint(writers)
        output = time.perf_counter() - t_out
        report.phases["output"] = output
        self.stats.phases["output"] = self.stats.phases.get("output", 0.0) + output
        self.progress.update(k, model.time, report.poisson.iterations)
        if k >= self.n_steps:
            self._finish("completed")
        return report

    def run(self):
        """Every step to the end time, or until a stop request or the wall-clock limit
        (checkpointed: resume=True goes on). Returns the run's RunStats."""
        self._open()
        model = self.model
        with StopRequests() as stop:
            try:
                while not self.finished and model.step < self.n_steps:
                    self.step()
                    over_time = self.max_wall_time is not None and time.perf_counter() - self.t_start >= self.max_wall_time
                    if (stop.signal is not None or over_time) and not self.finished:
                        if not self.checkpointed:
                            self._checkpoint(self.writers)
                        why = "the wall-clock limit" if over_time else signal.Signals(stop.signal).name
                        self.log.info(f"stopped by {why} after step {model.step} (t = {model.time:.6g} s); checkpoint written")
                        self._finish("stopped" if over_time else "interrupted")
                if not self.finished:
                    self._finish("completed")
            finally:
                if not self.finished:  # a second stop request: the run ends as it is
                    self._finish(self.stats.status)
        self.stop_signal = stop.signal
        return self.stats

    def _finish(self, status, failure=None, steps=None):
        """Close the run: flush the tables, write run.json, close the log."""
        self.finished = True
        self.stats.status = status
        self.progress.close()
        self.writers.flush()
        self.stats.wall_time = self.wall_before + time.perf_counter() - self.t_start
        self.stats.steps = self.model.step if steps is None else steps
        self.write_run_json(failure)
        self.log.info(f"{self.stats.status}: {self.stats.steps} steps, {self.stats.wall_time:.1f} s of wall time")
        self.log.close()

    def _checkpoint(self, writers):
        """The tables synced to disk first, then the state: rows never lag their checkpoint."""
        writers.flush(sync=True)
        extra = {
            "steps": self.model.step,
            "wall_time": self.stats.wall_time,
            "phases": self.stats.phases,
            "poisson_iterations": [int(i) for i in self.stats.poisson_iterations],
            "dt_limits": self.limits,
        }
        checkpoint.save(self.out / checkpoint.NAME, self.model.state(), to_dict(self.cfg), extra)

    def _record(self, report):
        for name, v in report.phases.items():
            self.stats.phases[name] = self.stats.phases.get(name, 0.0) + v
        self.stats.poisson_iterations.append(report.poisson.iterations)
        self.stats.internal_force_max = max(self.stats.internal_force_max, float(np.linalg.norm(self.model.internal_force)))
        self.stats.internal_torque_max = max(self.stats.internal_torque_max, abs(self.model.internal_torque))

    def _guard(self, model, k):
        """Non-finite values, particles out of the domain or too fast stop the run; a CFL number
        above 0.25 is worth one warning."""
        P = model.particles
        for name in ("x", "u", "p"):
            a = getattr(P, name)
            if not np.all(np.isfinite(a)):
                bad = int(np.argmax(~np.isfinite(a).reshape(len(a), -1).all(axis=1)))
                raise RunFailure(f"non-finite {name} at particle {bad}")
        check_inside_domain(P.x, self.cfg, "")
        speed = np.linalg.norm(P.u, axis=1)
        i = int(np.argmax(speed)) if len(speed) else 0
        if len(speed) and speed[i] > self.max_speed:
            raise RunFailure(
                f"particle {i} at ({P.x[i, 0]:.4g}, {P.x[i, 1]:.4g}) moves at {speed[i]:.3g} m/s, faster than "
                f"guard.max_speed = {self.max_speed:.3g} m/s"
            )
        cfl = speed[i] * self.cfg.time.dt / model.c.h if len(speed) else 0.0
        if cfl > 0.25 and not self.cfl_warned:
            self.cfl_warned = True
            self.log.warning(f"step {k}: CFL number max|u| dt / h = {cfl:.3g} > 0.25 (|u| = {speed[i]:.3g} m/s)")

    def write_run_json(self, failure):
        it = np.array(self.stats.poisson_iterations, dtype=np.int64)
        model = self.model
        write_json(
            self.out / "run.json",
            {
                "igcbsph": __version__,
                "status": self.stats.status,
                "failure": failure,
                "case": to_dict(self.cfg),
                "particles": int(model.particles.n),
                "removed_at_setup": int(model.removed_at_setup),
                "integration_points": int(model.boundary.size) if model.boundary else 0,
                "bodies": [
                    {"name": b.name, "area": b.props.area, "mass": b.mass, "centroid": b.props.centroid.tolist(),
                     "inertia": b.props.inertia}
                    for b in model.bodies
                ],
                "steps": int(self.stats.steps),
                "time": float(self.stats.steps * self.cfg.time.dt),
                "wall_time": float(self.stats.wall_time),
                "phases": {name: float(v) for name, v in self.stats.phases.items()},
                "poisson_iterations": {
                    "total": int(it.sum()),
                    "mean": float(it.mean()) if len(it) else 0.0,
                    "max": int(it.max()) if len(it) else 0,
                    "last": int(it[-1]) if len(it) else 0,
                },
                "dt_limits": self.limits,
                # 0 with the symmetric gradient; isph.gradient = 'consistent' is not pairwise antisymmetric
                "internal_force_max": self.stats.internal_force_max,
                "internal_torque_max": self.stats.internal_torque_max,
            },
        )
