"""Dam break against a wall at water's viscosity: the pressure 0.2 H up the far wall against
Buchner's measurement (igcbsph/verify/reference/buchner2002_p1.csv, with its source).

The example (dam_break_impact.toml) runs at H/40 to T = t sqrt(g / H) = 5. Its probe P1 is
sampled every step; the signal compared is its running mean over 0.1 in T (49 steps), since a
single step's ISPH pressure at a wall swings by up to 0.4 rho g H from one step to the next.

- Plateau: the mean over 3.5 <= T <= 5 must be within 15 % of the measurement's mean there.
- First impact: the time the signal first reaches half the measured plateau must be within 5 %
  of the time the measurement does.
"""

import math

import numpy as np
import pytest

from helpers import example_model
from igcbsph.run.probes import Probes
from igcbsph.verify.reference import table

H, G, RHO = 0.6, 9.81, 1000.0  # the example's column height, gravity, density
L0, DT = H / 40, 5.0e-4
PLATEAU = (3.5, 5.0)  # T
WINDOW = 0.1  # T, the running mean
PLATEAU_TOL, IMPACT_TOL = 0.15, 0.05


def measured():
    data = table("buchner2002_p1.csv")
    return data["T"], data["P"]


def plateau(T, P):
    return float(P[(T >= PLATEAU[0]) & (T <= PLATEAU[1])].mean())


def first_crossing(T, P, level):
    """The first T where P reaches level, linearly interpolated between samples."""
    k = int(np.argmax(P >= level))
    assert P[k] >= level, f"never reaches {level:.3f}"
    return float(T[k - 1] + (level - P[k - 1]) / (P[k] - P[k - 1]) * (T[k] - T[k - 1]))


@pytest.fixture(scope="module")
def wall_pressure():
    """(T, running mean of P1 / (rho g H)) of the example at H/40 up to T = 5."""
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)  # 3,200 particles: one thread is faster than two on a busy machine
    try:
        cfg, model = example_model("dam_break_impact.toml", f"fluid.spacing={L0}", f"time.dt={DT}")
        probe = Probes(cfg.probe, L0)
        scale = math.sqrt(G / H)
        T, P = [], []
        while model.time * scale < PLATEAU[1] + WINDOW:
            model.advance(DT)
            T.append(model.time * scale)
            P.append(probe.sample(model.particles, model.c)[0][3] / (RHO * G * H))
    finally:
        numba.set_num_threads(before)
    T, P = np.array(T), np.array(P)
    n = int(round(WINDOW / (T[1] - T[0])))
    mean = np.convolve(P, np.ones(n) / n, mode="same")
    return T, mean


def test_measurement_reads_as_published():
    """The data file as the figure shows it: dry until T = 2.4, a rise to 0.69 by 2.8, a plateau
    near 0.54 and the second wave's peak near 5.8."""
    T, P = measured()
    assert np.abs(P[T < 2.43]).max() < 0.03
    assert 0.65 < P[(T > 2.6) & (T < 3.0)].max() < 0.72
    assert 0.52 < plateau(T, P) < 0.56
    assert 5.7 < T[np.argmax(P)] < 5.9


@pytest.mark.slow
def test_wall_plateau_pressure_matches_buchner(wall_pressure):
    T, mean = wall_pressure
    sim, ref = plateau(T, mean), plateau(*measured())
    assert abs(sim / ref - 1.0) <= PLATEAU_TOL, f"plateau {sim:.3f} rho g H against {ref:.3f} measured"


@pytest.mark.slow
def test_first_impact_at_the_wall_matches_buchner(wall_pressure):
    T, mean = wall_pressure
    Tm, Pm = measured()
    level = 0.5 * plateau(Tm, Pm)
    sim, ref = first_crossing(T, mean, level), first_crossing(Tm, Pm, level)
    assert abs(sim / ref - 1.0) <= IMPACT_TOL, f"impact at T = {sim:.3f}, measured {ref:.3f}"
