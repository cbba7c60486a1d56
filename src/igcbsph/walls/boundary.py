"""Walls and bodies as integration points of their cells, with closest surface points and ghosts."""

from dataclasses import dataclass, field

import numpy as np

from ..errors import CaseError
from . import meshes
from .motion import (
    RigidState,
    moves,
    place,
    point_kinematics,
    prescribed,
    rotation,
    tangential,
)
from .quadrature import centroid, integration_points
from .surface import (
    closest_points,
    ghost_points,
    inside,
    nearest_segment,
    outward_normals,
    segments,
)


@dataclass
class Part:
    """One wall or body: its mesh in the reference configuration and how it moves."""

    name: str
    mesh: meshes.Mesh
    ref0: np.ndarray  # reference point (torque, rotation) in the reference configuration
    no_slip: bool
    n_ip: int
    surface_velocity: np.ndarray
    motion: object | None  # case-file motion; None for a body moved by the fluid
    segments0: np.ndarray  # fluid-facing surface segments, reference configuration
    all_segments0: np.ndarray  # every boundary segment (for inside tests)
    ips: slice = field(default_factory=lambda: slice(0, 0))  # its integration points in the Boundary arrays
    state: RigidState = field(default_factory=RigidState.rest)


@dataclass
class Boundary:
    """Integration points k of all parts that lie within r_e of their surface.

    Reference-configuration arrays end in 0; x, s, n, xg, v, a are current. d = 2 d_w is the
    integration-point-to-ghost distance of (26); w = H_m |J_cm| the area each point stands for.
    face_mid and face_n are the midpoint and unit normal of the surface face that holds s (the
    moment of the pressure over the surface, coupling.torque = 'normal').
    """

    parts: list
    X0: np.ndarray
    S0: np.ndarray
    N0: np.ndarray
    d: np.ndarray
    w: np.ndarray
    part: np.ndarray
    cell: np.ndarray
    no_slip: np.ndarray
    FM0: np.ndarray = None
    FN0: np.ndarray = None
    x: np.ndarray = None
    s: np.ndarray = None
    n: np.ndarray = None
    xg: np.ndarray = None
    v: np.ndarray = None
    a: np.ndarray = None
    face_mid: np.ndarray = None
    face_n: np.ndarray = None
    placed: dict = field(default_factory=dict, repr=False)  # part -> the state it was last placed in

    @property
    def size(self):
        return len(self.w)

    @property
    def static(self):
        """No part moves: every part a wall whose motion, if any, only slides its surface."""
        return all(p.motion is not None and not moves(p.motion) for p in self.parts)

    def set_time(self, t):
        """Prescribed parts move to time t; bodies keep the state their dynamics gave them."""
        for p in self.parts:
            if p.motion is not None:
                p.state.assign(prescribed(p.motion, t))
        self.place()

    def place(self):
        """Current positions, normals, ghosts and surface kinematics from every part's state.
        Only the parts whose state changed since the last call are placed again (the fixed walls
        hold most points, and the coupled solve sets the bodies' accelerations twice a step);
        the arrays are new ones, so a reference to the old ones keeps the old values."""
        keys = [(p.state.c.copy(), p.state.theta, p.state.v.copy(), p.state.omega, p.state.a.copy(), p.state.alpha)
                for p in self.parts]
        first = self.x is None
        moved = [i not in self.placed or not all(np.array_equal(u, w) for u, w in zip(self.placed[i], key))
                 for i, key in enumerate(keys)]
        if not any(moved):
            return
        fields = ("x", "s", "n", "v", "a", "face_mid", "face_n", "xg")
        arrays = {f: np.empty_like(self.X0) if first else getattr(self, f).copy() for f in fields}
        x, s, n, v, a = (arrays[f] for f in ("x", "s", "n", "v", "a"))
        for i, p in enumerate(self.parts):
            if not moved[i]:
                continue
            self.placed[i] = keys[i]
            k = p.ips
            R = rotation(p.state.theta)
            x[k] = place(self.X0[k], p.ref0, p.state)
            s[k] = place(self.S0[k], p.ref0, p.state)
            n[k] = self.N0[k] @ R.T
            arrays["face_mid"][k] = place(self.FM0[k], p.ref0, p.state)
            arrays["face_n"][k] = self.FN0[k] @ R.T
            v[k], a[k] = point_kinematics(s[k], p.ref0, p.state)
            # a surface velocity slides the material along the surface: a wall that stays in
            # place has no normal velocity, so only its tangential part enters (26)-(30)
            v[k] += tangential(p.surface_velocity, n[k])
            arrays["xg"][k] = ghost_points(x[k], s[k])
        for f in fields:
            setattr(self, f, arrays[f])

    def part_segments(self, p):
        """Current boundary segments of part p (for inside tests)."""
        seg = p.all_segments0.reshape(-1, 2)
        return place(seg, p.ref0, p.state).reshape(-1, 2, 2)




