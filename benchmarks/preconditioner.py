"""Mean cost of a step, AMG against ILU as the Poisson preconditioner, on the packaged examples
at the small sizes the tests and the quick verification run (300 to 4,000 particles).

Run:  python benchmarks/preconditioner.py [--steps 100] [--threads 1]

Each example is stepped past its start, then timed over --steps steps with each preconditioner
in turn, in the same process. The mean step counts the steps that rebuild the preconditioner
(one in poisson.preconditioner_reuse); a median would leave them out, and with them the ILU
factorisation, which is what costs at these sizes once walls add their rows.
"""

import argparse
import time

import igcbsph  # before numba and numpy: igcbsph holds BLAS to one thread
from igcbsph.setup.build import build_model

import numba

CASES = [  # (example, overrides, steps to run before timing)
    ("hydrostatic_tank.toml", ["fluid.spacing=0.01", "fluid.viscosity=1e-6"], 20),
    ("dam_break.toml", ["fluid.spacing=0.005", "time.dt=5e-4"], 40),
    ("dam_break_impact.toml", ["fluid.spacing=0.015", "time.dt=5e-4"], 10),
    ("lid_driven_cavity.toml", ["fluid.spacing=0.03125", "time.dt=0.005"], 100),
    ("couette.toml", ["fluid.spacing=0.0625", "time.dt=0.005"], 10),
    ("taylor_green.toml", ["fluid.spacing=0.02", "time.dt=0.002"], 10),
    ("elliptical_drop.toml", ["fluid.spacing=0.05"], 10),
    ("standing_wave.toml", ["fluid.spacing=0.02"], 100),
    ("cylinder_drop.toml", ["fluid.spacing=0.02", "time.dt=1e-3"], 200),
    ("cylinder_drop.toml", ["fluid.spacing=0.01", "time.dt=1e-3"], 200),
    ("sinking_disk.toml", ["fluid.spacing=0.01", "time.dt=1e-3"], 10),
]


def mean_step(name, overrides, skip, steps, kind):
    cfg = igcbsph.load_case(igcbsph.example(name), [*overrides, f"poisson.preconditioner={kind}"])
    model = build_model(cfg)
    for _ in range(skip + 10):
        model.advance(cfg.time.dt)
    t0 = time.perf_counter()
    for _ in range(steps):
        model.advance(cfg.time.dt)
    return (time.perf_counter() - t0) / steps * 1e3, model.particles.n


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    numba.set_num_threads(args.threads)
    print(f"mean ms per step over {args.steps} steps, {args.threads} thread(s)")
    print(f"{'example':24s} {'overrides':40s} {'N':>6s} {'ILU':>8s} {'AMG':>8s} {'ILU/AMG':>8s}")
    for name, overrides, skip in CASES:
        ilu, n = mean_step(name, overrides, skip, args.steps, "ilu")
        amg, _ = mean_step(name, overrides, skip, args.steps, "amg")
        print(f"{name:24s} {' '.join(overrides):40s} {n:6d} {ilu:8.2f} {amg:8.2f} {ilu / amg:8.2f}", flush=True)


if __name__ == "__main__":
    main()
