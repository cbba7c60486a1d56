"""The stabilized ISPH model: one fractional step (3)-(5) of the fluid."""

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .errors import RunFailure
from .fluid import operators as op
from .fluid.kernels import w
from .fluid.neighbours import Box, find_pairs
from .fluid.particles import Particles
from .fluid.shifting import shift
from .pressure import solvers as pressure
from .walls import ghosts
from .walls import operators as wop
from .walls.boundary import overlapping
from .walls.ghosts import GHOST_IDS, HYBRID
from .walls.keep_out import keep_out


@dataclass(frozen=True)
class Constants:
    """The numbers the step needs, resolved once from the case."""

    l0: float
    rho0: float
    nu: float
    g: np.ndarray
    alpha: float
    beta: float
    kernel: int
    r_e: float
    h: float
    rho_ref: float  # rho0 in the density term of (4): nominal or full-lattice sum
    alpha_compression_near_surface: bool
    box: Box
    shifting: float  # Lind's A; 0 switches shifting off
    surface_mirror: bool  # free-surface pressure: odd mirror (True) or p = 0 at surface particles
    lattice_f_sum: float  # -sum_j m_j f_ij over a full lattice (the Laplacian's diagonal scale)
    consistent_gradient: bool = False  # take the zero-order part out of (19) where the kernel is complete
    shifting_diffusion: float = 0.0  # D of the constant form dr = -D h^2 grad C; 0: a form scaled by a speed
    shifting_band: bool = False  # tangential-only shifting at surface particles and their neighbours
    shifting_peak: bool = False  # the velocity form scaled by the fluid's largest speed, not |u_i|
    shifting_taylor: bool = True  # shifted particles take u + (dr . grad) u; False: u kept
    surface_neighbours: float = 0.0  # fewer fluid neighbours than this: a surface particle (0: off)
    kernel_volume: float = 1.0  # sum_j V_j W_ij over a full lattice (the volume a kernel sum reads as full)

    @property
    def w0(self):
        return float(w(0.0, self.h, self.kernel))


WALL_FIT_CENTRE = 0.75  # in l0: where u* is fitted for its value at the wall (projection condition)
# a linear fit from one row of particles (a film on a body's top) is ill-posed across the row, and
# its value off the row carries the row's noise many times over: from this sum of |weights| on, an
# MLS row (the wall fit's, and the ghosts' with igcb.ghost = 'mls') is blended toward the Shepard
# value, which it is from the second figure on (tests)
FIT_GAIN = (3.0, 6.0)
# a ghost row's support thinner than this along the wall normal, in l0 (one row of particles on the
# wall, a film), makes its linear fit Shepard from the first figure and leaves it from the second
FIT_SPREAD = (0.2, 0.3)
WETTED = 0.5  # the fit centre's kernel sum of fluid volumes from which the projection applies there
DRY = 0.5  # of a full kernel: the fit centre's sum of fluid and wall volumes under which a point is in the air
PRESSED = 5.0  # in rho0 |g| l0: the fit's pressure above which a point in the air by geometry has water pressed on it
COUPLING_ITERATIONS = 20  # Newton iterations of the bodies' accelerations with kept responses
COUPLING_TOLERANCE = 1e-4  # of the largest force on a body: the (31)-(32) residual accepted


def _moment(r, f):
    return float(np.sum(r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]))


@dataclass
class StepReport:
    phases: dict = field(default_factory=dict)
    poisson: pressure.PoissonSolve | None = None


