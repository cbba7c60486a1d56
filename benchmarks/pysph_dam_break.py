"""Our dam break beside PySPH's SISPH dam break at the same particle count (about 16,000 fluid
particles), on the same machine, in the same run.

Run:  python benchmarks/pysph_dam_break.py [--steps 200] [--threads 2] [--pysph-python PYTHON]

PySPH is not a dependency. Its dam_break_2d example runs in PYTHON (default: this interpreter),
and the comparison is skipped, with a message, where PySPH cannot be imported there (install it
in a virtual environment of its own: `pip install pysph`). The example sets h and m from its
module's dx = 0.03 whatever --dx says; the driver here sets them from the chosen dx after
create_particles. --openmp with OMP_NUM_THREADS gives PySPH its threads; its "Run took" leaves
out set-up and compilation, as our figure (the mean of the steps after the first) does.
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import case_cost  # noqa: E402

DX = 0.0112  # PySPH's spacing: 2 m x 1 m of water, about 16,000 particles
DRIVER = '''
from pysph.examples.dam_break_2d import DamBreak2D, ro


class SameSpacing(DamBreak2D):
    """h and m from the chosen dx (the example takes them from its module's dx)."""

    def create_particles(self):
        arrays = super().create_particles()
        for pa in arrays:
            pa.h[:] = self.hdx * self.dx
            pa.m[:] = ro * self.dx**2
        print("PARTICLES", " ".join(f"{pa.name}={pa.get_number_of_particles()}" for pa in arrays))
        return arrays


if __name__ == "__main__":
    app = SameSpacing()
    app.run()
'''


def pysph(python, steps, threads):
    """(ms per step, particle counts) of PySPH's SISPH dam break, or None where PySPH is absent."""
    probe = subprocess.run([python, "-c", "import pysph"], capture_output=True)
    if probe.returncode != 0:
        return None
    hdx, vref = 1.3, (2 * 9.81 * 2.0) ** 0.5
    dt = 0.125 * hdx * DX / vref  # the example's SISPH step
    with tempfile.TemporaryDirectory() as tmp:
        driver = Path(tmp) / "sisph_dam_break.py"
        driver.write_text(DRIVER)
        cmd = [python, str(driver), "--scheme", "sisph", "--dx", str(DX), "--tf", repr(steps * dt),
               "--disable-output", "-d", str(Path(tmp) / "out")]
        if threads > 1:
            cmd.append("--openmp")
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    text = res.stdout + res.stderr
    took = re.search(r"Run took:\s*([0-9.eE+-]+)", text)
    if res.returncode != 0 or took is None:
        raise SystemExit(f"PySPH's run failed:\n{text[-2000:]}")
    counts = re.search(r"PARTICLES (.*)", text)
    return 1e3 * float(took.group(1)) / steps, counts.group(1) if counts else "?"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--pysph-python", default=sys.executable)
    args = ap.parse_args()
    cache = tempfile.mkdtemp(prefix="numba-cache-")
    ours_args = argparse.Namespace(case="dam_break")
    case_cost.run_child(ours_args, 1, cache, 0)  # compiles into the cache
    ours = case_cost.run_child(ours_args, args.threads, cache, args.steps)
    print(f"igcbsph ISPH dam break: {ours['particles']} fluid particles, {1e3 * ours['step']:.1f} ms a step "
          f"({args.threads} threads, mean of {args.steps} steps, outputs included)")
    theirs = pysph(args.pysph_python, args.steps, args.threads)
    if theirs is None:
        print(f"PySPH is not installed for {args.pysph_python}: skipped (pip install pysph in a virtual environment, "
              "then --pysph-python that environment's python)")
        return
    ms, counts = theirs
    print(f"PySPH SISPH dam break: {counts}, {ms:.1f} ms a step ({args.threads} threads, 'Run took' over {args.steps} steps)")
    print(f"ratio, ours / PySPH's per step: {1e3 * ours['step'] / ms:.2f}")


if __name__ == "__main__":
    main()
