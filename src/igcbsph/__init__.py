"""igcbsph: stabilized ISPH with finite-element mesh walls and rigid bodies (IGCB model), in 2D.

For scripts: load_case() gives the typed case, Simulation(case, out=...) runs it (.run(),
.step(), .model) and read_results(out) gives a run's time series as numpy arrays.
"""

import os
from importlib import resources
from pathlib import Path

# numba's OpenMP threads wait for the next parallel loop asleep: spinning gains a little on an
# idle machine, but where other work shares the cores the spinning threads take them from it and
# from each other, several times over (README, Speed); ACTIVE in the environment spins
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
# BLAS threads only slow the solver's small vector operations (norms, dots, the coupling's
# columns) and contend with numba's for the cores: one is faster (README, Speed); this holds
# where igcbsph is imported before numpy
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"

from .config import Config  # noqa: E402
from .config import load as _load  # noqa: E402
from .errors import CaseError, RunFailure  # noqa: E402


def __getattr__(name):
    """Simulation and read_results load the numerics (numba) on first use, so that the
    command line's light paths (defaults, check of a bad file) start without them."""
    if name == "Simulation":
        from .run.simulation import Simulation

        return Simulation
    if name == "read_results":
        from .run.results import read_results

        return read_results
    raise AttributeError(f"module 'igcbsph' has no attribute '{name}'")


def load_case(source, overrides=None) -> Config:
    """The typed, validated case: source is a case file's path or a dict shaped like one;
    overrides a dict of dotted keys, as --set takes them ({"fluid.spacing": 0.01})."""
    return _load(source, overrides or {})


def example(name="cylinder_drop.toml") -> Path:
    """The path of a packaged example case (`igcbsph run` with no case runs cylinder_drop.toml)."""
    path = Path(str(resources.files("igcbsph") / "examples" / name))
    if not path.exists():
        names = sorted(p.name for p in path.parent.glob("*.toml"))
        raise CaseError(f"{name}: no such packaged example (there are: {', '.join(names)})")
    return path


__all__ = ["CaseError", "Config", "RunFailure", "Simulation", "example", "load_case", "read_results", "__version__"]
