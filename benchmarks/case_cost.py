"""Cost of a shipped case, step by step and per phase: the paper's case (the main job) at full
resolution, or the dam break at 16,000 particles.

Run:  python benchmarks/case_cost.py [--case paper|dam_break] [--steps 400] [--threads 1 2]

The case runs as a user runs it (igcbsph.Simulation, outputs on the case's schedule) for
--steps steps in a fresh process per thread count. Printed: the JIT compile time (set-up and
first step in a process with an empty numba cache, less the same with the cache filled), the
mean ms per step and per phase, the Poisson iterations, and the projection to the whole case.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = {
    "paper": ("cylinder_drop.toml", []),
    "dam_break": ("dam_break.toml", ["fluid.spacing=0.00112", "time.dt=1.12e-4"]),  # 16,000 particles
}
PHASES = ["neighbours", "density", "ghosts", "predictor", "poisson_assembly", "poisson_solve", "coupling",
          "corrector", "shifting", "bodies", "output"]


def child(args):
    import igcbsph

    name, overrides = CASES[args.case]
    case = igcbsph.load_case(igcbsph.example(name), overrides)
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        sim = igcbsph.Simulation(case, out=Path(out) / "run", quiet=True)
        sim.step()
        first = time.perf_counter() - t0
        phases, iterations, wall = {}, [], []
        for _ in range(args.steps):
            t = time.perf_counter()
            report = sim.step()
            wall.append(time.perf_counter() - t)
            iterations.append(report.poisson.iterations)
            for k, v in report.phases.items():
                phases[k] = phases.get(k, 0.0) + v
        n_steps = sim.n_steps
        particles = sim.model.particles.n
    steps = max(len(wall), 1)
    print("RESULT " + json.dumps({
        "particles": particles, "first": first, "step": sum(wall) / steps, "n_steps": n_steps,
        "phases": {k: v / steps for k, v in phases.items()}, "iterations": sum(iterations) / steps,
    }))


def run_child(args, threads, cache, steps):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads))
    cmd = [sys.executable, __file__, "--child", "--case", args.case, "--steps", str(steps)]
    res = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
    return json.loads([ln for ln in res.stdout.splitlines() if ln.startswith("RESULT ")][-1][7:])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(CASES), default="paper")
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args)
    cache = tempfile.mkdtemp(prefix="numba-cache-")
    cold = run_child(args, 1, cache, 0)  # compiles into the empty cache
    warm = run_child(args, 1, cache, 0)
    print(f"{args.case}: {cold['particles']} particles, {cold['n_steps']} steps in the whole case")
    print(f"JIT compile (set-up + first step, empty cache less filled cache): {cold['first'] - warm['first']:.1f} s; "
          f"set-up + first step with the cache: {warm['first']:.1f} s")
    print(f"mean over {args.steps} steps, outputs included; phases in ms per step")
    print(f"{'threads':>7} {'step':>7} {'iters':>5} " + " ".join(f"{p[:10]:>10}" for p in PHASES) + f" {'whole case':>11}")
    for th in args.threads:
        r = run_child(args, th, cache, args.steps)
        whole = r["step"] * r["n_steps"] / 60.0
        print(f"{th:>7} {1e3 * r['step']:7.1f} {r['iterations']:5.1f} "
              + " ".join(f"{1e3 * r['phases'].get(p, 0.0):10.1f}" for p in PHASES) + f" {whole:8.1f} min")


if __name__ == "__main__":
    main()
