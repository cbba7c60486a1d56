"""Cost of one step, per phase, for still water of 16,000 to 256,000 particles on 1 and 2 threads.

Run:  python benchmarks/step_cost.py [--steps 50] [--sizes 16000 64000 256000] [--threads 1 2]
        [--walls] [--solver bicgstab] [--preconditioner amg] [--backend scipy|petsc]

The water column is 200 x 80 particles at l0 = 5 mm (16,000) or 400 x 160 (64,000), with
periodic sides and a free surface above and below (--walls puts it in a mesh tank instead).
Each configuration runs in its own process so the numba thread count is fresh; JIT compile time
(the first step of a process with an empty cache) is reported apart from the median step times.
Also printed: each process's peak memory per particle, the exponent of a power law fitted to the
step time against N for each thread count, and the 2-thread speed-up at each size.
"""

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time

CASE = """
[case]
name = "still_water"
[fluid]
spacing = {l0}
viscosity = 1.0e-6
[[fluid.region]]
shape = "rectangle"
lower = [0.0, 0.0]
size = [{w}, {h}]
[domain]
lower = [0.0, {ylo}]
upper = [{w}, {yhi}]
periodic = [{periodic}, false]
[poisson]
solver = "{solver}"
preconditioner = "{precond}"
backend = "{backend}"
[time]
dt = 5.0e-4
end = 1.0
[output]
every = 1.0
"""

TANK = """
[[wall]]
name = "tank"
[wall.mesh]
type = "tank"
lower = [0.0, 0.0]
size = [{w}, {tank_h}]
"""


def child(args):
    """One configuration: time the steps of a model in this process."""
    import tempfile

    from igcbsph import config  # before numpy: igcbsph holds BLAS to one thread
    from igcbsph.setup.build import build_model

    import numpy as np

    n = args.size
    nx = 200 if n == 16000 else int(round((n / 0.4) ** 0.5 * 1.0))
    ny = n // nx
    l0 = 0.005
    w, h = nx * l0, ny * l0
    text = CASE.format(l0=l0, w=w, h=h, ylo=-1.0 if not args.walls else -0.1, yhi=h + 1.0,
                       periodic="false" if args.walls else "true", solver=args.solver, precond=args.preconditioner,
                       backend=args.backend)
    if args.walls:
        text += TANK.format(w=w, tank_h=h * 1.3)
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as fh:
        fh.write(text)
    cfg = config.load(fh.name)
    t0 = time.perf_counter()
    model = build_model(cfg)
    model.advance(cfg.time.dt)
    first = time.perf_counter() - t0
    for _ in range(5):  # warm-up: caches, preconditioner cycle
        model.advance(cfg.time.dt)
    steps, phases, iterations = [], {}, []
    for _ in range(args.steps):
        t = time.perf_counter()
        r = model.advance(cfg.time.dt)
        steps.append(time.perf_counter() - t)
        iterations.append(r.poisson.iterations)
        for k, v in r.phases.items():
            phases.setdefault(k, []).append(v)
    out = {
        "particles": model.particles.n,
        "threads": int(os.environ.get("NUMBA_NUM_THREADS", "0")),
        "first_step": first,
        "median_step": float(np.median(steps)),
        "phases": {k: float(np.median(v)) for k, v in phases.items()},
        "iterations": float(np.mean(iterations)),
        "peak_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
    }
    print("RESULT " + json.dumps(out))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--sizes", type=int, nargs="+", default=[16000, 64000, 256000])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--walls", action="store_true")
    ap.add_argument("--solver", default="bicgstab")
    ap.add_argument("--preconditioner", default="amg")
    ap.add_argument("--backend", default="scipy", choices=("scipy", "petsc"))
    ap.add_argument("--size", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.size:
        return child(args)
    # compile once into an empty cache (the JIT cost a new user pays once), then time the
    # processes that load the cached kernels
    import tempfile

    cache = tempfile.mkdtemp(prefix="numba-cache-")
    method = ["--solver", args.solver, "--preconditioner", args.preconditioner, "--backend", args.backend]
    method += ["--walls"] if args.walls else []
    t = time.perf_counter()
    subprocess.run([sys.executable, __file__, "--size", "16000", "--steps", "1", *method],
                   check=True, capture_output=True, env=dict(os.environ, NUMBA_CACHE_DIR=cache))
    compile_s = time.perf_counter() - t
    rows = []
    for n in args.sizes:
        for th in args.threads:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS=str(th), OMP_NUM_THREADS=str(th))
            cmd = [sys.executable, __file__, "--size", str(n), "--steps", str(args.steps), *method]
            res = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
            line = [ln for ln in res.stdout.splitlines() if ln.startswith("RESULT ")][-1]
            rows.append(json.loads(line[7:]))
    print(f"first process, empty numba cache (JIT compile + set-up + 1 step): {compile_s:.1f} s")
    print(f"solver {args.solver} + {args.preconditioner} ({args.backend}), {'mesh tank' if args.walls else 'periodic sides'}, "
          f"median over {args.steps} steps after 5 warm-up steps")
    names = ["neighbours", "density", "ghosts", "predictor", "poisson_assembly", "poisson_solve", "corrector", "shifting"]
    print(f"{'particles':>9} {'threads':>7} {'step ms':>8} " + " ".join(f"{n[:10]:>10}" for n in names)
          + f" {'iters':>5} {'1st step s':>10} {'peak B/particle':>15}")
    for r in rows:
        print(f"{r['particles']:>9} {r['threads']:>7} {r['median_step'] * 1e3:8.1f} "
              + " ".join(f"{r['phases'].get(n, 0.0) * 1e3:10.1f}" for n in names)
              + f" {r['iterations']:5.1f} {r['first_step']:10.2f} {r['peak_bytes'] / r['particles']:15.0f}")
    for th in args.threads:
        pts = [(r["particles"], r["median_step"]) for r in rows if r["threads"] == th]
        if len(pts) >= 2:
            lx = [math.log(n) for n, _ in pts]
            ly = [math.log(t) for _, t in pts]
            mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
            slope = sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)
            print(f"{th} thread(s): step time ~ N^{slope:.2f} from {pts[0][0]} to {pts[-1][0]} particles")
    by = {(r["particles"], r["threads"]): r["median_step"] for r in rows}
    for n in args.sizes:
        keys = [(p, t) for (p, t) in by if abs(p - n) < 0.02 * n]
        one = [by[k] for k in keys if k[1] == 1]
        two = [by[k] for k in keys if k[1] == 2]
        if one and two:
            print(f"{n} particles: 2-thread speed-up {one[0] / two[0]:.2f}")


if __name__ == "__main__":
    main()