def make_part(name, mesh, no_slip, n_ip, reference, motion, surface_velocity, r_e, where, periodic_cut):
    mesh = meshes.check_cells(mesh)
    if mesh.cell_type == "quad" and n_ip not in (1, 4) or mesh.cell_type == "triangle" and n_ip not in (1, 3):
        raise CaseError(f"{where}.integration_points: {n_ip} is not a rule for {mesh.cell_type} cells (quad: 1 or 4, triangle: 1 or 3)")
    all_seg = segments(mesh)
    seg = all_seg
    if periodic_cut is not None:
        # faces on a periodic boundary of the domain are cuts, not surfaces: the wall goes on
        # through them (a channel wall spanning the periodic length)
        lower, upper, periodic = periodic_cut
        cut = np.zeros(len(seg), dtype=np.bool_)
        for a in range(2):
            if periodic[a]:
                for edge in (lower[a], upper[a]):
                    tol = 1e-9 * max(1.0, abs(upper[a] - lower[a]))
                    cut |= (np.abs(seg[:, 0, a] - edge) < tol) & (np.abs(seg[:, 1, a] - edge) < tol)
        seg = seg[~cut]
    if len(seg) == 0:
        raise CaseError(f"{where}: no face of the mesh has fluid within r_e of it")
    ref0 = (np.array(reference, dtype=np.float64) if reference is not None
            else centroid(integration_points(mesh.points, mesh.cells, mesh.cell_type, 1)))
    return Part(name, mesh, ref0, no_slip, n_ip, np.asarray(surface_velocity, dtype=np.float64), motion, seg, all_seg)


def faces_of(s, n, seg):
    """Midpoint and unit normal (oriented as n) of the segment each surface point s lies on."""
    face = nearest_segment(s, seg)
    a, b = seg[face, 0], seg[face, 1]
    normal = -outward_normals(seg[face])  # the left of each edge, then oriented as n
    normal *= np.where(np.sum(normal * n, axis=1) < 0.0, -1.0, 1.0)[:, None]
    return 0.5 * (a + b), normal


def assemble(parts, r_e) -> Boundary:
    """Integration points near each part's surface, with their surface points and normals."""
    X, S, N, D, W, P, C, NS, FM, FN = [], [], [], [], [], [], [], [], [], []
    start = 0
    for k, p in enumerate(parts):
        ip = integration_points(p.mesh.points, p.mesh.cells, p.mesh.cell_type, p.n_ip)
        s, n, dw = closest_points(ip.x, p.segments0, search_radius=r_e)
        keep = dw < r_e  # deeper points are beyond every fluid particle's support
        X.append(ip.x[keep])
        S.append(s[keep])
        N.append(n[keep])
        D.append(2.0 * dw[keep])
        W.append(ip.w[keep])
        C.append(ip.cell[keep])
        P.append(np.full(keep.sum(), k, dtype=np.int64))
        NS.append(np.full(keep.sum(), p.no_slip))
        mid, normal = faces_of(s[keep], n[keep], p.segments0)
        FM.append(mid)
        FN.append(normal)
        p.ips = slice(start, start + int(keep.sum()))
        start += int(keep.sum())
    cat = np.concatenate
    b = Boundary(parts, cat(X), cat(S), cat(N), cat(D), cat(W), cat(P), cat(C), cat(NS).astype(np.bool_), cat(FM), cat(FN))
    b.place()
    return b


def drop_covered_faces(parts, l0):
    """A face that lies against another wall (a lid on the side walls of a tank) is no surface:
    the fluid can never be in front of it."""
    for p in parts:
        seg = p.segments0
        mid = 0.5 * (seg[:, 0] + seg[:, 1])
        front = mid + 1e-3 * l0 * outward_normals(seg)
        covered_by_other = np.zeros(len(seg), dtype=np.bool_)
        for other in parts:
            if other is not p:
                covered_by_other |= inside(front, other.all_segments0)
        p.segments0 = seg[~covered_by_other]


def overlapping(boundary):
    """(body, other) names of the first free body and part whose cells overlap, or None."""
    parts = boundary.parts
    nodes = [place(p.mesh.points, p.ref0, p.state) for p in parts]
    segs = [boundary.part_segments(p) for p in parts]
    for a in range(len(parts)):
        for b in range(len(parts)):
            if a != b and (parts[a].motion is None or parts[b].motion is None):
                if inside(nodes[a], segs[b]).any():
                    return (parts[a].name, parts[b].name) if parts[a].motion is None else (parts[b].name, parts[a].name)
    return None


def covered(x, parts, l0, margin=0.5):
    """Fluid points inside a part's cells or within margin * l0 of them (removed at set-up)."""
    hit = np.zeros(len(x), dtype=np.bool_)
    for p in parts:
        seg = p.all_segments0
        hit |= inside(x, seg)
        if margin > 0.0:
            _, _, dist = closest_points(x, seg, search_radius=l0)
            hit |= dist < margin * l0 * (1.0 - 1e-9)  # a lattice row at exactly margin * l0 stays
    return hit
