"""Writing results: VTU snapshots indexed by a PVD file, CSV tables and run.json, all atomically."""

import json
import os
from pathlib import Path

import meshio
import numpy as np

from ..errors import CaseError


def atomic_write_text(path: Path, text: str):
    """Write to a temporary file and rename it over path, so a crash never leaves half a file."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


class SnapshotSeries:
    """OUT/NAME.pvd indexing NAME_0000.vtu, ...; each DataSet's timestep is the simulated time [s]."""

    def __init__(self, folder: Path, name: str):
        self.folder = Path(folder)
        self.name = name
        self.entries: list[tuple[float, str]] = []

    def resume(self, upto: float):
        """Continue an existing series: keep its snapshots up to time upto (those after it are
        from beyond the checkpoint and will be written again)."""
        pvd = self.folder / f"{self.name}.pvd"
        if pvd.exists():
            self.entries = [(t, f.name) for t, f in read_pvd(pvd) if t <= upto * (1 + 1e-12) + 1e-300]
        self._write_pvd()

    def write(self, t: float, points: np.ndarray, cells: list, point_data=None, cell_data=None):
        fname = f"{self.name}_{len(self.entries):05d}.vtu"
        pts = np.zeros((len(points), 3))
        pts[:, : points.shape[1]] = points
        mesh = meshio.Mesh(pts, cells, point_data=point_data or {}, cell_data=cell_data or {})
        tmp = self.folder / (fname + ".tmp.vtu")
        meshio.write(tmp, mesh, file_format="vtu", binary=True)
        os.replace(tmp, self.folder / fname)
        self.entries.append((t, fname))
        self._write_pvd()

    def _write_pvd(self):
        rows = "\n".join(
            f'    <DataSet timestep="{t:.10g}" group="" part="0" file="{f}"/>' for t, f in self.entries
        )
        text = (
            '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n"
        )
        atomic_write_text(self.folder / f"{self.name}.pvd", text)


def particle_cells(n):
    """One VTK vertex per particle, so ParaView shows the points without a glyph filter."""
    return [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]


def read_pvd(path) -> list[tuple[float, Path]]:
    """(time, vtu path) of each snapshot in a PVD file."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), path.parent / d.get("file")) for d in root.iter("DataSet")]


class CsvLog:
    """A CSV table appended row by row and flushed, so what was written survives a crash."""

    def __init__(self, path: Path, columns: list[str], upto_step: int | None = None):
        """A new table, or (upto_step given) the existing one cut after the rows of that step."""
        self.path = Path(path)
        header = ",".join(columns) + "\n"
        if upto_step is None or not self.path.exists():
            self.fh = open(self.path, "w")
            self.fh.write(header)
            return
        kept = [header]
        with open(self.path) as fh:
            lines = fh.readlines()
        for line in lines[1:]:
            fields = line.rstrip("\n").split(",")
            # a row cut short by a crash, or one from beyond the checkpoint, goes
            if not line.endswith("\n") or len(fields) != len(columns) or int(fields[0]) > upto_step:
                break
            kept.append(line)
        atomic_write_text(self.path, "".join(kept))
        self.fh = open(self.path, "a")

    def row(self, values):
        self.fh.write(",".join(f"{v:.12g}" if isinstance(v, float) else str(v) for v in values) + "\n")

    def flush(self, sync=False):
        self.fh.flush()
        if sync:
            os.fsync(self.fh.fileno())

    def close(self):
        self.fh.close()


def write_json(path: Path, data: dict):
    atomic_write_text(Path(path), json.dumps(data, indent=2, default=_plain) + "\n")


def _plain(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return v.item()
    raise TypeError(f"cannot write {type(v)} to JSON")


RUN_FILES = ("run.json", "particles.pvd", "checkpoint.npz")


def prepare_out(out: Path, overwrite: bool):
    """A writable output folder for a fresh run: an earlier run's results there are an error,
    or with overwrite removed."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CaseError(f"{out}: output folder cannot be created: {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise CaseError(f"{out}: output folder is not writable")
    held = [f for f in RUN_FILES if (out / f).exists()]
    if held and not overwrite:
        raise CaseError(f"{out}: holds the results of another run ({held[0]}); overwrite it (--overwrite) or choose another folder (--out)")
    if overwrite:
        for pattern in ("particles*", "walls*", "bodies*", "probes.csv", "checkpoint.npz*", "log.txt", "run.json"):
            for f in out.glob(pattern):
                f.unlink()
