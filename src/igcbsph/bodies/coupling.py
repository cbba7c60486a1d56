"""The bodies' accelerations solved together with the pressure: the implicit coupling of (4), (26)
and (31)-(32) (docs/method.md, section 8)."""

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..pressure import multigrid
from ..pressure.assembly import converged
from ..pressure.solvers import krylov


def set_accelerations(boundary, bodies, z=None):
    """Set the bodies' (ax, ay, alpha): to zero (z None), or to z (3 per body, held ones 0)."""
    for n, body in enumerate(bodies):
        a = np.zeros(3) if z is None else z[3 * n : 3 * n + 3]
        body.state.a = a[:2].copy()
        body.state.alpha = float(a[2])
    boundary.place()


class WallPressure:
    """What turns a pressure field into reactions on the bodies this step: (19)'s wall part at
    the integration points, p_k = (G_p p)_k + q_k, summed to (36)-(37) per body. Only the pairs
    of the bodies' integration points are kept: the walls' reactions do not enter (31)-(32).

    The reactions are linear in p and in the offsets q: the pair (i, k) adds
    c_ik (p_k + p_i) to the reaction at k (wop.pressure), c_ik = m_i w_k f_ik x_ik / rho_i, and
    (36)-(37) weigh each reaction by a fixed vector a_k per body degree of freedom (the moment
    arm for the torque, under either torque rule). So R(p, q) = E p + D q with
    D_k = a_k . sum_i c_ik and E = D G_p + [a_k . c_ik at column i], two sparse maps built once a
    step; the coupled solve applies them at every iteration."""

    def __init__(self, boundary, wpairs, G_p, rho, m, bodies, normal_torque):
        self.boundary, self.bodies = boundary, bodies
        B = boundary
        owner_of = np.full(B.size, -1)
        arms = np.zeros((B.size, 3, 2))  # a_k: the weight of reaction k in (fx, fy, M) of its body
        for n, body in enumerate(bodies):
            part = B.parts[body.part]
            k = part.ips
            owner_of[k] = n
            ref = part.ref0 + part.state.c
            arms[k, 0, 0] = 1.0
            arms[k, 1, 1] = 1.0
            if normal_torque:  # the normal component at the face's midpoint (part_forces)
                r, fn = B.face_mid[k] - ref, B.face_n[k]
                arms[k, 2] = (r[:, 0] * fn[:, 1] - r[:, 1] * fn[:, 0])[:, None] * fn
            else:
                r = B.x[k] - ref
                arms[k, 2, 0], arms[k, 2, 1] = -r[:, 1], r[:, 0]
        i = np.repeat(np.arange(len(rho)), np.diff(wpairs.start))
        keep = owner_of[wpairs.j] >= 0
        i, k = i[keep], wpairs.j[keep]
        c = (m[i] * B.w[k] * wpairs.f[keep] / rho[i])[:, None] * wpairs.x_ij[keep]
        weight = np.einsum("pdx,px->pd", arms[k], c)  # a_k . c_ik per pair and degree of freedom
        rows = 3 * owner_of[k][:, None] + np.arange(3)
        shape_p, shape_q = (3 * len(bodies), len(rho)), (3 * len(bodies), B.size)
        self.D = sp.csr_matrix((weight.ravel(), (rows.ravel(), np.repeat(k, 3))), shape=shape_q)
        pairs_part = sp.csr_matrix((weight.ravel(), (rows.ravel(), np.repeat(i, 3))), shape=shape_p)
        self.E = (self.D @ G_p + pairs_part).tocsr()

    def reactions(self, p, q):
        """(36)-(37) pressure part of (fx, fy, M) on each body for pressures p and offsets q."""
        return self.E @ p + self.D @ q


def unit_offsets(boundary, bodies, rho0):
    """The offset of (26) at every integration point per unit acceleration z_j, one row per
    body degree of freedom (ax, ay, alpha): -d rho0 a_k . n with a_k = (1, 0), (0, 1), e_z x r_k."""
    B = boundary
    q = np.zeros((3 * len(bodies), B.size))
    for n, body in enumerate(bodies):
        part = B.parts[body.part]
        k = part.ips
        r = B.s[k] - (part.ref0 + part.state.c)
        for dof, shape in enumerate((np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.column_stack([-r[:, 1], r[:, 0]]))):
            q[3 * n + dof, k] = -B.d[k] * rho0 * np.sum(shape * B.n[k], axis=1)
    return q