class Model:
    """Fluid particles, the walls and bodies around them, and the step that advances them."""

    def __init__(self, particles: Particles, c: Constants, poisson_cfg, boundary=None, igcb=None, bodies=(), coupling=None):
        self.particles = particles
        self.bodies = list(bodies)
        self.dynamic_bodies = [b for b in bodies if not b.prescribed]  # those the fluid moves
        # the bodies' accelerations solved with the pressure (default) or lagged a step (the paper)
        self.implicit_bodies = coupling is None or coupling.scheme == "implicit"
        # (37) from every reaction at its point (the paper), or the non-viscous ones by their normal part
        self.normal_torque = coupling is not None and coupling.torque == "normal"
        self.c = c
        self.poisson_cfg = poisson_cfg
        self.boundary = boundary if boundary is not None and boundary.size else None
        self.ghost_mode = GHOST_IDS[igcb.ghost] if igcb else HYBRID
        self.copy_divergence = igcb is None or igcb.divergence_velocity == "copy"
        # integration points whose Neumann condition (26) is the projection form, not (25)
        mode = igcb.neumann if igcb is not None else "paper"
        if self.boundary is None or mode == "paper":
            self.projection_at = None
        elif mode == "projection":
            self.projection_at = np.ones(self.boundary.size, dtype=np.bool_)
        else:  # auto: at the walls, (25) at the bodies the fluid moves (see config.IGCB.neumann)
            self.projection_at = np.ones(self.boundary.size, dtype=np.bool_)
            for body in self.dynamic_bodies:
                self.projection_at[self.boundary.parts[body.part].ips] = False
            if not self.projection_at.any():
                self.projection_at = None
        self.wall_fit = igcb is not None and igcb.projection_velocity == "wall"
        self.dry_pressure = igcb.dry_pressure if igcb is not None else "extrapolated"
        self._u_star_wall, self._dt = None, None
        self._closure = None  # closed fluid: (row of the pinned particle, response to a unit source)
        self.wall_gap = igcb.keep_out * c.l0 if igcb is not None else 0.0
        self.kept_out = 0
        self.internal_force = np.zeros(2)
        self.time = 0.0
        self.step = 0
        self._timer = {}
        self.reset_caches()
        self.reaction = np.zeros((boundary.size if self.boundary else 0, 2))
        self.reaction_viscous = np.zeros_like(self.reaction)  # the viscous part of this step's reactions
        self.internal_torque = 0.0  # the moment the bodies do not take under the normal rule (37)
        if self.boundary:
            self.boundary.set_time(0.0)
        self.update_neighbours()

    def reset_caches(self):
        """Forget what is reused across steps: the preconditioner, the bodies' pressure responses."""
        self.preconditioners = pressure.PreconditionerCache(self.poisson_cfg)
        self.response, self.response_age = [], 0  # pressure responses to unit body accelerations
        self.response_surface = None  # the free-surface particles they were solved with

    # -- pieces of the step, each one equation -------------------------------------------
    def update_neighbours(self):
        """Pairs, summation density (13)+(18), free-surface flags and the ghost interpolation."""
        P, c, B = self.particles, self.c, self.boundary
        with self._phase("neighbours"):
            self.pairs = find_pairs(P.x, P.x, c.r_e, c.h, c.kernel, c.box, exclude_self=True)
            if B:
                self.wpairs = find_pairs(P.x, B.x, c.r_e, c.h, c.kernel, c.box)
                self.gpairs = find_pairs(B.xg, P.x, c.r_e, c.h, c.kernel, c.box)
                self.gwpairs = find_pairs(B.xg, B.x, c.r_e, c.h, c.kernel, c.box)
        with self._phase("operators"):
            q = self.pairs
            P.rho = op.density(q.start, q.j, q.w, P.m, c.w0)
            if B:
                wq = self.wpairs
                P.rho += c.rho0 * wop.volume_sum(wq.start, wq.j, wq.w, B.w)  # (18)
                vol = P.m / P.rho
                g = self.gpairs
                kernel_sum = wop.volume_sum(g.start, g.j, g.w, vol) + wop.volume_sum(
                    self.gwpairs.start, self.gwpairs.j, self.gwpairs.w, B.w
                )
                # MLS rows are guarded against an ill-posed fit, as the wall fit's below
                guarded = self.ghost_mode == ghosts.MLS
                gain = FIT_GAIN if guarded else (np.inf, np.inf)
                spread = (FIT_SPREAD[0] * c.l0, FIT_SPREAD[1] * c.l0) if guarded else (0.0, 0.0)
                self.G, _ = ghosts.interpolation(g, P.n, vol, kernel_sum, self.ghost_mode, c.beta, gain=gain, normal=B.n, spread=spread)
                self.supported = np.diff(g.start) > 0
                fit = self.projection_at is not None and self.wall_fit
                dry = None
                if fit or self.dry_pressure == "atmospheric":
                    # the fit centre, WALL_FIT_CENTRE l0 off the wall on the fluid's side
                    out = B.xg - B.s
                    centre = B.s + WALL_FIT_CENTRE * c.l0 * out / np.linalg.norm(out, axis=1)[:, None]
                    cq = find_pairs(centre, P.x, c.r_e, c.h, c.kernel, c.box)
                    cw = find_pairs(centre, B.x, c.r_e, c.h, c.kernel, c.box)
                    water = wop.volume_sum(cq.start, cq.j, cq.w, vol)
                    centre_sum = water + wop.volume_sum(cw.start, cw.j, cw.w, B.w)
                    # a point with only a film or a drop by it is not wetted: the projection there
                    # would hold on the wall fluid that leaves it (a cylinder rising out of the
                    # water), so it takes (25)
                    self.wetted = water >= WETTED
                    # a point whose fit centre's kernel is more than half empty, neither water nor
                    # wall, is in the air (above the water line; its pressure row below)
                    dry = centre_sum < DRY * c.kernel_volume
                if fit:
                    # the projection condition needs u* at the wall, not at the ghost: u*_g . n
                    # differs from it by about d/2 d(u.n)/dn, which divided by dt is a spurious
                    # wall pressure gradient wherever the normal velocity varies near the wall
                    # (a standing wave's). So u* is fitted linearly about the fit centre, the same
                    # for all the points of a wall position, and the fit evaluated at the surface
                    # point s (Shepard rows: the value at that point)
                    self.G_wall, _ = ghosts.interpolation(cq, P.n, vol, centre_sum, self.ghost_mode, c.beta, at=B.s - centre, gain=FIT_GAIN)
            P.surface = P.rho < c.beta * c.rho0
            # a film or a drop on a wall: the walls' part (18) can lift its density above beta,
            # and with a handful of fluid neighbours its row of (4) is nearly all wall part, so
            # it takes p = 0 (a surface particle under either surface condition)
            self.sparse = np.diff(q.start) < c.surface_neighbours
            P.surface |= self.sparse
            if B:
                # G_p: the ghosts' pressure rows, 0 at the points in the air (igcb.dry_pressure)
                air = None
                if self.dry_pressure in ("clipped", "atmospheric"):
                    # where the ghost's fit, read with the last step's pressures, falls below the
                    # air's by a free surface: a lagged active set of p_g >= 0, which switches a
                    # point where its extrapolated pressure crosses zero, so without a jump
                    g = self.gpairs
                    by_surface = wop.volume_sum(g.start, g.j, g.w, P.surface.astype(np.float64)) > 0.0
                    fit_lag = self.G @ P.p
                    air = by_surface & (fit_lag < 0.0)
                if self.dry_pressure == "atmospheric":
                    # and every point in the air by geometry, unless water is pressed on it (a jet
                    # running up a wall): above the water line the fit extrapolates the hydrostatic
                    # profile to suctions and positive values alike, which move the contact line
                    # along the wall. The geometry alone misses the suction under a film left on a
                    # body that rises out of the water, the sign alone the air above the water line
                    pressed = fit_lag > PRESSED * c.rho0 * np.linalg.norm(c.g) * c.l0
                    air |= dry & ~pressed
                self.G_p = sp.diags((~air).astype(np.float64)) @ self.G if air is not None and air.any() else self.G

    def wall_velocity(self, u, condition=True):
        """u at the integration points from the ghosts: (27)-(30) if condition, else a copy of u_g."""
        B = self.boundary
        u_g = self.G @ u
        u_g[~self.supported] = B.v[~self.supported]
        if not condition:
            return u_g
        rel = u_g - B.v
        slip = B.v + rel - 2.0 * np.sum(rel * B.n, axis=1)[:, None] * B.n  # (27)-(28) M = I - 2 n n
        return np.where(B.no_slip[:, None], B.v - rel, slip)  # (29)-(30) R = -I

    def neumann_offset(self):
        """(26) p_k = p_g + d dp/dn: the part of the integration-point pressure not depending on p.

        'paper': dp/dn = rho (g - a_wall) . n (25). 'projection': dp/dn = rho/dt (u*_k - v^{n+1}) . n,
        the Neumann condition of the projection, with u*_k the predicted velocity at the ghost
        or, with igcb.projection_velocity = 'wall', at the wall's surface point (a linear fit
        about a point WALL_FIT_CENTRE l0 inside, evaluated there). It is (25) when the fluid
        does not cross the wall and pushes back fluid that does (v^{n+1} = v + dt a_wall).
        """
        B, c = self.boundary, self.c
        dn = np.sum((c.g - B.a) * B.n, axis=1)
        if self.projection_at is not None and self._u_star_wall is not None:
            projection = np.sum(((self._u_star_wall - B.v) / self._dt - B.a) * B.n, axis=1)
            at = self.projection_at & self.wetted if self.wall_fit else self.projection_at
            dn = np.where(at, projection, dn)
        return B.d * c.rho0 * dn

    def predictor(self, dt):
        """(3) u* = u^n + dt (nu lap u^n + g), lap u with its wall part (21)."""
        P, q, c = self.particles, self.pairs, self.c
        acc = c.nu * op.laplacian_vector(q.start, q.j, q.f, P.m, c.rho0, P.u)
        if self.boundary and c.nu > 0.0:
            wq = self.wpairs
            u_k = self.wall_velocity(P.u)
            acc += wop.viscous(wq.start, wq.j, wq.f, self.boundary.w, u_k, P.u, P.m, c.nu, self.reaction_viscous)
            self.reaction += self.reaction_viscous
        return P.u + dt * (acc + c.g)

    def poisson_rhs(self, u_star, dt):
        """(4) right-hand side rho0/dt div u* + alpha (rho0 - rho^n)/dt^2, div u* with (22)."""
        P, q, c = self.particles, self.pairs, self.c
        div = op.divergence(q.start, q.j, q.x_ij, q.f, P.m, P.rho, u_star)
        if self.boundary:
            wq = self.wpairs
            # the mirror counts the wall twice (the Neumann condition already does)
            u_k = self.wall_velocity(u_star, condition=not self.copy_divergence)
            div += wop.divergence(wq.start, wq.j, wq.x_ij, wq.f, self.boundary.w, u_k, u_star)
        if self.projection_at is not None:
            if self.wall_fit:
                u_wall = self.G_wall @ u_star
            else:
                u_wall = self.wall_velocity(u_star, condition=False)
            self._u_star_wall, self._dt = u_wall, dt
        drho = c.rho_ref - P.rho
        if c.alpha_compression_near_surface:
            # truncated kernels under the surface read as expansion; use compression only there
            near = op.any_neighbour(q.start, q.j, P.surface)
            drho = np.where(near, np.minimum(drho, 0.0), drho)
        return c.rho0 / dt * div + c.alpha * drho / dt**2

    def solve_pressure(self, rhs):
        """(4) with the free-surface condition; the pressure level is pinned where there is none.

        'zero' (the paper): p = 0 at surface particles. 'mirror': surface particles are unknowns
        and the empty part of their kernel holds the odd mirror p = -p_i, which puts p = 0 half a
        spacing outside them, at the surface itself. The walls enter through (20) with
        the integration-point pressure (26) p_k = (G p)_k + q_k, i.e. + diag(B 1) - B G on the
        left and + B q on the right.
        """
        P, q, c, Bd = self.particles, self.pairs, self.c, self.boundary
        mirror = c.surface_mirror and P.surface.any()
        unknown = ~self.sparse if mirror else ~P.surface
        pinned = not P.surface.any()
        coupled = self.implicit_bodies and self.dynamic_bodies
        with self._phase("poisson_assembly"):
            # closed fluid: all rows are assembled, the pinned particle's row closes the level below
            A, local = pressure.fluid_matrix(q, P.m, unknown)
            b = -(P.rho * rhs)
            weight = op.coefficient_sum(q.start, q.j, q.f, P.m)
            if Bd:
                wq = self.wpairs
                rho_i = P.rho[np.repeat(np.arange(P.n), np.diff(wq.start))]
                B = sp.csr_matrix((-2.0 * rho_i * Bd.w[wq.j] * wq.f, wq.j, wq.start), shape=(P.n, Bd.size))
                W = sp.diags(np.asarray(B.sum(axis=1)).ravel()) - B @ self.G_p
                A = A + W.tocsr()[unknown][:, unknown] if not pinned else A + W
                if coupled:
                    self.free_body_acceleration(zero=True)  # unknowns now: solved with p below
                b += B @ self.neumann_offset()
                weight += c.rho0 * op.coefficient_sum(wq.start, wq.j, wq.f, Bd.w)  # the same sum, areas for masses
            if mirror:
                near = op.any_neighbour(q.start, q.j, P.surface)
                missing = np.maximum(c.lattice_f_sum - weight, 0.0)
                A = A + sp.diags(np.where(near, 4.0 * missing, 0.0)[unknown])
            A = A.tocsr()
            self._closure = None
            if pinned:
                # closed or periodic fluid: p is fixed up to a constant, so p_0 = 0 takes the place
                # of particle 0's row; that row is kept to make the system consistent in _solve
                row = A[0]
                unknown[0] = False
                A = A[unknown][:, unknown].tocsr()
        with self._phase("poisson_solve"):
            A = self.preconditioners.solver(A)
            if pinned:
                one, _ = self._solve(A, np.ones(P.n), unknown, None)
                self._closure = (row, one)
            p, report = self._solve(A, b, unknown, P.p[unknown])
            self.preconditioners.report(report.iterations)
            if pinned:
                # the level is free: put it at p >= 0, since negative pressures in the symmetric
                # gradient (19) attract particles (tensile instability; the cavity's low-pressure
                # corner clumped and blew up with the mean at 0)
                p -= p.min()
            if coupled:
                p = self.solve_body_accelerations(A, B, unknown, p, b)
        return p, report

    def _solve(self, solver, b, unknown, x0):
        """p on the unknown particles from the full right-hand side b (known pressures 0).

        In a closed fluid the Neumann problem (4), (26) is solvable only if the sources balance
        the wall fluxes, which the discrete b does not do exactly. Pinning p_0 = 0 alone would
        dump the imbalance on particle 0 as a point source (it fills or drains that particle
        every step); instead a uniform source lambda is taken out of every row, with lambda
        chosen so that particle 0's row holds too: A (p - lambda p_1) = b - lambda 1, where p_1
        is the response to a unit source on every row.
        """
        p_new, report = solver.solve(b[unknown], x0)
        if not report.converged:
            raise RunFailure(
                f"pressure Poisson solve did not converge (residual {report.residual:.2e} after {report.iterations} iterations)"
            )
        p = np.zeros(len(unknown))
        p[unknown] = p_new
        if self._closure is not None:
            row, one = self._closure
            pin = np.flatnonzero(~unknown)[0]
            lam = ((row @ p)[0] - b[pin]) / ((row @ one)[0] - 1.0)
            p -= lam * one
        return p, report

    def free_body_acceleration(self, zero=False, z=None):
        """Set the free bodies' (ax, ay, alpha): to zero, or to z (3 per body, held ones 0)."""
        for n, body in enumerate(self.dynamic_bodies):
            part = self.boundary.parts[body.part]
            a = np.zeros(3) if zero else z[3 * n : 3 * n + 3]
            part.state.a = a[:2].copy()
            part.state.alpha = float(a[2])
        self.boundary.place()

    def solve_body_accelerations(self, A, B, unknown, p0, b0):
        """The bodies' accelerations solved together with the pressure (strong coupling).

        The Neumann offset (26) is linear in each body's acceleration z = (ax, ay, alpha), so the
        pressure is p0 + sum_j P_j z_j with A P_j = B Q_j, and so are the reactions on the body.
        Equations (31)-(32) with those reactions give a small linear system for z; the fluid
        then sees the acceleration the body gets, which removes the added-mass instability of
        the lagged scheme. The responses P_j change slowly with the geometry: they are solved
        afresh every poisson.preconditioner_reuse steps and whenever the free-surface particles
        change (a flag flipping next to a body changes its added mass at once). In between, the
        kept responses are only the Jacobian of a Newton iteration: z is corrected and the
        pressure solved again until (31)-(32) hold with the reactions of the pressure the
        fluid actually gets, to COUPLING_TOLERANCE of the largest force. If that takes more than
        COUPLING_ITERATIONS, the responses are solved afresh, which makes z exact.
        """
        Bd, c, P = self.boundary, self.c, self.particles
        nz = 3 * len(self.dynamic_bodies)
        fresh = (
            self.response_age >= self.poisson_cfg.preconditioner_reuse
            or len(self.response) != nz
            or any(r is not None and len(r) != len(unknown) for r in self.response)
            or self.response_surface is None
            or not np.array_equal(self.response_surface, P.surface)
        )
        if fresh:
            self.response, self.response_age = [None] * nz, 0
            self.response_surface = P.surface.copy()
        self.response_age += 1
        offset0 = self.neumann_offset()
        base = self.pressure_reactions(p0, offset0)
        M = np.zeros((nz, nz))
        rhs = np.zeros(nz)
        offsets = []
        for n, body in enumerate(self.dynamic_bodies):
            part = Bd.parts[body.part]
            k = part.ips
            r = Bd.s[k] - (part.ref0 + part.state.c)
            shapes = (np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.column_stack([-r[:, 1], r[:, 0]]))
            for dof in range(3):
                col = 3 * n + dof
                q = np.zeros(Bd.size)
                if not body.active[dof]:
                    offsets.append(None)
                    continue
                q[k] = -Bd.d[k] * c.rho0 * np.sum(shapes[dof] * Bd.n[k], axis=1)
                offsets.append(q)
                if self.response[col] is None:
                    self.response[col], _ = self._solve(A, B @ q, unknown, None)
                M[:, col] = -self.pressure_reactions(self.response[col], q)
        visc = self.part_forces_from(self.reaction, self.reaction_viscous)
        for n, body in enumerate(self.dynamic_bodies):
            mass = (body.mass, body.mass, body.props.inertia)
            for dof in range(3):
                row = 3 * n + dof
                if not body.active[dof]:
                    M[row, :] = 0.0
                    M[row, row] = 1.0
                    continue
                M[row, row] += mass[dof]
                grav = body.mass * c.g[dof] if dof < 2 else 0.0
                rhs[row] = visc[body.part][dof] + base[row] + grav
        z = np.linalg.solve(M, rhs)
        p = p0.copy()
        for col, q in enumerate(offsets):
            if q is not None:
                p += z[col] * self.response[col]
        if not fresh:
            masses = np.concatenate([(b.mass, b.mass, b.props.inertia) for b in self.dynamic_bodies])
            free = np.concatenate([b.active for b in self.dynamic_bodies])
            scale = max(float(np.abs(rhs).max()), float(np.abs(masses[:2] * np.linalg.norm(c.g)).max()), 1e-300)
            for _ in range(COUPLING_ITERATIONS):
                b = b0.copy()
                offset = offset0.copy()
                for col, q in enumerate(offsets):
                    if q is not None:
                        b += z[col] * (B @ q)
                        offset += z[col] * q
                p, _ = self._solve(A, b, unknown, p[unknown])
                residual = np.where(free, masses * z - (rhs - base + self.pressure_reactions(p, offset)), 0.0)
                if np.abs(residual).max() <= COUPLING_TOLERANCE * scale:
                    break
                z = z - np.linalg.solve(M, residual)
            else:
                # the kept responses no longer describe the added mass well enough: solve them
                # afresh, which makes the system for z exact
                self.response_age = self.poisson_cfg.preconditioner_reuse
                return self.solve_body_accelerations(A, B, unknown, p0, b0)
        self.free_body_acceleration(z=z)
        return p

    def pressure_reactions(self, p, q):
        """(36)-(37) pressure part of (fx, fy, M) on each free body for pressures p and offsets q."""
        P, Bd = self.particles, self.boundary
        wq = self.wpairs
        p_k = self.G_p @ p + q
        reaction = np.zeros((Bd.size, 2))
        wop.pressure(wq.start, wq.j, wq.x_ij, wq.f, Bd.w, p_k, p, P.rho, P.m, reaction)
        forces = self.part_forces_from(reaction)
        return np.concatenate([forces[b.part] for b in self.dynamic_bodies])

    def wall_pressure(self, p):
        """(26) integration-point pressure p_k = p_g + d rho (g - a) . n; 0 + offset without fluid."""
        return self.G_p @ p + self.neumann_offset()

    def corrector(self, u_star, p, dt):
        """(5) u^{n+1} = u* - dt/rho grad p^{n+1}, grad p with its wall part (19)."""
        P, q = self.particles, self.pairs
        acc = op.pressure_acceleration(q.start, q.j, q.x_ij, q.f, P.m, P.rho, p)
        if self.boundary:
            wq = self.wpairs
            self.p_wall = self.wall_pressure(p)
            acc += wop.pressure(wq.start, wq.j, wq.x_ij, wq.f, self.boundary.w, self.p_wall, p, P.rho, P.m, self.reaction)
        self.internal_force = np.zeros(2)  # sum of the fluid's non-pairwise forces this step (and the shift's)
        if self.c.consistent_gradient:
            change = self.consistent_change(p, acc)
            acc += change
            self.internal_force = P.m @ change
        return u_star + dt * acc

    def consistent_change(self, p, acc_symmetric):
        """What turns (19) into the difference form away from the free surface ('consistent').

        (p_i + p_j) = (p_j - p_i) + 2 p_i: the symmetric gradient holds a zero-order part
        2 p_i sum_j V_j grad W_ij (+ the wall's sum_k w_k grad W_ik). It vanishes on a regular,
        complete support, but its derivative does not: under the absolute pressure it drives the
        rows of a square lattice to slide into a hexagonal packing (README, still water). The
        difference form -1/rho_i [sum_j V_j (p_j - p_i) + sum_k w_k (p_k - p_i)] grad W has no such
        part. At surface particles and their neighbours the symmetric form is the difference form
        completed by the mirror pressure -p_i beyond the surface, so it is kept there. The walls'
        reactions keep the symmetric wall part, so walls and bodies carry the pressure level; the
        change is internal to the fluid and its sum is not zero (reported in run.json).
        """
        P, q = self.particles, self.pairs
        acc = op.pressure_acceleration_difference(q.start, q.j, q.x_ij, q.f, P.m, P.rho, p)
        if self.boundary:
            wq = self.wpairs
            p_k = self.p_wall
            reaction = np.zeros_like(self.reaction)  # not booked: the symmetric part was
            acc += wop.pressure(wq.start, wq.j, wq.x_ij, wq.f, self.boundary.w, p_k, -p, P.rho, P.m, reaction)
        interior = ~op.any_neighbour(q.start, q.j, P.surface)
        return np.where(interior[:, None], acc - acc_symmetric, 0.0)

    def move(self, dt):
        """x^{n+1} = x^n + dt u^{n+1}, then periodic wrap; optionally no crossing of walls."""
        P = self.particles
        x_old = P.x
        P.x = P.x + dt * P.u
        self.wrap_periodic()
        if self.boundary and self.wall_gap > 0.0:
            self.kept_out = keep_out(self, x_old, dt, self.wall_gap)

    def wrap_periodic(self):
        P, box = self.particles, self.c.box
        for a in range(2):
            if box.periodic[a]:
                P.x[:, a] = box.lower[a] + np.mod(P.x[:, a] - box.lower[a], box.length[a])

    def shift(self, dt):
        """Particle shifting (Lind et al. 2012): dr = -A h U dt grad C_i, values Taylor-corrected."""
        with self._phase("operators"):
            shift(self, dt)

    def part_forces(self):
        """Force (fx, fy) and torque about the reference point of every wall/body this step."""
        forces = self.part_forces_from(self.reaction, self.reaction_viscous)
        if self.normal_torque:
            # the moment of every reaction at its point (37), less what the bodies take
            B = self.boundary
            self.internal_torque = 0.0
            for body in self.dynamic_bodies:
                p = B.parts[body.part]
                r = B.x[p.ips] - (p.ref0 + p.state.c)
                self.internal_torque += _moment(r, self.reaction[p.ips]) - forces[body.part][2]
        return forces

    def part_forces_from(self, reaction, viscous=None):
        """(36)-(37) for each part. Under coupling.torque = 'normal' the moment on a body of the
        reactions less their viscous part is that of their components along the normal of the
        face holding each point's surface point s_k, at the face's midpoint: the moment of the
        pressure over the mesh's surface by the midpoint rule, none on a polygon inscribed in a
        circle. (The pair forces along x_ik carry tangential parts that cancel only on an ordered
        support: the particles' disorder turns a round body.)"""
        B = self.boundary
        bodies = {b.part for b in self.dynamic_bodies}
        out = []
        for n, p in enumerate(B.parts):
            k = p.ips
            f = reaction[k]
            ref = p.ref0 + p.state.c
            if self.normal_torque and n in bodies:
                fv = viscous[k] if viscous is not None else np.zeros_like(f)
                fn = np.sum((f - fv) * B.face_n[k], axis=1)[:, None] * B.face_n[k]
                torque = _moment(B.x[k] - ref, fv) + _moment(B.face_mid[k] - ref, fn)
            else:
                torque = _moment(B.x[k] - ref, f)
            out.append((f[:, 0].sum(), f[:, 1].sum(), torque))
        return out

    def advance_bodies(self, dt):
        """(36)-(37) force and moment from the reactions, then (31)-(32) by Euler's method."""
        for body in self.dynamic_bodies:
            fx, fy, torque = self.forces[body.part]
            body.advance((fx, fy), torque, self.c.g, dt)

    def check_overlap(self):
        if not self.dynamic_bodies:
            return
        hit = overlapping(self.boundary)
        if hit:
            raise RunFailure(f"body '{hit[0]}' overlaps '{hit[1]}' (contact is not modelled)")

    # -- the step -----------------------------------------------------------------------
    def advance(self, dt) -> StepReport:
        """One step n -> n+1 of the fractional step method."""
        self._timer = {}
        self.reaction[:] = 0.0
        self.reaction_viscous[:] = 0.0
        for body in self.dynamic_bodies:
            body.hold(self.time)
        with self._phase("operators"):
            u_star = self.predictor(dt)  # (3)
            rhs = self.poisson_rhs(u_star, dt)  # (4) right-hand side
        p, report = self.solve_pressure(rhs)  # (4)
        with self._phase("operators"):
            self.particles.p = p
            self.particles.u = self.corrector(u_star, p, dt)  # (5)
            self.move(dt)
        self.forces = self.part_forces() if self.boundary else []
        self.advance_bodies(dt)  # (31)-(32) with this step's reactions
        self.time += dt
        self.step += 1
        if self.boundary:
            self.boundary.set_time(self.time)
            self.check_overlap()
        self.update_neighbours()
        if self.c.shifting > 0.0:
            self.shift(dt)
            self.update_neighbours()
        return StepReport(phases=dict(self._timer), poisson=report)

    def _phase(self, name):
        return _Phase(self._timer, name)


class _Phase:
    def __init__(self, timer, name):
        self.timer, self.name = timer, name

    def __enter__(self):
        self.t0 = time.perf_counter()

    def __exit__(self, *exc):
        self.timer[self.name] = self.timer.get(self.name, 0.0) + time.perf_counter() - self.t0
