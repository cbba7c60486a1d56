"""The command line as a user meets it: a subprocess, its exit code, its output and its files."""

import json
import re
import tomllib
from pathlib import Path

import meshio
import numpy as np
import pytest
from helpers import igcbsph

from igcbsph.config import Region
from igcbsph.fluid.particles import lattice
from igcbsph.run.output import read_pvd

ROOT = Path(__file__).resolve().parents[1]
DROP = ROOT / "examples" / "elliptical_drop.toml"

SMALL = """
[case]
name = "small"

[fluid]
spacing = 0.05

[[fluid.region]]
shape = "circle"
center = [0.5, 0.5]
radius = 0.2

[time]
dt = 1e-3
end = 0.01

[output]
every = 0.005
"""




def assert_one_line_error(proc):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("igcbsph: error:")
    return lines[0]


@pytest.fixture
def small(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


def test_defaults_prints_toml(tmp_path):
    proc = igcbsph("defaults", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == ""
    table = tomllib.loads(proc.stdout)
    assert table["time"]["dt"] > 0 and "kernel" in table


def test_check_small_case(tmp_path, small):
    proc = igcbsph("check", small, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    expected = len(lattice(Region(shape="circle", center=(0.5, 0.5), radius=0.2), 0.05))
    m = re.search(r"^particles\s+(\d+) fluid", proc.stdout, re.M)
    assert m and int(m.group(1)) == expected
    assert "Traceback" not in proc.stdout + proc.stderr


def test_check_warns_of_four_points_under_the_papers_wall_condition(tmp_path):
    """2x2 Gauss points under igcb.neumann = 'paper' blew up the hydrostatic example at step
    339; check says so, naming the wall, and says nothing under the default ('projection') or with one
    point per cell."""
    case = ROOT / "src" / "igcbsph" / "examples" / "hydrostatic_tank.toml"
    four = ("--set", "wall.0.integration_points=4")
    proc = igcbsph("check", case, *four, "--set", "igcb.neumann=paper", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "wall.0 ('tank'): 4 integration points with igcb.neumann = 'paper'" in proc.stderr
    for extra in (four, ("--set", "igcb.neumann=paper")):
        proc = igcbsph("check", case, *extra, cwd=tmp_path)
        assert proc.returncode == 0 and "integration points" not in proc.stderr, proc.stderr


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize(
    "old, new, words",
    [
        ("spacing = 0.05", "spacng = 0.05", "fluid.spacng: unknown key (did you mean 'spacing'?)"),
        ("dt = 1e-3", 'dt = "small"', "time.dt: expected a number"),
        ("dt = 1e-3", "dt = [1e-3", "malformed TOML"),
    ],
    ids=["unknown-key", "wrong-type", "malformed"],
)
def test_bad_case_file(tmp_path, small, command, old, new, words):
    small.write_text(SMALL.replace(old, new))
    line = assert_one_line_error(igcbsph(command, small, cwd=tmp_path))
    assert str(small) in line and words in line
    assert not (tmp_path / "out").exists()  # nothing written for a case that does not load


@pytest.mark.parametrize("command", ["check", "run"])
def test_missing_case_file(tmp_path, command):
    line = assert_one_line_error(igcbsph(command, tmp_path / "nowhere.toml", cwd=tmp_path))
    assert "nowhere.toml" in line and "not found" in line


def test_bad_set_value(tmp_path, small):
    line = assert_one_line_error(igcbsph("check", small, "--set", "fluid.spacing=-1", cwd=tmp_path))
    assert "fluid.spacing: must be > 0" in line


def test_output_folder_under_a_file(tmp_path, small):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    line = assert_one_line_error(igcbsph("run", small, "--out", blocker / "out", cwd=tmp_path))
    assert str(blocker / "out") in line


def test_output_folder_holding_a_run(tmp_path, small):
    out = tmp_path / "earlier"
    out.mkdir()
    (out / "run.json").write_text("{}")
    line = assert_one_line_error(igcbsph("run", small, "--out", out, cwd=tmp_path))
    assert "--overwrite" in line
    assert (out / "run.json").read_text() == "{}"  # the earlier results are untouched


def test_tiny_run_writes_its_results(tmp_path):
    out = tmp_path / "drop"
    end = 2e-4
    sets = ["fluid.spacing=0.2", f"time.end={end}", "output.every=1e-4"]
    args = ["run", DROP, "--out", out, "--quiet"] + [a for s in sets for a in ("--set", s)]
    proc = igcbsph(*args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr

    assert (out / "particles.pvd").is_file()
    vtus = sorted(out.glob("particles_*.vtu"))
    assert len(vtus) >= 2

    run = json.loads((out / "run.json").read_text())
    for key in ("steps", "wall_time", "phases", "poisson_iterations"):
        assert key in run
    dt = tomllib.loads(DROP.read_text())["time"]["dt"]
    assert run["steps"] == round(end / dt)
    assert run["status"] == "completed"
    assert run["wall_time"] > 0 and isinstance(run["phases"], dict) and run["phases"]

    series = read_pvd(out / "particles.pvd")
    times = [t for t, _ in series]
    assert times[0] == 0.0
    assert times[-1] == pytest.approx(end, rel=1e-9)
    assert all(b > a for a, b in zip(times, times[1:]))
    assert {p.name for _, p in series} == {v.name for v in vtus}

    mesh = meshio.read(series[-1][1])
    n = len(mesh.points)
    assert n == len(lattice(Region(shape="circle", radius=1.0), 0.2))
    shapes = {"pressure": (n,), "velocity": (n, 2), "density": (n,), "mass": (n,), "free_surface": (n,)}
    for name, shape in shapes.items():
        a = mesh.point_data[name]
        assert a.dtype == np.float64, name
        assert a.shape == shape, name
        assert np.all(np.isfinite(a)), name
    np.testing.assert_allclose(mesh.point_data["mass"], 1000.0 * 0.2**2)
    assert set(np.unique(mesh.point_data["free_surface"])) <= {0.0, 1.0}

    # a second run into the same folder needs --overwrite, and then succeeds
    assert_one_line_error(igcbsph(*args, cwd=tmp_path))
    proc = igcbsph(*args, "--overwrite", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert len(sorted(out.glob("particles_*.vtu"))) == len(vtus)


def test_run_that_fails_stops_with_one_line_and_keeps_its_results(tmp_path):
    """A particle leaving the domain stops the run: exit 3, one line naming the step, no
    traceback, and the snapshots written so far (the last good state last) stay readable."""
    out = tmp_path / "out"
    case = Path(__file__).resolve().parents[1] / "src" / "igcbsph" / "examples" / "elliptical_drop.toml"
    res = igcbsph("run", str(case), "--out", str(out), "--quiet", "--set", "fluid.spacing=0.2",
                  "--set", "domain.lower=[-1.1, -1.1]", "--set", "domain.upper=[1.1, 1.1]",
                  "--set", "time.end=0.004", cwd=tmp_path)
    assert res.returncode == 3
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("igcbsph: run failed: step ") and "outside the domain" in lines[0]
    assert "Traceback" not in res.stderr + res.stdout
    snaps = read_pvd(out / "particles.pvd")
    last = meshio.read(snaps[-1][1])
    assert np.all(np.abs(last.points[:, :2]) <= 1.1)  # the last good state, inside the domain
    assert json.loads((out / "run.json").read_text())["status"] == "failed"