class Coupling:
    """The pressure p and the free bodies' accelerations z of one step, solved as one system.

    The Neumann offset (26) is linear in z, so (4) reads A p = b0 + sum_j z_j B Q_j (Q_j the
    offset per unit z_j), and (31)-(32) read m z = F + R(p, offset0 + sum_j z_j Q_j), with R the
    pressure reactions on the bodies, linear in p and the offset. Both are solved together by
    the Krylov method of [poisson], preconditioned block-triangularly: the Poisson
    preconditioner M for p, then the Schur complement S = m - R(M B Q_j, Q_j) for z (with the
    direct solver M is A^-1 and S exact). The fluid sees the acceleration the body gets, which
    removes the added-mass instability of the lagged scheme. S changes slowly with the geometry
    and is kept `reuse` steps (or until the iterations double), since a stale or approximate S
    only costs iterations, never accuracy. The rows of (31)-(32) are weighted so that their
    residual, in units of the largest force, meets the same tolerance as the Poisson rows.
    """

    def __init__(self, reuse):
        self.reuse = reuse
        self.reset()

    def reset(self):
        self.schur, self.columns, self.age, self.first = None, None, 0, None
        self.z = None  # the last step's accelerations, the next solve's first guess
        self.refresh_time = 0.0  # seconds the last solve spent building the Schur complement

    def state(self) -> dict:
        if self.schur is None:
            return {}
        return {"schur": self.schur, "columns": self.columns, "age": np.array(self.age), "z": self.z,
                "first": np.array(-1 if self.first is None else self.first)}

    def restore(self, data: dict):
        self.reset()
        if data:
            self.schur, self.columns, self.z = (np.array(data[k]) for k in ("schur", "columns", "z"))
            self.age = int(data["age"])
            self.first = None if int(data["first"]) < 0 else int(data["first"])

    def solve(self, system, b0, x0, offset0, wall: WallPressure, forces, g, rho0):
        """(p, report) with the bodies' accelerations z that (31)-(32) give with its reactions;
        the bodies are left with z. b0, offset0: the right-hand side and the Neumann offset (26)
        with the bodies not accelerating; x0: the first guess of p on the unknowns; forces:
        (fx, fy, M) per part of this step's viscous reactions."""
        B, bodies = wall.boundary, wall.bodies
        self.refresh_time = 0.0
        columns = np.flatnonzero(np.concatenate([b.active for b in bodies]))
        if not len(columns):
            set_accelerations(B, bodies)
            return system.solve(b0, x0)
        unknown = system.unknown
        nu, nz = int(unknown.sum()), len(columns)
        A, solver = system.solver.matrix, system.solver
        q = unit_offsets(B, bodies, rho0)[columns]
        w = (system.wall @ q.T).T  # B Q_j, over all particles
        masses = np.concatenate([(b.mass, b.mass, b.props.inertia) for b in bodies])[columns]
        weight = np.concatenate([(b.mass * g[0], b.mass * g[1], 0.0) for b in bodies])
        force = (np.concatenate([forces[b.part] for b in bodies]) + weight)[columns]
        force = force + wall.reactions(system.complete(np.zeros(nu), b0), offset0)[columns]

        def bodies_rows(p_u, z):  # m z - R(p, sum z_j Q_j), p from p_u with sum z_j B Q_j
            p = system.complete(p_u, z @ w)
            return masses * z - wall.reactions(p, z @ q)[columns]

        stale = (
            self.schur is None
            or not np.array_equal(self.columns, columns)
            or self.age >= self.reuse
        )
        t0 = time.perf_counter()
        if stale:
            self.schur = np.empty((nz, nz))
            for col in range(nz):
                response = solver.apply(w[col][unknown])  # A P_j = B Q_j, by the preconditioner
                self.schur[:, col] = bodies_rows(response, np.eye(nz)[col])
            self.columns, self.age, self.first = columns, 0, None
        self.refresh_time = time.perf_counter() - t0
        self.age += 1
        S = self.schur
        scale = max(float(np.abs(force).max()), float(np.abs(masses[:2] * np.linalg.norm(g)).max()), 1e-300)
        norm_b = np.linalg.norm(b0[unknown])
        s = (norm_b if norm_b > 0.0 else 1.0) / scale  # the weight of the bodies' rows

        def matvec(y):
            p_u, z = y[:nu], y[nu:]
            return np.concatenate([multigrid.matvec(A, p_u) - (z @ w)[unknown], s * bodies_rows(p_u, z)])

        def precondition(r):
            y_p = solver.apply(r[:nu])
            coupling_part = bodies_rows(y_p, np.zeros(nz))
            return np.concatenate([y_p, np.linalg.solve(S, r[nu:] / s - coupling_part)])

        n = nu + nz
        operator = spla.LinearOperator((n, n), matvec=matvec, dtype=float)
        precond = spla.LinearOperator((n, n), matvec=precondition, dtype=float)
        z0 = self.z if self.z is not None and len(self.z) == nz else np.zeros(nz)
        y, report = krylov(operator, np.concatenate([b0[unknown], s * force]), np.concatenate([x0, z0]), precond,
                           system.solver.settings)
        converged(report)
        if self.first is None:
            self.first = max(report.iterations, 1)
        elif report.iterations > 2 * self.first + 2:
            self.age = self.reuse  # S no longer describes the added mass well: solved afresh next step
        p_u, z = y[:nu], y[nu:]
        self.z = z.copy()
        z_all = np.zeros(3 * len(bodies))
        z_all[columns] = z
        set_accelerations(B, bodies, z_all)
        return system.complete(p_u, b0 + z @ w), report
