"""The stabilized ISPH model: one fractional step (3)-(5) of the fluid, its walls and bodies."""

import time
from dataclasses import dataclass, field

import numpy as np

from .bodies import coupling
from .bodies.contact import Contacts, ContactSettings
from .bodies.contact import totals as contact_totals
from .bodies.forces import part_forces, untaken_torque
from .errors import RunFailure
from .fluid import operators as op
from .fluid.kernels import w
from .fluid.neighbours import Box, NeighbourList, find_pairs
from .fluid.particles import Particles
from .fluid.shifting import shift
from .pressure import assembly
from .pressure.solvers import PoissonSolve, PreconditionerCache, SolverSettings
from .walls import conditions
from .walls import operators as wop
from .walls.boundary import overlapping
from .walls.ghosts import HYBRID
from .walls.keep_out import keep_out


@dataclass(frozen=True)
class Constants:
    """The numbers and method switches the step needs, resolved once from the case
    (docs/method.md gives each switch, its case-file key and why its default is what it is)."""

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
    ghost: int = HYBRID  # the ghosts' interpolation (23)-(24): walls.ghosts.SHEPARD, MLS or HYBRID
    copy_divergence: bool = True  # (22) with the ghost's u* copied (True) or mirrored by (27)-(30)
    neumann: str = "paper"  # (26): 'paper' (25), 'projection', or 'auto' (projection at the walls)
    wall_fit: bool = False  # the projection's u* fitted at the wall's surface point, not the ghost's
    dry_pressure: str = "extrapolated"  # the ghosts' pressure at points in the air
    wall_gap: float = 0.0  # keep-out distance from walls and bodies [m]; 0: off
    implicit_bodies: bool = True  # the bodies' accelerations solved with the pressure (else lagged a step)
    normal_torque: bool = False  # (37) on a body by the normal rule (bodies.forces)

    @property
    def w0(self):
        return float(w(0.0, self.h, self.kernel))


NEIGHBOUR_LISTS = ("fluid", "wall", "ghost", "ghost_wall", "centre", "centre_wall")
DEEPEST_CONTACT = 0.25  # a contact's overlap beyond this share of its body's size stops the run
RIGID_FIELDS = ("c", "theta", "v", "omega", "a", "alpha")  # a part's RigidState, as a checkpoint keeps it


@dataclass
class StepReport:
    phases: dict = field(default_factory=dict)
    poisson: PoissonSolve | None = None


