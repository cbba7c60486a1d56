"""Reading a run's output folder back (run.results), checked against independent readings of
the same files: the PVD's XML, meshio, the csv and json modules."""

import csv
import json
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest

from igcbsph import cli
from igcbsph.errors import CaseError
from igcbsph.run.results import BodyTable, ProbeTable, Snapshot, WallTable, read_results

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "src" / "igcbsph" / "examples" / "cylinder_drop.toml"
# the paper's case at l0 = 0.04 (240 particles), 40 steps, snapshots at 0, 10 and 20 ms
SETS = ["fluid.spacing=0.04", "fluid.relaxation_steps=5", "time.end=0.02", "output.every=0.01",
        "probe=[{name = 'floor', position = [0.4, 0.01]}, {name = 'gauge', type = 'gauge', start = [0.6, 0.3], end = [0.6, 0.7]}]"]


@pytest.fixture(autouse=True)
def one_numba_thread(monkeypatch):
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    args = ["run", str(CASE), "--out", str(out), "--quiet"]
    for s in SETS:
        args += ["--set", s]
    assert cli.main(args) == 0
    return out


@pytest.fixture
def copy(out, tmp_path):
    """A copy of the run to spoil."""
    dest = tmp_path / "run"
    shutil.copytree(out, dest)
    return dest


def csv_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def pvd_entries(out):
    root = ET.parse(out / "particles.pvd").getroot()
    return [(float(d.get("timestep")), out / d.get("file")) for d in root.iter("DataSet")]


# --- snapshots --------------------------------------------------------------------------------


def test_snapshot_times_are_the_pvds(out):
    res = read_results(out)
    entries = pvd_entries(out)
    assert res.particles.time.dtype == np.float64
    np.testing.assert_array_equal(res.particles.time, [t for t, _ in entries])
    np.testing.assert_allclose(res.particles.time, [0.0, 0.01, 0.02], rtol=0, atol=1e-12)
    assert res.particles.files == [f for _, f in entries]


def test_snapshots_are_what_meshio_reads(out):
    res = read_results(out)
    entries = pvd_entries(out)
    last = meshio.read(entries[-1][1])
    n = len(last.points)
    P = res.particles
    assert len(P) == 3 and P.x.shape == (3, n, 2) and P.u.shape == (3, n, 2)
    for name in ("p", "rho", "m", "free_surface"):
        assert getattr(P, name).shape == (3, n) and getattr(P, name).dtype == np.float64
    np.testing.assert_array_equal(P.x[-1], last.points[:, :2])
    np.testing.assert_array_equal(P.u[-1], last.point_data["velocity"])
    np.testing.assert_array_equal(P.p[-1], last.point_data["pressure"])
    np.testing.assert_array_equal(P.rho[-1], last.point_data["density"])
    np.testing.assert_array_equal(P.m[-1], last.point_data["mass"])
    np.testing.assert_array_equal(P.free_surface[-1], last.point_data["free_surface"])
    assert set(np.unique(P.free_surface)) <= {0.0, 1.0} and P.free_surface.any()
    assert not np.array_equal(P.x[0], P.x[-1])  # the water moved


def test_at_reads_the_nearest_snapshot_alone(out):
    P = read_results(out).particles
    snap = P.at(0.012)
    assert isinstance(snap, Snapshot) and snap.time == P.time[1]
    np.testing.assert_array_equal(snap.x, meshio.read(pvd_entries(out)[1][1]).points[:, :2])
    assert P._stacked is None  # nothing stacked by at(), an index or iteration
    assert P.at(-5.0).time == 0.0 and P.at(99.0).time == P.time[-1] and P[-1].time == P.time[-1]
    assert [s.time for s in P] == list(P.time)
    assert P._stacked is None
    with pytest.raises(IndexError):
        P[3]


def test_snapshots_of_different_sizes_do_not_stack(copy):
    last = sorted(copy.glob("particles_*.vtu"))[-1]
    mesh = meshio.read(last)
    keep = slice(0, len(mesh.points) - 1)
    meshio.write(last, meshio.Mesh(mesh.points[keep], [("vertex", np.arange(len(mesh.points) - 1).reshape(-1, 1))],
                                   point_data={k: v[keep] for k, v in mesh.point_data.items()}), binary=True)
    P = read_results(copy).particles
    assert len(P[-1].x) == len(P[0].x) - 1  # each still reads alone
    with pytest.raises(CaseError, match=rf"{last.name}: \d+ particles, but particles_00000.vtu has \d+"):
        P.x


