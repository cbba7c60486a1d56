"""Running one verification case: a packaged example with overrides, written out as a case file
of its own (so that `igcbsph run` reruns it by hand) and stepped by the Simulation driver."""

import contextlib
import io
import time
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..config.case import _toml_like, apply_override, dumps, load
from ..config.schema import _toml_value
from ..run.simulation import Simulation


@dataclass
class Run:
    label: str  # what the run is within its case ("l0 = 0.01, 1 point")
    case_file: Path  # the case file it ran, written by case_file()
    out: Path  # its output folder (igcbsph plot reads it)
    spacing: float  # l0 [m]
    particles: int
    steps: int
    wall_time: float  # s, the steps only (set-up and compiling excluded)


def example_path(name) -> Path:
    """A packaged example by its file name (igcbsph/examples/NAME)."""
    return Path(str(resources.files("igcbsph") / "examples" / name))


def case_file(path: Path, name: str, overrides: dict) -> Path:
    """Write the packaged example `name` with `overrides` (dotted keys) applied to path, a case
    file that needs nothing else, with a header saying where it came from."""
    table = tomllib.loads(example_path(name).read_text())
    for key, value in overrides.items():
        apply_override(table, key, _toml_like(value), name)
    sets = " ".join(f"--set {k}={_toml_value(_toml_like(v)).replace(' ', '')}" for k, v in overrides.items())
    head = f"# examples/{name}" + (f" with {sets}" if sets else "") + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(head + dumps(table))
    return path


def simulate(work: Path, key: str, label: str, name: str, overrides: dict, each_step=None, step=None):
    """Run example `name` with `overrides` to its time.end, calling each_step(model) after every
    step (taken by step(sim) where given, else sim.step()); return (Run, case, model). Its case
    file is work/cases/KEY.toml, its output work/runs/KEY."""
    path = case_file(Path(work) / "cases" / f"{key}.toml", name, overrides)
    case = load(path)
    with contextlib.redirect_stderr(io.StringIO()):  # the run's warnings go to its log.txt only
        sim = Simulation(case, out=Path(work) / "runs" / key, quiet=True, overwrite=True)
        t0 = time.perf_counter()
        while not sim.finished:
            sim.step() if step is None else step(sim)
            if each_step is not None:
                each_step(sim.model)
        wall = time.perf_counter() - t0
    model = sim.model
    run = Run(label, path, sim.out, case.fluid.spacing, int(model.particles.n), int(model.step), wall)
    return run, case, model
