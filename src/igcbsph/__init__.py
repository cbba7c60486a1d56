"""igcbsph: stabilized ISPH with finite-element mesh walls and rigid bodies (IGCB model), in 2D."""

import os

# numba's OpenMP threads otherwise spin after each parallel loop and take the core the serial
# parts (sparse solve, Python) need: measured 82 -> 64 ms a step at 16,000 particles, 2 cores
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"