# --- tables -----------------------------------------------------------------------------------


@pytest.mark.parametrize("name, key, kind", [("bodies.csv", "body", BodyTable), ("walls.csv", "wall", WallTable),
                                             ("probes.csv", "probe", ProbeTable)])
def test_tables_are_the_csv_modules(out, name, key, kind):
    res = read_results(out)
    tables = {"body": res.bodies, "wall": res.walls, "probe": res.probes}[key]
    rows = csv_rows(out / name)
    names = list(dict.fromkeys(r[key] for r in rows))
    assert list(tables) == names and names
    for n in names:
        mine = [r for r in rows if r[key] == n]
        table = tables[n]
        assert isinstance(table, kind)
        np.testing.assert_array_equal(table.step, [int(r["step"]) for r in mine])
        assert table.step.dtype == np.int64
        for col in [c for c in mine[0] if c not in (key, "step")]:
            values = getattr(table, col)
            assert values.dtype == np.float64
            np.testing.assert_array_equal(values, [float(r[col]) for r in mine], err_msg=f"{n}.{col}")


def test_body_position_is_the_symplectic_euler_integral_of_its_velocity(out):
    res = read_results(out)
    body = res.bodies["cylinder"]
    dt = res.run["case"]["time"]["dt"]
    y0 = res.run["bodies"][0]["centroid"][1]
    assert res.run["case"]["coupling"]["integrator"] == "symplectic"
    np.testing.assert_array_equal(body.step, np.arange(1, 41))
    np.testing.assert_allclose(body.time, body.step * dt, rtol=1e-11, atol=0)
    assert body.vy[-1] < -0.05  # it sinks
    # row k: y_k = y_{k-1} + dt vy_k (moved with the new velocity), to the csv's 12 printed digits
    y_prev = np.concatenate([[y0], body.y[:-1]])
    np.testing.assert_allclose(body.y, y_prev + dt * body.vy, rtol=0, atol=2e-12)
    np.testing.assert_allclose(body.y, y0 + dt * np.cumsum(body.vy), rtol=0, atol=1e-11)


def test_run_is_run_json(out):
    res = read_results(out)
    assert res.run == json.loads((out / "run.json").read_text())
    assert res.run["status"] == "completed" and res.out == out


def test_missing_tables_and_run_json_are_empty(copy):
    for name in ("probes.csv", "walls.csv", "run.json"):
        (copy / name).unlink()
    (copy / "bodies.csv").write_text("")  # created by a run, nothing flushed yet
    res = read_results(copy)
    assert res.probes == {} and res.walls == {} and res.bodies == {} and res.run == {}


def test_a_last_row_without_its_newline_is_left_out(copy):
    path = copy / "bodies.csv"
    path.write_text(path.read_text() + "41,0.0205,cylinder,0.4,0.54")
    assert len(read_results(copy).bodies["cylinder"].step) == 40


# --- bad input --------------------------------------------------------------------------------


def test_missing_folder_and_folder_without_particles_are_one_line_errors(tmp_path):
    with pytest.raises(CaseError, match="no such folder") as err:
        read_results(tmp_path / "nothing")
    assert str(tmp_path / "nothing") in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(CaseError, match="no particles.pvd here") as err:
        read_results(tmp_path)
    assert str(tmp_path) in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("spoil, message", [
    (lambda line: line.replace(",", ",x", 1), "a value is not a number"),
    (lambda line: line.rsplit(",", 2)[0] + "\n", "10 values, the header has 12"),
])
def test_a_corrupted_row_names_the_file_and_line(copy, spoil, message):
    path = copy / "bodies.csv"
    lines = path.read_text().splitlines(keepends=True)
    lines[4] = spoil(lines[4])
    path.write_text("".join(lines))
    with pytest.raises(CaseError, match=rf"bodies\.csv: line 5: {message}") as err:
        read_results(copy)
    assert str(path) in str(err.value)


def test_a_table_without_a_column_is_an_error(copy):
    path = copy / "walls.csv"
    path.write_text(path.read_text().replace("torque", "moment", 1))
    with pytest.raises(CaseError, match=r"walls\.csv: no column 'torque'"):
        read_results(copy)
