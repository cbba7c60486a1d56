"""Figures of a run: the snapshots chosen, one colour scale, the histories, the movie, the CLI."""

import shutil
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

pytest.importorskip("matplotlib")

from helpers import igcbsph

from igcbsph import (
    config,  # noqa: E402
    plot,  # noqa: E402
)
from igcbsph.errors import CaseError  # noqa: E402
from igcbsph.run.output import read_pvd  # noqa: E402
from igcbsph.run.results import read_snapshot  # noqa: E402
from igcbsph.run.simulation import Simulation  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "src" / "igcbsph" / "examples" / "submerged_body.toml"
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A free cylinder in a tank, coarse and short: 40 steps, snapshots at 0, 5, 10, 15, 20 ms."""
    out = tmp_path_factory.mktemp("run")
    cfg = config.load(CASE, ["fluid.spacing=0.02", "time.end=0.02", "output.every=0.005"])
    Simulation(cfg, out, quiet=True).run()
    return out


def snapshot_times(out):
    return [t for t, _ in read_pvd(out / "particles.pvd")]


def assert_png(path):
    data = Path(path).read_bytes()
    assert data[:8] == PNG and len(data) > 1000, path


# --- choosing the snapshots -------------------------------------------------------------------


def test_default_times_are_the_papers_four_half_seconds_apart():
    available = np.arange(0, 61) * 0.05  # 0 to 3 s every 0.05 s
    assert plot.pick_snapshots(available) == [10, 20, 30, 40]


def test_a_run_shorter_than_two_seconds_gets_four_evenly_spaced():
    assert plot.pick_snapshots([0.0, 0.3, 0.6, 0.9, 1.2]) == [1, 2, 3, 4]
    assert plot.pick_snapshots([0.0, 0.1, 0.25, 0.3, 0.41, 0.5, 0.62, 0.7, 0.8]) == [2, 4, 6, 8]


def test_asked_times_get_the_nearest_snapshot_each_once():
    available = [0.0, 0.1, 0.2, 0.3, 0.4]
    assert plot.pick_snapshots(available, [0.26, 0.04, 0.14]) == [3, 0, 1]
    assert plot.pick_snapshots(available, [0.1, 0.11, 0.4]) == [1, 4]


@pytest.mark.parametrize("t", [-0.01, 0.41, 5.0])
def test_a_time_outside_the_run_is_an_error_naming_it_and_the_range(t):
    with pytest.raises(CaseError, match=rf"time {t:g} s .*0 to 0\.4 s"):
        plot.pick_snapshots([0.0, 0.1, 0.2, 0.3, 0.4], [0.2, t])


# --- reading ----------------------------------------------------------------------------------


def test_tables_are_grouped_by_name_with_a_missing_value_as_nan(tmp_path):
    path = tmp_path / "probes.csv"
    path.write_text("step,time,probe,x,y,p,ux,uy\n"
                    "1,0.1,left,0.1,0.2,5,0,0\n1,0.1,gauge,0.3,0.41,,0,0\n"
                    "2,0.2,left,0.1,0.2,7,0,0\n2,0.2,gauge,0.3,0.43,,0,0\n3,0.3,le")
    table = plot.read_table(path, "probe")
    assert list(table) == ["left", "gauge"]
    np.testing.assert_array_equal(table["left"]["p"], [5.0, 7.0])
    np.testing.assert_array_equal(table["gauge"]["y"], [0.41, 0.43])
    assert np.isnan(table["gauge"]["p"]).all() and "probe" not in table["left"]
    with pytest.raises(CaseError, match="no column 'elevation'"):
        plot.read_table(path, "probe", ["p", "elevation"])


# --- the figures ------------------------------------------------------------------------------


def test_make_figures_writes_valid_pngs_in_out_figures(run):
    written = plot.make_figures(run)
    assert [p.name for p in written] == ["snapshots.png", "bodies.png", "body_forces.png", "walls.png"]
    for path in written:
        assert path.parent == run / "figures"
        assert_png(path)


def test_snapshot_panels_share_one_colour_scale_over_the_chosen_snapshots(run):
    index = read_pvd(run / "particles.pvd")
    picked = plot.pick_snapshots([t for t, _ in index], [0.004, 0.019])
    assert picked == [1, 4]
    snaps = [read_snapshot(index[k][1], index[k][0]) for k in picked]
    meshes = [plot.meshes_at({"walls": read_pvd(run / "walls.pvd")}, s.time) for s in snaps]
    fig = plot.snapshots_figure(snaps, meshes, 0.02)

    pressure = [meshio.read(index[k][1]).point_data["pressure"] for k in picked]
    lo, hi = min(p.min() for p in pressure), max(p.max() for p in pressure)
    assert hi > lo + 100.0  # hydrostatic: a real range to share
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in panels] == ["t = 0.005 s", "t = 0.02 s"]
    assert len(fig.axes) == len(panels) + 1  # one colourbar
    for ax, p, k in zip(panels, pressure, picked):
        (discs,) = [c for c in ax.collections if c.get_array() is not None]
        assert (discs.norm.vmin, discs.norm.vmax) == (lo, hi)
        np.testing.assert_array_equal(discs.get_array(), p)
        np.testing.assert_array_equal(discs.get_offsets(), meshio.read(index[k][1]).points[:, :2])
        assert len(ax.collections) == 2  # the wall's quads and the particles
    assert plot.pressure_limits(snaps) == (lo, hi)


def test_history_lines_are_the_tables_columns(run):
    rows = np.genfromtxt(run / "bodies.csv", delimiter=",", names=True, dtype=None, encoding=None)
    table = plot.read_table(run / "bodies.csv", "body")
    fig = plot.history_figure(table, plot.HISTORIES["body_forces.png"][1])
    for ax, col in zip(fig.axes, ["fx", "fy", "torque"]):
        (line,) = ax.get_lines()
        np.testing.assert_allclose(line.get_xdata(), rows["time"])
        np.testing.assert_allclose(line.get_ydata(), rows[col])
    assert len(rows) == 40


def test_probes_figure_when_the_run_has_probes(run, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(run, out, ignore=shutil.ignore_patterns("figures"))
    if not (out / "probes.csv").exists():
        (out / "probes.csv").write_text("step,time,probe,x,y,p,ux,uy\n"
                                        + "".join(f"{k},{k * 5e-4},mid,0.2,0.1,{3000 + k},0,0\n" for k in range(1, 41)))
    written = plot.make_figures(out, times=[0.0, 0.02], dest=tmp_path / "fig")
    assert tmp_path / "fig" / "probes.png" in written
    for path in written:
        assert_png(path)


def test_a_gif_movie_has_a_frame_per_snapshot(run, tmp_path):
    from PIL import Image

    written = plot.make_figures(run, movie="run.gif", dest=tmp_path)
    assert written[-1] == tmp_path / "run.gif"
    with Image.open(written[-1]) as gif:
        assert gif.format == "GIF" and gif.n_frames == len(snapshot_times(run))


# --- bad input --------------------------------------------------------------------------------


def test_bad_folders_times_and_movies_are_case_errors(run, tmp_path, monkeypatch):
    with pytest.raises(CaseError, match="no such folder"):
        plot.make_figures(tmp_path / "nothing")
    with pytest.raises(CaseError, match="no particles.pvd here"):
        plot.make_figures(tmp_path)
    with pytest.raises(CaseError, match=r"time 3 s is outside the run's snapshots, 0 to 0\.02 s"):
        plot.make_figures(run, times=[0.01, 3.0], dest=tmp_path / "fig")
    with pytest.raises(CaseError, match=r"\.gif or \.mp4"):
        plot.make_figures(run, movie="run.avi", dest=tmp_path / "fig")
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    with pytest.raises(CaseError, match="ffmpeg is not available; ask for a .gif"):
        plot.make_figures(run, movie="run.mp4", dest=tmp_path / "fig")
    assert not (tmp_path / "fig").exists()  # nothing drawn before the checks


def test_without_matplotlib_the_error_says_what_to_install(run, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(CaseError, match=r"pip install igcbsph\[plot\]"):
        plot.make_figures(run, dest=tmp_path)


# --- the command line -------------------------------------------------------------------------




def test_cli_plot_prints_the_paths_it_wrote(run, tmp_path):
    proc = igcbsph("plot", run, "--times", "0.01", "--dest", tmp_path / "fig", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    paths = [Path(line) for line in proc.stdout.splitlines()]
    assert [p.name for p in paths] == ["snapshots.png", "bodies.png", "body_forces.png", "walls.png"]
    for path in paths:
        assert_png(path)


@pytest.mark.parametrize("args", [["nothing"], [".", "--times", "1"], ["RUN", "--times", "1"], ["RUN", "--movie", "a.avi"]])
def test_cli_plot_bad_input_is_one_line_and_exit_2(run, tmp_path, args):
    proc = igcbsph("plot", *[run if a == "RUN" else a for a in args], cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("igcbsph: error:"), proc.stderr
