"""Everything a run leaves in its folder as it goes: snapshots (.pvd/.vtu) and per-step tables (.csv)."""

from pathlib import Path

import numpy as np

from ..model import Model
from ..walls.motion import place
from .output import CsvLog, SnapshotSeries, particle_cells
from .probes import Probes


class Writers:
    """Everything a run leaves in OUT: snapshots (.pvd/.vtu) and per-step tables (.csv).

    resume=(step, time) continues the files of a run from its checkpoint at that step.
    """

    def __init__(self, out: Path, model: Model, probes: Probes | None, resume=None):
        self.out = out
        upto = resume[0] if resume else None
        B = model.boundary
        body_parts = {b.part for b in model.bodies}
        self.wall_parts = [k for k in range(len(B.parts)) if k not in body_parts] if B else []
        self.body_list = model.bodies
        self.particles = SnapshotSeries(out, "particles")
        self.walls = SnapshotSeries(out, "walls") if self.wall_parts else None
        self.bodies = SnapshotSeries(out, "bodies") if self.body_list else None
        if resume:
            for series in (self.particles, self.walls, self.bodies):
                if series:
                    series.resume(resume[1])

        def table(name, columns, wanted):
            return CsvLog(out / name, columns, upto) if wanted else None

        self.walls_csv = table("walls.csv", ["step", "time", "wall", "fx", "fy", "torque"], self.wall_parts)
        self.bodies_csv = table(
            "bodies.csv", ["step", "time", "body", "x", "y", "theta", "vx", "vy", "omega", "fx", "fy", "torque"], self.body_list
        )
        self.probes = probes
        self.probes_csv = table("probes.csv", ["step", "time", "probe", "x", "y", "p", "ux", "uy"], probes)
        # one row per touching pair and step: the force on body from other, its moment about
        # the body's centroid
        self.contacts_csv = table("contacts.csv", ["step", "time", "body", "other", "fx", "fy", "torque"],
                                  model.contacts is not None)

    def snapshot(self, model, particles, t):
        self.particles_only(particles, t)
        if self.walls:
            self._meshes(self.walls, model, self.wall_parts, t)
        if self.bodies:
            self._meshes(self.bodies, model, [b.part for b in self.body_list], t)

    def particles_only(self, P, t):
        self.particles.write(
            t, P.x, particle_cells(P.n),
            point_data={
                "pressure": P.p.astype(np.float64),
                "velocity": P.u.astype(np.float64),
                "density": P.rho.astype(np.float64),
                "mass": P.m.astype(np.float64),
                "free_surface": P.surface.astype(np.float64),
            },
        )

    def _meshes(self, series, model, part_ids, t):
        """The cells of the given parts where they are now, with the integration-point pressure."""
        B = model.boundary
        p_wall = model.p_wall
        pts, cells, pressure = [], [], []
        offset = 0
        for k in part_ids:
            part = B.parts[k]
            pts.append(place(part.mesh.points, part.ref0, part.state))
            cp = np.zeros(len(part.mesh.cells))
            cnt = np.zeros(len(part.mesh.cells))
            np.add.at(cp, B.cell[part.ips], p_wall[part.ips])
            np.add.at(cnt, B.cell[part.ips], 1.0)
            cells.append(("quad" if part.mesh.cell_type == "quad" else "triangle", part.mesh.cells + offset))
            pressure.append(np.where(cnt > 0, cp / np.maximum(cnt, 1), 0.0))
            offset += len(part.mesh.points)
        series.write(t, np.concatenate(pts), cells, cell_data={"pressure": pressure})

    def rows(self, model):
        """One row per wall, per body and per probe for the step just taken."""
        k, t = model.step, model.time
        loads = model.with_contact(model.forces)  # a wall's load: the fluid's and the contacts' reactions
        for w in self.wall_parts:
            fx, fy, tq = loads[w]
            self.walls_csv.row([k, t, model.boundary.parts[w].name, fx, fy, tq])
        for b in self.body_list:
            fx, fy, tq = model.forces[b.part]
            s = model.boundary.parts[b.part].state
            x = b.props.centroid + s.c
            self.bodies_csv.row([k, t, b.name, x[0], x[1], s.theta, s.v[0], s.v[1], s.omega, fx, fy, tq])
        if self.contacts_csv:
            parts = model.boundary.parts
            for c in model.contact_forces:
                self.contacts_csv.row([k, t, parts[c.body].name, parts[c.other].name, c.force[0], c.force[1], c.torque])
        self.probe_rows(model)

    def probe_rows(self, model):
        if self.probes:
            for row in self.probes.sample(model.particles, model.c):
                self.probes_csv.row([model.step, model.time, *row])

    def flush(self, sync=False):
        for log in (self.walls_csv, self.bodies_csv, self.probes_csv, self.contacts_csv):
            if log:
                log.flush(sync)
