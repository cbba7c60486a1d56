"""Figures of a run's output folder: pressure snapshots as in the paper's Fig. 3, histories, a movie."""

from pathlib import Path

import numpy as np

from .errors import CaseError
from .run.results import (
    Snapshot,
    Snapshots,
    read_index,
    read_results,
    read_table,  # noqa: F401  (plot.read_table, as it was before run.results)
    read_vtu,
)

PAPER_TIMES = (0.5, 1.0, 1.5, 2.0)  # Fig. 3: four snapshots 0.5 s apart
MESH_SERIES = {"walls": ("0.85", "0.6"), "bodies": ("0.7", "0.45")}  # face, edge grey
HISTORIES = {  # figure: (table of the Results, [(column, axis label)])
    "bodies.png": ("bodies", [("x", "x [m]"), ("y", "y [m]"), ("theta", "theta [rad]")]),
    "body_forces.png": ("bodies", [("fx", "fx [N/m]"), ("fy", "fy [N/m]"), ("torque", "torque [N m/m]")]),
    "walls.png": ("walls", [("fx", "fx [N/m]"), ("fy", "fy [N/m]"), ("torque", "torque [N m/m]")]),
    "contacts.png": ("contacts", [("fx", "fx [N/m]"), ("fy", "fy [N/m]"), ("torque", "torque [N m/m]")]),
    "probes.png": ("probes", [("p", "p [Pa]"), ("y", "y [m] (gauge: surface)")]),
}
DPI = 150


# --- reading (the files themselves are read by run.results) -----------------------------------


def read_cells(path: Path) -> list[np.ndarray]:
    """The cells of a wall or body mesh as polygons, one (cells, corners, 2) array per cell type."""
    mesh = read_vtu(path)
    xy = mesh.points[:, :2]
    return [xy[block.data] for block in mesh.cells if block.type in ("quad", "triangle")]


def nearest(index: list[tuple[float, Path]], t: float) -> Path:
    return index[int(np.argmin([abs(s - t) for s, _ in index]))][1]


def spacing(run: dict, particles: Snapshots) -> float:
    """l0 from the case, else from the particles: mass per unit length is rho0 l0^2."""
    try:
        return float(run["case"]["fluid"]["spacing"])
    except (KeyError, TypeError, ValueError):
        first = particles[0]
        return float(np.sqrt(np.median(first.m / first.rho)))


# --- choosing ---------------------------------------------------------------------------------


def pick_snapshots(available, times=None) -> list[int]:
    """Indices of the snapshots nearest each time, each once, in the order asked.

    By default the paper's four times, 0.5 s apart from 0.5 s; a run that does not reach 2 s
    gets four evenly spaced over it instead (the last at its end). A time outside the run's
    snapshots is an error.
    """
    t = np.asarray(available, float)
    if len(t) == 0:
        raise CaseError("the run has no snapshots")
    lo, hi = float(t.min()), float(t.max())
    tol = 1e-9 * max(1.0, abs(hi))  # the PVD stores times to 10 digits
    if times is None:
        fits = lo - tol <= PAPER_TIMES[0] and PAPER_TIMES[-1] <= hi + tol
        times = PAPER_TIMES if fits else lo + (hi - lo) * np.arange(1, 5) / 4
    for s in times:
        if not lo - tol <= s <= hi + tol:
            raise CaseError(f"time {s:g} s is outside the run's snapshots, {lo:g} to {hi:g} s")
    picked = []
    for s in times:
        k = int(np.argmin(np.abs(t - s)))
        if k not in picked:
            picked.append(k)
    return picked


def pressure_limits(snapshots: list[Snapshot]) -> tuple[float, float]:
    """The one colour scale of a set of panels: the pressure's range over all of them."""
    return min(float(s.p.min(initial=np.inf)) for s in snapshots), max(float(s.p.max(initial=-np.inf)) for s in snapshots)


