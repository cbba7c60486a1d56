"""Probes against hydrostatics: a point's pressure is rho g (H - y), a gauge finds the surface
at H, at a wall as in the fluid; and the surface search on a line of kernel sums."""

from pathlib import Path

import numpy as np
import pytest

from igcbsph import config
from igcbsph.run.output import read_pvd
from igcbsph.run.probes import surface_on_line
from igcbsph.run.simulation import Simulation

CASE = Path(__file__).resolve().parents[1] / "src" / "igcbsph" / "examples" / "hydrostatic_tank.toml"
L0, H, RHO, G = 0.02, 0.3, 1000.0, 9.8
PROBES = ("probe=[{name = 'bulk', position = [0.25, 0.05]}, {name = 'wall', position = [0.0, 0.1]}, "
          "{name = 'dry', position = [0.25, 0.45]}, "
          "{name = 'middle', type = 'gauge', start = [0.25, 0.1], end = [0.25, 0.5]}, "
          "{name = 'side', type = 'gauge', start = [0.02, 0.1], end = [0.02, 0.5]}]")


@pytest.fixture(scope="module")
def still_tank(tmp_path_factory):
    out = tmp_path_factory.mktemp("probes")
    cfg = config.load(CASE, [f"fluid.spacing={L0}", "time.end=0.5", "output.every=0.5", PROBES])
    sim = Simulation(cfg, out, quiet=True)
    sim.run()
    rows = np.genfromtxt(out / "probes.csv", delimiter=",", names=True, dtype=None, encoding=None)
    return out, rows, sim.model.particles.x.copy()


def last(rows, name):
    r = rows[rows["probe"] == name]
    return r[-1]


def test_one_row_per_probe_per_step_from_step_zero(still_tank):
    _, rows, _ = still_tank
    steps = rows["step"]
    assert steps[0] == 0 and steps[-1] == 1000
    assert np.array_equal(np.bincount(steps), np.full(1001, 5))


def test_point_pressures_are_hydrostatic_within_1_percent(still_tank):
    _, rows, _ = still_tank
    for name, y in (("bulk", 0.05), ("wall", 0.1)):
        p = last(rows, name)["p"]
        assert abs(p - RHO * G * (H - y)) <= 0.01 * RHO * G * (H - y), (name, p)
    dry = last(rows, "dry")
    assert dry["p"] == 0.0 and dry["ux"] == 0.0 and dry["uy"] == 0.0  # no particle within r_e


def test_gauges_find_the_surface_of_the_particles(still_tank):
    """A gauge reads the lattice's surface, the topmost particle of its column plus l0/2: in the
    bulk within 0.08 l0 (measured -0.027 l0; with the particles' own volumes m / rho, which swell
    at the surface, it read +0.26 l0), one spacing from a side wall, whose part of the kernel the
    gauge leaves out, within 0.3 l0 (measured -0.13 l0)."""
    out, rows, x_end = still_tank
    for name, x, bound in (("middle", 0.25, 0.08), ("side", 0.02, 0.3)):
        r = last(rows, name)
        assert r["x"] == pytest.approx(x)
        column = np.abs(x_end[:, 0] - x) < 0.5 * L0
        surface = x_end[column, 1].max() + 0.5 * L0
        assert abs(r["y"] - surface) <= bound * L0, (name, r["y"], surface)
        # the Shepard mean of the particles below the surface: within one spacing of head of p = 0
        assert 0.0 <= r["p"] <= RHO * G * L0
    assert len(read_pvd(out / "particles.pvd")) == 2


def test_surface_on_line_interpolates_the_first_crossing():
    pts = np.column_stack([np.zeros(5), np.arange(5.0)])
    k = np.array([1.0, 0.9, 0.3, 0.8, 0.0])  # a drop above the first crossing is not the surface
    vals = np.column_stack([np.arange(5.0), np.zeros(5), np.zeros(5)])
    x, v = surface_on_line(pts, k, vals)
    assert x[1] == pytest.approx(1.0 + 0.4 / 0.6) and v[0] == pytest.approx(1.0 + 0.4 / 0.6)
    assert surface_on_line(pts, np.ones(5), vals)[0][1] == 4.0  # wet to the end
    assert surface_on_line(pts, np.zeros(5), vals)[0][1] == 0.0  # dry at the start


def test_a_case_whose_only_probe_is_dry_reads_zero():
    """With no particle near any probe the sums have no pairs at all (a wall probe before the
    water arrives): the probe reads p = 0 and u = 0, not a failed division."""
    from igcbsph.run.probes import Probes
    from igcbsph.setup.build import build_model

    cfg = config.load(CASE, [f"fluid.spacing={L0}", "probe=[{name = 'dry', position = [0.25, 0.45]}]"])
    model = build_model(cfg)
    (row,) = Probes(cfg.probe, L0).sample(model.particles, model.c)
    assert row == ("dry", 0.25, 0.45, 0.0, 0.0, 0.0)
