"""Reading a run's output folder back for scripts: its time series as numpy arrays.

    from igcbsph.run.results import read_results
    res = read_results("out")
    res.particles.time             # (n,) snapshot times [s], from particles.pvd
    res.particles.at(0.5)          # one Snapshot, the one nearest 0.5 s (reads one .vtu)
    res.particles[-1].x            # (N, 2) positions at the last snapshot
    res.particles.x                # (n, N, 2): every snapshot, read and stacked on first use
    res.bodies["cylinder"].y       # (rows,) per-step tables from bodies/walls/probes.csv
    res.run["status"]              # run.json as a dict

Snapshots are read lazily: read_results reads only the PVD index, the CSV tables and run.json;
a snapshot's .vtu is read when it is asked for (an index, at(t), iteration), and the stacked
arrays (x, u, p, rho, m, free_surface) read every snapshot once and keep them, which suits
short runs; for a long one, iterate or use at(t). Every array is float64, but the tables' step
column, which is int64. Bad or missing files are CaseErrors naming the file.
"""

import csv
import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from xml.etree.ElementTree import ParseError

import meshio
import numpy as np

from ..errors import CaseError
from .output import read_pvd

POINT_DATA = {"p": "pressure", "u": "velocity", "rho": "density", "m": "mass", "free_surface": "free_surface"}


# --- snapshots --------------------------------------------------------------------------------


@dataclass
class Snapshot:
    """The particles at one output time."""

    time: float  # [s]
    x: np.ndarray  # (N, 2) positions [m]
    u: np.ndarray  # (N, 2) velocities [m/s]
    p: np.ndarray  # (N,) pressure [Pa]
    rho: np.ndarray  # (N,) density [kg/m^3]
    m: np.ndarray  # (N,) mass per unit length [kg/m]
    free_surface: np.ndarray  # (N,) 1.0 on the free surface, else 0.0


def read_index(out, name: str, required=False) -> list[tuple[float, Path]]:
    """(time, vtu path) of the series OUT/NAME.pvd; [] where it is absent and not required."""
    path = Path(out) / f"{name}.pvd"
    if not path.is_file():
        if required:
            raise CaseError(f"{out}: no {name}.pvd here; is it a run's output folder?")
        return []
    try:
        index = read_pvd(path)
    except (ParseError, TypeError, ValueError) as exc:
        raise CaseError(f"{path}: not a readable PVD file: {exc}") from None
    if required and not index:
        raise CaseError(f"{path}: lists no snapshots")
    return index


def read_vtu(path) -> meshio.Mesh:
    try:
        return meshio.read(path)
    except Exception as exc:  # meshio raises many kinds; the user needs the file and the reason
        raise CaseError(f"{path}: cannot be read: {exc}") from None


def _no_points(path) -> bool:
    """A .vtu of a run without fluid (a dry case): meshio cannot read one with no points."""
    try:
        with open(path, "rb") as fh:
            return b'NumberOfPoints="0"' in fh.read(4096)
    except OSError:
        return False


def read_snapshot(path, time: float) -> Snapshot:
    """The particles of one .vtu written by the run."""
    if _no_points(path):
        return Snapshot(float(time), np.zeros((0, 2)), **{f: np.zeros((0, 2) if f == "u" else 0) for f in POINT_DATA})
    mesh = read_vtu(path)
    data = {}
    for key, name in POINT_DATA.items():
        if name not in mesh.point_data:
            raise CaseError(f"{path}: no point data '{name}'")
        data[key] = np.asarray(mesh.point_data[name], np.float64)
    return Snapshot(float(time), np.asarray(mesh.points[:, :2], np.float64), **data)


class Snapshots:
    """The particle snapshots of a run: times from particles.pvd, each .vtu read when asked for."""

    def __init__(self, index: list[tuple[float, Path]]):
        self.time = np.array([t for t, _ in index], np.float64)
        self.files = [Path(f) for _, f in index]
        self._stacked = None

    def __len__(self):
        return len(self.files)

    def __getitem__(self, k: int) -> Snapshot:
        k = range(len(self))[k]  # negative indices; an IndexError past the end
        return read_snapshot(self.files[k], self.time[k])

    def __iter__(self):
        """One snapshot at a time, in order: a long run without holding it all."""
        for k in range(len(self)):
            yield self[k]

    def nearest(self, t: float) -> int:
        """Index of the snapshot nearest time t (the earlier one on a tie)."""
        return int(np.argmin(np.abs(self.time - t)))

    def at(self, t: float) -> Snapshot:
        """The snapshot nearest time t; reads that one file only."""
        return self[self.nearest(t)]

    def load(self) -> dict[str, np.ndarray]:
        """Every snapshot read and stacked, (n, N, ...) per field; kept for later calls."""
        if self._stacked is None:
            snaps = list(self)
            counts = {len(s.x) for s in snaps}
            if len(counts) > 1:
                k = next(k for k, s in enumerate(snaps) if len(s.x) != len(snaps[0].x))
                raise CaseError(f"{self.files[k]}: {len(snaps[k].x)} particles, but {self.files[0].name} "
                                f"has {len(snaps[0].x)}; snapshots of different sizes do not stack")
            self._stacked = {f: np.stack([getattr(s, f) for s in snaps]) for f in ("x", *POINT_DATA)}
        return self._stacked

    x = property(lambda self: self.load()["x"], doc="(n, N, 2) positions [m]")
    u = property(lambda self: self.load()["u"], doc="(n, N, 2) velocities [m/s]")
    p = property(lambda self: self.load()["p"], doc="(n, N) pressure [Pa]")
    rho = property(lambda self: self.load()["rho"], doc="(n, N) density [kg/m^3]")
    m = property(lambda self: self.load()["m"], doc="(n, N) mass per unit length [kg/m]")
    free_surface = property(lambda self: self.load()["free_surface"], doc="(n, N) 1.0 on the free surface")