def bounds(snapshots: list[Snapshot], meshes: list[dict], margin: float) -> tuple[float, float, float, float]:
    """x and y limits holding every particle and cell, with a margin."""
    pts = [s.x for s in snapshots] + [poly.reshape(-1, 2) for m in meshes for polys in m.values() for poly in polys]
    xy = np.concatenate(pts)
    (x0, y0), (x1, y1) = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    return float(x0), float(x1), float(y0), float(y1)


def meshes_at(indices: dict, t: float) -> dict[str, list[np.ndarray]]:
    """The wall and body cells at the mesh snapshot nearest t."""
    return {name: read_cells(nearest(index, t)) for name, index in indices.items() if index}


# --- drawing ----------------------------------------------------------------------------------


def _require_matplotlib():
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise CaseError("figures need matplotlib: pip install igcbsph[plot]") from None


def _figure(**kw):
    """A figure drawn by Agg, outside pyplot: no window, no global state."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(layout="constrained", **kw)
    FigureCanvasAgg(fig)
    return fig


def draw_panel(ax, snap: Snapshot, meshes: dict, l0: float, norm, limits):
    """Particles as discs of diameter l0 coloured by pressure, over the wall and body cells."""
    from matplotlib.collections import EllipseCollection, PolyCollection

    for name, polys in meshes.items():
        face, edge = MESH_SERIES[name]
        for verts in polys:
            ax.add_collection(PolyCollection(verts, facecolor=face, edgecolor=edge, linewidth=0.3, zorder=1))
    # widths in data units, so that the particles tile at any figure size
    discs = EllipseCollection(l0, l0, 0.0, units="xy", offsets=snap.x, offset_transform=ax.transData,
                              cmap="viridis", norm=norm, zorder=2)
    discs.set_array(snap.p)
    ax.add_collection(discs)
    ax.set_xlim(limits[0], limits[1])
    ax.set_ylim(limits[2], limits[3])
    ax.set_aspect("equal")
    ax.set_title(f"t = {snap.time:.3g} s")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return discs


def snapshots_figure(snapshots: list[Snapshot], meshes: list[dict], l0: float, title=""):
    """Panels of the pressure at each snapshot, with one colour scale and one colourbar."""
    from matplotlib.colors import Normalize

    norm = Normalize(*pressure_limits(snapshots))
    limits = bounds(snapshots, meshes, l0)
    ncols = min(len(snapshots), 4)
    nrows = -(-len(snapshots) // ncols)
    aspect = (limits[3] - limits[2]) / (limits[1] - limits[0])
    fig = _figure(figsize=(3.0 * ncols + 1.2, 3.0 * nrows * aspect + 0.8))
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    for ax, snap, cells in zip(axes.flat, snapshots, meshes):
        discs = draw_panel(ax, snap, cells, l0, norm, limits)
        ax.label_outer()
    for ax in axes.flat[len(snapshots):]:
        ax.set_visible(False)
    fig.colorbar(discs, ax=axes, label="pressure [Pa]", shrink=0.9)
    if title:
        fig.suptitle(title)
    return fig


def history_figure(table: dict[str, dict[str, np.ndarray]], columns: list[tuple[str, str]], title=""):
    """Stacked axes, one per column, each with a line per wall, body or probe against time."""
    fig = _figure(figsize=(7.0, 2.0 * len(columns) + 0.6))
    axes = fig.subplots(len(columns), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (col, label) in zip(axes, columns):
        for name, rows in table.items():
            # a table with steps missing (a contact's: only while the pair touches) is drawn with
            # its gaps, not joined across them
            gap = np.flatnonzero(np.diff(rows["step"]) > 1) + 1
            ax.plot(np.insert(rows["time"], gap, np.nan), np.insert(rows[col], gap, np.nan), lw=1.0, label=name)
        ax.set_ylabel(label)
        ax.ticklabel_format(axis="y", useOffset=False)  # positions read as they are, not as offsets
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    return fig


def movie_writer(path: Path, fps: int):
    """PillowWriter for .gif, FFMpegWriter for .mp4 where ffmpeg is installed."""
    from matplotlib import animation

    suffix = path.suffix.lower()
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise CaseError(f"{path}: ffmpeg is not available; ask for a .gif")
        return animation.FFMpegWriter(fps=fps)
    raise CaseError(f"{path}: a movie is .gif or .mp4, not '{path.suffix}'")


def write_movie(path: Path, particles: Snapshots, mesh_indices: dict, l0: float, title=""):
    """Every pressure snapshot as a frame, on one colour scale; real time where it allows."""
    from matplotlib.colors import Normalize

    times = particles.time
    writer = movie_writer(path, fps=_fps(times))
    lo, hi, box = np.inf, -np.inf, []
    for snap in particles:  # first pass, one snapshot at a time: the colour scale and the extent
        p0, p1 = pressure_limits([snap])
        lo, hi = min(lo, p0), max(hi, p1)
        box.append(bounds([snap], [meshes_at(mesh_indices, snap.time)], l0))
    box = np.array(box)
    limits = (box[:, 0].min(), box[:, 1].max(), box[:, 2].min(), box[:, 3].max())
    norm = Normalize(lo, hi)
    aspect = (limits[3] - limits[2]) / (limits[1] - limits[0])
    fig = _figure(figsize=(6.0, 6.0 * aspect + 0.6))
    ax = fig.add_subplot()
    discs = draw_panel(ax, particles[0], meshes_at(mesh_indices, times[0]), l0, norm, limits)
    fig.colorbar(discs, ax=ax, label="pressure [Pa]", shrink=0.9)
    if title:
        fig.suptitle(title)
    with writer.saving(fig, str(path), dpi=100):
        for snap in particles:
            ax.clear()
            draw_panel(ax, snap, meshes_at(mesh_indices, snap.time), l0, norm, limits)
            writer.grab_frame()
    return path


def _fps(times):
    """Frames per second so the movie plays in real time, kept between 1 and 30."""
    gaps = np.diff(times)
    gaps = gaps[gaps > 0]
    return int(np.clip(round(1.0 / np.median(gaps)), 1, 30)) if len(gaps) else 1


# --- the command ------------------------------------------------------------------------------


def make_figures(out: Path, times: list[float] | None = None, movie: str | None = None,
                 dest: Path | None = None) -> list[Path]:
    """Write the figures of the run in OUT to DEST (default OUT/figures); return their paths."""
    out = Path(out)
    res = read_results(out)  # a bad folder, index, table or run.json fails before any drawing
    dest = Path(dest) if dest is not None else out / "figures"
    _require_matplotlib()
    movie_path = None
    if movie:
        movie_path = Path(movie) if Path(movie).is_absolute() else dest / movie
        movie_writer(movie_path, fps=1)  # a wrong suffix or a missing ffmpeg fails before any drawing
    picked = pick_snapshots(res.particles.time, times)
    for folder in {dest, movie_path.parent if movie_path else dest}:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise CaseError(f"{folder}: figure folder cannot be created: {exc.strerror}") from None

    title = res.run.get("case", {}).get("case", {}).get("name", out.name)
    l0 = spacing(res.run, res.particles)
    mesh_indices = {name: read_index(out, name) for name in MESH_SERIES}
    snaps = [res.particles[k] for k in picked]
    meshes = [meshes_at(mesh_indices, s.time) for s in snaps]
    written = [_save(snapshots_figure(snaps, meshes, l0, title), dest / "snapshots.png")]
    for png, (table, columns) in HISTORIES.items():
        rows = {name: vars(t) for name, t in getattr(res, table).items()}
        if rows:
            written.append(_save(history_figure(rows, columns, title), dest / png))
    if movie_path is not None:
        written.append(write_movie(movie_path, res.particles, mesh_indices, l0, title))
    return written


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path
