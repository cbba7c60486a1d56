"""Writing results: VTU snapshots indexed by a PVD file, CSV tables and run.json, all atomically."""

import json
import os
from pathlib import Path

import meshio
import numpy as np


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

    def __init__(self, path: Path, columns: list[str]):
        self.path = Path(path)
        self.fh = open(self.path, "w")
        self.fh.write(",".join(columns) + "\n")

    def row(self, values):
        self.fh.write(",".join(f"{v:.12g}" if isinstance(v, float) else str(v) for v in values) + "\n")

    def flush(self):
        self.fh.flush()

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