class Model:
    """Fluid particles, the walls and bodies around them, and the step that advances them."""

    def __init__(self, particles: Particles, c: Constants, solver: SolverSettings, boundary=None, bodies=(),
                 contact: ContactSettings | None = None):
        self.particles = particles
        self.bodies = list(bodies)
        self.dynamic_bodies = [b for b in bodies if not b.prescribed]  # those the fluid moves
        self.c = c
        self.solver_settings = solver
        self.boundary = boundary if boundary is not None and boundary.size else None
        body_parts = [b.part for b in self.dynamic_bodies]
        self.projection_at = conditions.projection_points(self.boundary, c.neumann, body_parts)
        self.kept_out = 0
        self.internal_force = np.zeros(2)
        self.internal_torque = 0.0  # the moment the bodies do not take under the normal rule (37)
        self.time = 0.0
        self.step = 0
        self._timer = {}
        self.coupling = coupling.Coupling(solver.preconditioner_reuse)
        self.static_pairs = {}  # pairs among integration points and fit centres, kept while no part moves
        # the step's pairs: fluid-fluid, fluid to integration points, ghosts to fluid, ghosts to points,
        # and the wall fit's centres to fluid and to points (walls.conditions)
        self.neighbours = {kind: NeighbourList(c.r_e, c.h, c.kernel, c.box, exclude_self=kind == "fluid")
                           for kind in NEIGHBOUR_LISTS}
        self.reset_caches()
        K = self.boundary.size if self.boundary else 0
        self.reaction = np.zeros((K, 2))
        self.reaction_viscous = np.zeros_like(self.reaction)  # the viscous part of this step's reactions
        self.p_wall = np.zeros(K)  # (26) the integration-point pressure of the last step
        self.forces = []
        # bodies that touch: the contact model, this step's contacts and their load per part
        self.contacts = Contacts(contact) if contact is not None and self.dynamic_bodies else None
        self.contact_forces = []
        self.contact_load = np.zeros((len(self.boundary.parts) if self.boundary else 0, 3))
        if self.boundary:
            self.boundary.set_time(0.0)
        self.update_neighbours()

    def reset_caches(self):
        """Forget what is reused across steps: the preconditioner, the coupling's Schur complement."""
        self.preconditioners = PreconditionerCache(self.solver_settings)
        self.coupling.reset()

    # -- what a checkpoint keeps -------------------------------------------------------------
    def state(self) -> dict:
        """The arrays a step depends on beyond what the positions give (docs: run/checkpoint.py)."""
        P = self.particles
        data = {"step": np.array(self.step), "time": np.array(self.time), "kept_out": np.array(self.kept_out),
                "x": P.x, "u": P.u, "p": P.p, "m": P.m}
        if self.boundary:
            for k, part in enumerate(self.boundary.parts):
                for f in RIGID_FIELDS:
                    data[f"part{k}_{f}"] = np.asarray(getattr(part.state, f))
            data["p_wall"] = self.p_wall
        data.update({f"precond_{k}": v for k, v in self.preconditioners.state().items()})
        data.update({f"coupling_{k}": v for k, v in self.coupling.state().items()})
        if self.contacts:
            data.update({f"contact_{k}": v for k, v in self.contacts.state().items()})
        for kind, nlist in self.neighbours.items():
            data.update({f"neighbours_{kind}_{k}": v for k, v in nlist.state().items()})
        return data

    def restore(self, data: dict):
        """Take a state() back and recompute what follows from it."""
        P = self.particles
        P.x, P.u, P.p, P.m = (np.array(data[k]) for k in ("x", "u", "p", "m"))
        P.rho = np.zeros(len(P.m))
        P.surface = np.zeros(len(P.m), dtype=np.bool_)
        self.step, self.time, self.kept_out = int(data["step"]), float(data["time"]), int(data["kept_out"])
        if self.boundary:
            for k, part in enumerate(self.boundary.parts):
                for f in RIGID_FIELDS:
                    v = data[f"part{k}_{f}"]
                    setattr(part.state, f, float(v) if v.ndim == 0 else np.array(v))
            self.p_wall = np.array(data["p_wall"])
            self.boundary.set_time(self.time)
        self.reaction = np.zeros((self.boundary.size if self.boundary else 0, 2))
        self.reaction_viscous = np.zeros_like(self.reaction)
        self.reset_caches()
        self.preconditioners.restore({k[len("precond_"):]: v for k, v in data.items() if k.startswith("precond_")})
        self.coupling.restore({k[len("coupling_"):]: v for k, v in data.items() if k.startswith("coupling_")})
        if self.contacts and "contact_pairs" in data:
            self.contacts.restore({k[len("contact_"):]: v for k, v in data.items() if k.startswith("contact_")})
        for kind, nlist in self.neighbours.items():
            prefix = f"neighbours_{kind}_"
            nlist.restore({k[len(prefix):]: v for k, v in data.items() if k.startswith(prefix)})
        self.update_neighbours()

    # -- pieces of the step, each one equation -------------------------------------------
    def update_neighbours(self, walls=True):
        """Pairs, summation density (13)+(18) and free-surface flags; with walls, the ghosts'
        interpolation too (which shifting, run in between, does not read)."""
        P, c, B = self.particles, self.c, self.boundary
        with self._phase("neighbours"):
            self.pairs = self.neighbours["fluid"].pairs(P.x, P.x)
            if B:
                self.wpairs = self.neighbours["wall"].pairs(P.x, B.x)
        with self._phase("density"):
            q = self.pairs
            P.rho = op.density(q.start, q.j, q.w, P.m, c.w0)
            if B:
                wq = self.wpairs
                P.rho += c.rho0 * wop.volume_sum(wq.start, wq.j, wq.w, B.w)  # (18)
            P.surface = P.rho < c.beta * c.rho0
            # a film or a drop on a wall: the walls' part (18) can lift its density above beta,
            # and with a handful of fluid neighbours its row of (4) is nearly all wall part, so
            # it takes p = 0 (a surface particle under either surface condition)
            self.sparse = np.diff(q.start) < c.surface_neighbours
            P.surface |= self.sparse
        if B and walls:
            self.update_ghosts()

    def update_ghosts(self):
        """The ghosts' pairs and rows (23)-(24), the wall fit and the dry points (walls.conditions)."""
        P, c, B = self.particles, self.c, self.boundary
        with self._phase("neighbours"):
            self.gpairs = self.neighbours["ghost"].pairs(B.xg, P.x)
            # ghosts to integration points: found once while no part moves
            if not B.static:
                self.gwpairs = self.neighbours["ghost_wall"].pairs(B.xg, B.x)
            elif "ghost_wall" not in self.static_pairs:
                self.gwpairs = self.static_pairs["ghost_wall"] = find_pairs(B.xg, B.x, c.r_e, c.h, c.kernel, c.box)
            else:
                self.gwpairs = self.static_pairs["ghost_wall"]
        with self._phase("ghosts"):
            fit = self.projection_at is not None and c.wall_fit
            static = self.static_pairs if B.static else None
            self.ghosts = conditions.ghost_rows(c, P.x, P.m / P.rho, B, self.gpairs, self.gwpairs, fit, static,
                                                self.neighbours)
            conditions.pressure_rows(c, self.ghosts, self.gpairs, P.surface, P.p)

    def wall_velocity(self, u, condition=True):
        """u at the integration points: the mirror (27)-(30) of the ghosts' if condition, else a copy."""
        return conditions.wall_velocity(self.ghosts, self.boundary, u, condition)

    def projection_velocity(self, u_star):
        """u* where (26) takes the projection form: fitted at the wall's surface point, or the
        ghost's (igcb.projection_velocity); None where no point takes it."""
        if self.projection_at is None:
            return None
        if self.c.wall_fit:
            return self.ghosts.G_wall @ u_star
        return self.wall_velocity(u_star, condition=False)

    def neumann_offset(self, u_wall, dt):
        """(26) p_k = p_g + d dp/dn: the part of the integration-point pressure not depending on p,
        with u_wall = projection_velocity(u*) of this step."""
        return conditions.neumann_offset(self.c, self.boundary, self.ghosts, self.projection_at, u_wall, dt)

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
        div = op.divergence(q.start, q.j, q.sep, q.f, P.m, P.rho, u_star)
        if self.boundary:
            wq = self.wpairs
            # the mirror counts the wall twice (the Neumann condition already does)
            u_k = self.wall_velocity(u_star, condition=not c.copy_divergence)
            div += wop.divergence(wq.start, wq.j, wq.sep, wq.f, self.boundary.w, u_k, u_star)
        drho = c.rho_ref - P.rho
        if c.alpha_compression_near_surface:
            # truncated kernels under the surface read as expansion; use compression only there
            near = op.any_neighbour(q.start, q.j, P.surface)
            drho = np.where(near, np.minimum(drho, 0.0), drho)
        return c.rho0 / dt * div + c.alpha * drho / dt**2

    def solve_pressure(self, rhs, u_wall, dt):
        """(4) with the free-surface condition and the walls (pressure.assembly); with bodies
        under the implicit scheme, their accelerations are solved with it (bodies.coupling)."""
        P, c, B = self.particles, self.c, self.boundary
        mirror = c.surface_mirror and P.surface.any()
        unknown = ~self.sparse if mirror else ~P.surface
        coupled = c.implicit_bodies and self.dynamic_bodies
        with self._phase("poisson_assembly"):
            offset = None
            if B:
                if coupled:
                    coupling.set_accelerations(B, self.dynamic_bodies)  # unknowns now: solved with p below
                offset = self.neumann_offset(u_wall, dt)
                system = assembly.assemble(c, P, self.pairs, unknown, rhs, mirror, self.wpairs, B.w, self.ghosts.G_p, offset)
            else:
                system = assembly.assemble(c, P, self.pairs, unknown, rhs, mirror)
        with self._phase("poisson_solve"):
            poisson = assembly.PoissonSystem(system, self.preconditioners)
            x0 = P.p[poisson.unknown]
            if coupled:
                wall = coupling.WallPressure(B, self.wpairs, self.ghosts.G_p, P.rho, P.m, self.dynamic_bodies, c.normal_torque)
                # the forces known before the solve: the viscous reactions and the contacts
                known = self.with_contact(self.part_forces_from(self.reaction, self.reaction_viscous))
                p, report = self.coupling.solve(poisson, system.b, x0, offset, wall, known, c.g, c.rho0)
            else:
                p, report = poisson.solve(system.b, x0)
            self.preconditioners.report(report.iterations)
            p = poisson.level(p)
        if coupled:  # the Schur complement's solves, reported apart from the step's solve
            self._timer["coupling"] = self.coupling.refresh_time
            self._timer["poisson_solve"] -= self.coupling.refresh_time
        return p, report

    def wall_pressure(self, p, u_wall, dt):
        """(26) integration-point pressure p_k = p_g + d rho (g - a) . n; 0 + offset without fluid."""
        return self.ghosts.G_p @ p + self.neumann_offset(u_wall, dt)

    def corrector(self, u_star, p, dt, u_wall=None):
        """(5) u^{n+1} = u* - dt/rho grad p^{n+1}, grad p with its wall part (19)."""
        P, q = self.particles, self.pairs
        acc = op.pressure_acceleration(q.start, q.j, q.sep, q.f, P.m, P.rho, p)
        if self.boundary:
            wq = self.wpairs
            self.p_wall = self.wall_pressure(p, u_wall, dt)
            acc += wop.pressure(wq.start, wq.j, wq.sep, wq.f, self.boundary.w, self.p_wall, p, P.rho, P.m, self.reaction)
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
        rows of a square lattice to slide into a hexagonal packing (docs/method.md). The
        difference form -1/rho_i [sum_j V_j (p_j - p_i) + sum_k w_k (p_k - p_i)] grad W has no such
        part. At surface particles and their neighbours the symmetric form is the difference form
        completed by the mirror pressure -p_i beyond the surface, so it is kept there. The walls'
        reactions keep the symmetric wall part, so walls and bodies carry the pressure level; the
        change is internal to the fluid and its sum is not zero (reported in run.json).
        """
        P, q = self.particles, self.pairs
        acc = op.pressure_acceleration_difference(q.start, q.j, q.sep, q.f, P.m, P.rho, p)
        if self.boundary:
            wq = self.wpairs
            reaction = np.zeros_like(self.reaction)  # not booked: the symmetric part was
            acc += wop.pressure(wq.start, wq.j, wq.sep, wq.f, self.boundary.w, self.p_wall, -p, P.rho, P.m, reaction)
        interior = ~op.any_neighbour(q.start, q.j, P.surface)
        return np.where(interior[:, None], acc - acc_symmetric, 0.0)

    def move(self, dt):
        """x^{n+1} = x^n + dt u^{n+1}, then periodic wrap; optionally no crossing of walls."""
        P, c = self.particles, self.c
        P.x = P.x + dt * P.u
        self.wrap_periodic()
        if self.boundary and c.wall_gap > 0.0:
            self.kept_out = keep_out(self.boundary, P.x, P.u, P.m, self.wpairs, c.r_e, c.wall_gap, dt, self.reaction)

    def wrap_periodic(self):
        self.c.box.wrap(self.particles.x)

    def shift(self, dt):
        """Particle shifting (fluid.shifting), its velocity change booked as an internal force."""
        P, B = self.particles, self.boundary
        with self._phase("shifting"):
            wall = (self.wpairs, B.w) if B else None
            dr, du = shift(self.c, P.x, P.u, P.m, P.rho, P.surface, self.pairs, wall, dt)
            if du is not None:
                P.u = P.u + du
                # not a pair force: the momentum it adds is booked with the step's internal force
                self.internal_force = self.internal_force + (P.m @ du) / dt
            P.x = P.x + dr
            self.wrap_periodic()

    def part_forces(self):
        """(36)-(37) force (fx, fy) and torque about the reference point of every wall and body."""
        forces = self.part_forces_from(self.reaction, self.reaction_viscous)
        if self.c.normal_torque:
            self.internal_torque = untaken_torque(self.boundary, self.reaction, forces, self.dynamic_bodies)
        return forces

    def part_forces_from(self, reaction, viscous=None):
        """(36)-(37) for each part from the given reactions (bodies.forces.part_forces)."""
        return part_forces(self.boundary, reaction, viscous, {b.part for b in self.dynamic_bodies}, self.c.normal_torque)

    def touch(self, dt):
        """The contact forces of this step's configuration (bodies.contact) and their load per part."""
        self.contact_forces = self.contacts.forces(self.boundary.parts, self.dynamic_bodies, dt)
        self.contact_load = contact_totals(self.contact_forces, len(self.boundary.parts))

    def with_contact(self, forces):
        """(fx, fy, M) per part with this step's contact load added."""
        if not self.contacts:
            return forces
        return [tuple(np.add(f, self.contact_load[k])) for k, f in enumerate(forces)]

    def advance_bodies(self, dt):
        """(31)-(32) by Euler's method with this step's force and moment (36)-(37), and the contacts'."""
        loads = self.with_contact(self.forces)
        for body in self.dynamic_bodies:
            fx, fy, torque = loads[body.part]
            body.advance((fx, fy), torque, self.c.g, dt)

    def check_overlap(self):
        if not self.dynamic_bodies:
            return
        parts = self.boundary.parts
        if self.contacts:
            gap = self.contacts.settings.gap
            for f in self.contact_forces:  # a contact too soft for its impact lets a body through
                body = next(b for b in self.dynamic_bodies if b.part == f.body)
                depth = f.overlap - gap  # past the other's surface, not only within the gap
                if depth > DEEPEST_CONTACT * np.sqrt(body.props.area):
                    raise RunFailure(f"body '{parts[f.body].name}' has gone {depth:.3g} m into '{parts[f.other].name}': "
                                     "the contact is too soft for this impact (lower contact.steps or time.dt)")
            return
        hit = overlapping(self.boundary)
        if hit:
            raise RunFailure(f"body '{hit[0]}' overlaps '{hit[1]}' (contact.enabled is false)")

    def dry_step(self, dt) -> StepReport:
        """A step without fluid: the bodies under gravity and their contacts."""
        with self._phase("bodies"):
            self.forces = [(0.0, 0.0, 0.0)] * len(self.boundary.parts)
            self.advance_bodies(dt)
            self.time += dt
            self.step += 1
            self.boundary.set_time(self.time)
            self.check_overlap()
        return StepReport(phases=dict(self._timer), poisson=PoissonSolve(0, 0.0, True))

    # -- the step -----------------------------------------------------------------------
    def advance(self, dt) -> StepReport:
        """One step n -> n+1 of the fractional step method."""
        self._timer = {}
        self.reaction[:] = 0.0
        self.reaction_viscous[:] = 0.0
        for body in self.dynamic_bodies:
            body.hold(self.time)
        if self.contacts:
            with self._phase("bodies"):
                self.touch(dt)
        if self.particles.n == 0 and self.boundary:
            return self.dry_step(dt)
        with self._phase("predictor"):
            u_star = self.predictor(dt)  # (3)
            rhs = self.poisson_rhs(u_star, dt)  # (4) right-hand side
            u_wall = self.projection_velocity(u_star) if self.boundary else None  # for (26)
        p, report = self.solve_pressure(rhs, u_wall, dt)  # (4)
        with self._phase("corrector"):
            self.particles.p = p
            self.particles.u = self.corrector(u_star, p, dt, u_wall)  # (5)
            self.move(dt)
        with self._phase("bodies"):
            self.forces = self.part_forces() if self.boundary else []  # (36)-(37)
            self.advance_bodies(dt)  # (31)-(32) with this step's reactions
            self.time += dt
            self.step += 1
            if self.boundary:
                self.boundary.set_time(self.time)
                self.check_overlap()
        shifting = self.c.shifting > 0.0
        self.update_neighbours(walls=not shifting)
        if shifting:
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