# --- tables -----------------------------------------------------------------------------------


def read_table(path, key: str, needed=(), also=None) -> dict[str, dict[str, np.ndarray]]:
    """A per-step CSV table as {name: {column: values}}, grouped by the column `key` in order seen.

    An empty value is NaN. A last line without its newline is a row the run was writing (or was
    cut short by a crash) and is left out; any other row of the wrong length or with a value
    that is not a number is an error naming the file and line. also: a second name column,
    joined to the key's as 'key / also' (contacts.csv: the body and what it touches).
    """
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            text = fh.read()
    except OSError as exc:
        raise CaseError(f"{path}: cannot be read: {exc.strerror}") from None
    if not text:  # created, nothing flushed yet
        return {}
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()  # the text ended with a newline
    elif lines:
        lines.pop()  # a row still being written
    rows = list(csv.reader(lines))
    for col in (key, "time", *needed, *([also] if also else [])):
        if not rows or col not in rows[0]:
            raise CaseError(f"{path}: no column '{col}' in its header")
    header, k = rows[0], rows[0].index(key)
    k2 = header.index(also) if also else -1
    columns = [c for c in header if c not in (key, also)]
    groups: dict[str, list] = {}
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise CaseError(f"{path}: line {line}: {len(row)} values, the header has {len(header)}")
        try:
            values = [float(v) if v else np.nan for i, v in enumerate(row) if i not in (k, k2)]
        except ValueError:
            raise CaseError(f"{path}: line {line}: a value is not a number") from None
        groups.setdefault(row[k] if k2 < 0 else f"{row[k]} / {row[k2]}", []).append(values)
    return {name: dict(zip(columns, np.array(v, np.float64).T)) for name, v in groups.items()}


@dataclass
class WallTable:
    """walls.csv, one wall: the force of the fluid and of the bodies touching it, and its torque
    about the reference point, per step."""

    step: np.ndarray
    time: np.ndarray  # [s]
    fx: np.ndarray  # [N/m]
    fy: np.ndarray
    torque: np.ndarray  # [N m/m]


@dataclass
class BodyTable:
    """bodies.csv, one body: its centroid, angle, velocities and the fluid's load on it, per step."""

    step: np.ndarray
    time: np.ndarray  # [s]
    x: np.ndarray  # centroid [m]
    y: np.ndarray
    theta: np.ndarray  # [rad]
    vx: np.ndarray  # [m/s]
    vy: np.ndarray
    omega: np.ndarray  # [rad/s]
    fx: np.ndarray  # [N/m]
    fy: np.ndarray
    torque: np.ndarray  # [N m/m]


@dataclass
class ContactTable:
    """contacts.csv, one pair 'body / other': the contact force on the body from the other and
    its moment about the body's centroid, at the steps they touch."""

    step: np.ndarray
    time: np.ndarray  # [s]
    fx: np.ndarray  # [N/m]
    fy: np.ndarray
    torque: np.ndarray  # [N m/m]


@dataclass
class ProbeTable:
    """probes.csv, one probe: where it sampled (a gauge: the surface on its line) and what, per step."""

    step: np.ndarray
    time: np.ndarray  # [s]
    x: np.ndarray  # [m]
    y: np.ndarray
    p: np.ndarray  # [Pa]
    ux: np.ndarray  # [m/s]
    uy: np.ndarray


def read_tables(path, key: str, kind, also=None) -> dict:
    """{name: kind} from OUT/*.csv; {} where the file is absent."""
    path = Path(path)
    if not path.is_file():
        return {}
    names = [f.name for f in fields(kind)]
    groups = read_table(path, key, names, also)
    tables = {}
    for name, cols in groups.items():
        step = cols["step"]
        if not np.all(np.isfinite(step)) or np.any(step != np.round(step)):
            raise CaseError(f"{path}: {key} '{name}': a step that is not a whole number")
        tables[name] = kind(step=step.astype(np.int64), **{c: cols[c] for c in names if c != "step"})
    return tables


# --- the folder -------------------------------------------------------------------------------


def read_run(out) -> dict:
    """run.json as a dict; {} where it is absent."""
    path = Path(out) / "run.json"
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise CaseError(f"{path}: not readable JSON: {exc}") from None
    if not isinstance(data, dict):
        raise CaseError(f"{path}: not a JSON object")
    return data


@dataclass
class Results:
    """What a run left in its output folder."""

    out: Path
    particles: Snapshots
    bodies: dict[str, BodyTable]
    walls: dict[str, WallTable]
    probes: dict[str, ProbeTable]
    run: dict
    contacts: dict[str, ContactTable] = field(default_factory=dict)


def read_results(out) -> Results:
    """The run in folder OUT: snapshot index, tables and metadata (the snapshots read lazily)."""
    out = Path(out)
    if not out.is_dir():
        raise CaseError(f"{out}: no such folder")
    return Results(
        out=out,
        particles=Snapshots(read_index(out, "particles", required=True)),
        bodies=read_tables(out / "bodies.csv", "body", BodyTable),
        walls=read_tables(out / "walls.csv", "wall", WallTable),
        probes=read_tables(out / "probes.csv", "probe", ProbeTable),
        run=read_run(out),
        contacts=read_tables(out / "contacts.csv", "body", ContactTable, also="other"),
    )
