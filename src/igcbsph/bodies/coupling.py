"""The bodies' accelerations solved together with the pressure: the implicit coupling of (4), (26)
and (31)-(32) (docs/method.md, section 8)."""

import numpy as np

from ..walls import operators as wop
from .forces import part_forces

COUPLING_ITERATIONS = 20  # Newton iterations of the bodies' accelerations with kept responses
COUPLING_TOLERANCE = 1e-4  # of the largest force on a body: the (31)-(32) residual accepted


def set_accelerations(boundary, bodies, z=None):
    """Set the bodies' (ax, ay, alpha): to zero (z None), or to z (3 per body, held ones 0)."""
    for n, body in enumerate(bodies):
        a = np.zeros(3) if z is None else z[3 * n : 3 * n + 3]
        body.state.a = a[:2].copy()
        body.state.alpha = float(a[2])
    boundary.place()


class WallPressure:
    """What turns a pressure field into reactions on the bodies this step: (19)'s wall part at
    the integration points, p_k = (G_p p)_k + q_k, summed to (36)-(37) per body."""

    def __init__(self, boundary, wpairs, G_p, rho, m, bodies, normal_torque):
        self.boundary, self.wpairs, self.G_p, self.rho, self.m = boundary, wpairs, G_p, rho, m
        self.bodies, self.normal_torque = bodies, normal_torque

    def reactions(self, p, q):
        """(36)-(37) pressure part of (fx, fy, M) on each body for pressures p and offsets q."""
        B, wq = self.boundary, self.wpairs
        p_k = self.G_p @ p + q
        reaction = np.zeros((B.size, 2))
        wop.pressure(wq.start, wq.j, wq.x_ij, wq.f, B.w, p_k, p, self.rho, self.m, reaction)
        forces = part_forces(B, reaction, None, {b.part for b in self.bodies}, self.normal_torque)
        return np.concatenate([forces[b.part] for b in self.bodies])


class Coupling:
    """The bodies' pressure responses, kept across steps, and the solve that uses them.

    The Neumann offset (26) is linear in each body's acceleration z = (ax, ay, alpha), so the
    pressure is p0 + sum_j P_j z_j with A P_j = B Q_j, and so are the reactions on the body.
    Equations (31)-(32) with those reactions give a small linear system for z; the fluid then
    sees the acceleration the body gets, which removes the added-mass instability of the lagged
    scheme. The responses P_j change slowly with the geometry: they are solved afresh every
    `reuse` steps and whenever the free-surface particles change (a flag flipping next to a
    body changes its added mass at once). In between, the kept responses are only the Jacobian
    of a Newton iteration: z is corrected and the pressure solved again until (31)-(32) hold
    with the reactions of the pressure the fluid actually gets, to COUPLING_TOLERANCE of the
    largest force. If that takes more than COUPLING_ITERATIONS, the responses are solved afresh,
    which makes z exact.
    """

    def __init__(self, reuse):
        self.reuse = reuse
        self.reset()

    def reset(self):
        self.response, self.age = [], 0  # pressure responses to unit body accelerations
        self.surface = None  # the free-surface particles they were solved with

    def state(self) -> dict:
        data = {"age": np.array(self.age), "saved": np.array([r is not None for r in self.response], dtype=np.bool_)}
        if self.surface is not None:
            data["surface"] = self.surface
        for k, r in enumerate(self.response):
            if r is not None:
                data[str(k)] = r
        return data

    def restore(self, data: dict):
        self.response = [np.array(data[str(k)]) if saved else None for k, saved in enumerate(data["saved"])]
        self.age = int(data["age"])
        self.surface = np.array(data["surface"]) if "surface" in data else None

    def solve(self, system, p0, b0, offset0, wall: WallPressure, viscous, g, rho0, surface):
        """p with the bodies' accelerations z that (31)-(32) give with its reactions; the bodies
        are left with z. p0, b0: the pressure and right-hand side with the bodies not
        accelerating, offset0 the Neumann offset (26) then; viscous: (fx, fy, M) per part of
        this step's viscous reactions."""
        B, bodies = wall.boundary, wall.bodies
        nz = 3 * len(bodies)
        unknown = system.unknown
        fresh = (
            self.age >= self.reuse
            or len(self.response) != nz
            or any(r is not None and len(r) != len(unknown) for r in self.response)
            or self.surface is None
            or not np.array_equal(self.surface, surface)
        )
        if fresh:
            self.response, self.age = [None] * nz, 0
            self.surface = surface.copy()
        self.age += 1
        base = wall.reactions(p0, offset0)
        M = np.zeros((nz, nz))
        rhs = np.zeros(nz)
        offsets = []
        for n, body in enumerate(bodies):
            part = B.parts[body.part]
            k = part.ips
            r = B.s[k] - (part.ref0 + part.state.c)
            shapes = (np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.column_stack([-r[:, 1], r[:, 0]]))
            for dof in range(3):
                col = 3 * n + dof
                q = np.zeros(B.size)
                if not body.active[dof]:
                    offsets.append(None)
                    continue
                q[k] = -B.d[k] * rho0 * np.sum(shapes[dof] * B.n[k], axis=1)
                offsets.append(q)
                if self.response[col] is None:
                    self.response[col], _ = system.solve(system.wall @ q, None)
                M[:, col] = -wall.reactions(self.response[col], q)
        for n, body in enumerate(bodies):
            mass = (body.mass, body.mass, body.props.inertia)
            for dof in range(3):
                row = 3 * n + dof
                if not body.active[dof]:
                    M[row, :] = 0.0
                    M[row, row] = 1.0
                    continue
                M[row, row] += mass[dof]
                grav = body.mass * g[dof] if dof < 2 else 0.0
                rhs[row] = viscous[body.part][dof] + base[row] + grav
        z = np.linalg.solve(M, rhs)
        p = p0.copy()
        for col, q in enumerate(offsets):
            if q is not None:
                p += z[col] * self.response[col]
        if not fresh:
            masses = np.concatenate([(b.mass, b.mass, b.props.inertia) for b in bodies])
            active = np.concatenate([b.active for b in bodies])
            scale = max(float(np.abs(rhs).max()), float(np.abs(masses[:2] * np.linalg.norm(g)).max()), 1e-300)
            for _ in range(COUPLING_ITERATIONS):
                b = b0.copy()
                offset = offset0.copy()
                for col, q in enumerate(offsets):
                    if q is not None:
                        b += z[col] * (system.wall @ q)
                        offset += z[col] * q
                p, _ = system.solve(b, p[unknown])
                residual = np.where(active, masses * z - (rhs - base + wall.reactions(p, offset)), 0.0)
                if np.abs(residual).max() <= COUPLING_TOLERANCE * scale:
                    break
                z = z - np.linalg.solve(M, residual)
            else:
                # the kept responses no longer describe the added mass well enough: solve them
                # afresh, which makes the system for z exact
                self.age = self.reuse
                return self.solve(system, p0, b0, offset0, wall, viscous, g, rho0, surface)
        set_accelerations(B, bodies, z)
        return p
