"""The case file's problem tables: geometry, fluid, gravity, time, output, probes, walls and bodies."""

from dataclasses import dataclass

import numpy as np

from ..errors import CaseError
from .expressions import evaluate
from .schema import each, in_range, key, non_negative, positive

Vec2 = tuple[float, float]


Expr = float | str


@dataclass(frozen=True)
class Case:
    name: str = key("case", "name of the case, used in outputs")
    description: str = key("", "one line saying what the case is")


@dataclass(frozen=True)
class Region:
    shape: str = key("rectangle", "shape of the fluid region", choices=("rectangle", "circle"))
    lower: Vec2 = key((0.0, 0.0), "rectangle: lower-left corner [m]")
    size: Vec2 = key((1.0, 1.0), "rectangle: width and height [m]", check=each(positive))
    center: Vec2 = key((0.0, 0.0), "circle: centre [m]")
    radius: float = key(0.5, "circle: radius [m]", check=positive)
    velocity: tuple[Expr, Expr] = key((0.0, 0.0), "initial velocity [m/s]: numbers or formulas of x, y")
    pressure: Expr = key(0.0, "initial pressure [Pa]: a number or a formula of x, y")

    def validate(self):
        sample = np.array([0.1, 0.3]), np.array([0.2, 0.7])
        try:
            for k, e in enumerate(self.velocity):
                evaluate(e, *sample, f"velocity[{k}]")
            evaluate(self.pressure, *sample, "pressure")
        except CaseError as exc:
            return str(exc)
        return None


@dataclass(frozen=True)
class Fluid:
    spacing: float = key(0.005, "l0, initial particle spacing [m]; the lattice is generated from it", check=positive)
    density: float = key(1000.0, "rho0, reference density [kg/m^3]", check=positive)
    viscosity: float = key(1.0e-3, "nu, kinematic viscosity [m^2/s]", check=non_negative)
    relaxation_steps: int = key(
        200, "iterations of particle relaxation at set-up where walls or bodies cut the lattice (0: none)", check=non_negative
    )
    region: tuple[Region, ...] = key((), "a region filled with fluid particles on a square lattice of spacing l0")

    def validate(self):
        return None


@dataclass(frozen=True)
class Domain:
    lower: Vec2 = key((0.0, 0.0), "lower-left corner of the domain [m]; particles leaving it stop the run")
    upper: Vec2 = key((1.0, 1.0), "upper-right corner of the domain [m]")
    periodic: tuple[bool, bool] = key((False, False), "periodic in x, in y")

    def validate(self):
        if not (self.upper[0] > self.lower[0] and self.upper[1] > self.lower[1]):
            return "upper must exceed lower in x and y"
        return None


@dataclass(frozen=True)
class Contact:
    enabled: bool = key(
        True,
        "bodies that touch a wall or each other are pushed apart by a spring-dashpot with friction "
        "(bodies/contact.py); false: touching stops the run",
    )
    restitution: float = key(0.5, "e, rebound speed over impact speed", check=in_range(0.15, 1.0))
    friction: float = key(0.3, "mu, Coulomb friction coefficient", check=non_negative)
    rolling: float = key(
        0.02,
        "mu_r, rolling resistance: the largest couple resisting a body's rolling is mu_r R F_n, R its radius "
        "and F_n the contact's normal force (0: a round body rolls freely)",
        check=non_negative,
    )
    gap: float | None = key(
        None,
        "distance between surfaces at which contact begins [m], the layer of fluid it leaves; default: r_e "
        "(closer, each surface's ghosts would land in the other's cells)",
    )
    steps: float = key(
        30.0, "time steps a contact lasts: sets the stiffness from dt and the bodies' masses", check=in_range(4.0, 1.0e6)
    )

    def validate(self):
        return None if self.gap is None or self.gap >= 0.0 else "gap must be >= 0"


@dataclass(frozen=True)
class Physics:
    gravity: Vec2 = key((0.0, -9.8), "g, gravitational acceleration [m/s^2]")


@dataclass(frozen=True)
class Time:
    dt: float = key(doc="time step [s]", check=positive)
    end: float = key(doc="end time [s]", check=positive)
    velocity_scale: float = key(
        0.0, "velocity for the CFL check [m/s]; 0: the largest initial speed or sqrt(g H) over the fluid's height H",
        check=non_negative,
    )
    limits: str = key(
        "error",
        "a dt beyond the CFL (0.25 h / U) or viscous (0.125 h^2 / nu) limit: 'error' stops at set-up, 'warn' proceeds",
        choices=("error", "warn"),
    )

    def validate(self):
        return None if self.dt <= self.end else "dt must not exceed end"


@dataclass(frozen=True)
class Output:
    every: float = key(doc="simulated time between snapshots [s]", check=positive)
    checkpoint: int = key(1000, "steps between checkpoints (OUT/checkpoint.npz; one is also written at the end)", check=positive)


@dataclass(frozen=True)
class Guard:
    max_speed: float = key(
        0.0, "a particle faster than this stops the run [m/s]; 0: 10 x the velocity scale of the dt check", check=non_negative
    )


@dataclass(frozen=True)
class Probe:
    name: str = key(doc="name of the probe, used in probes.csv")
    type: str = key(
        "point",
        "'point': pressure and velocity at position; 'gauge': the free surface on the line start-end "
        "(where the kernel sum of particle volumes falls to 0.5), and p, u there",
        choices=("point", "gauge"),
    )
    position: Vec2 = key((0.0, 0.0), "point: where to sample [m]")
    start: Vec2 = key((0.0, 0.0), "gauge: the end of the line inside the fluid [m]")
    end: Vec2 = key((0.0, 1.0), "gauge: the end of the line above the fluid [m]")

    def validate(self):
        return "a gauge needs start and end apart" if self.type == "gauge" and self.start == self.end else None


@dataclass(frozen=True)
class MeshSpec:
    type: str = key("tank", "mesh: a built-in generator or a gmsh file", choices=("tank", "box", "disk", "annulus", "gmsh"))
    lower: Vec2 = key((0.0, 0.0), "tank: lower-left corner of the inside; box: lower-left corner [m]")
    size: Vec2 = key((1.0, 1.0), "tank: width and height of the inside; box: width and height [m]", check=each(positive))
    thickness: float = key(0.0, "tank: wall thickness [m], at least r_e; 0: 2 r_e (then no point the fluid sees is nearer the outside)", check=non_negative)
    closed_top: bool = key(False, "tank: close the top too")
    center: Vec2 = key((0.0, 0.0), "disk, annulus: centre [m]")
    radius: float = key(0.05, "disk: radius; annulus: outer radius [m]", check=positive)
    inner_radius: float = key(0.0, "annulus: inner radius [m]", check=non_negative)
    cell: float = key(0.0, "cell size [m]; 0: l0", check=non_negative)
    file: str = key("", "gmsh: .msh file, relative to the case file")
    group: str = key("", "gmsh: the physical group holding this wall's cells")


@dataclass(frozen=True)
class Motion:
    velocity: Vec2 = key((0.0, 0.0), "constant translation velocity [m/s]")
    amplitude: Vec2 = key((0.0, 0.0), "sinusoidal translation a sin(2 pi f t + phase) - a sin(phase) [m]")
    frequency: float = key(0.0, "f of the sinusoidal translation [Hz]", check=non_negative)
    phase: float = key(0.0, "phase of the sinusoidal translation [rad]")
    omega: float = key(0.0, "constant angular velocity about the reference point [rad/s]")
    angle_amplitude: float = key(0.0, "sinusoidal rotation theta_a sin(2 pi f_theta t) [rad]")
    angle_frequency: float = key(0.0, "f_theta of the sinusoidal rotation [Hz]", check=non_negative)
    surface_velocity: Vec2 = key((0.0, 0.0), "velocity of the wall material along a wall that stays in place (a lid, a belt) [m/s]")


@dataclass(frozen=True)
class Wall:
    name: str = key(doc="name of the wall, used in walls.csv")
    mesh: MeshSpec = key(default_factory=MeshSpec, doc="the wall's cells")
    condition: str = key("no-slip", "velocity condition (27)-(30)", choices=("no-slip", "slip"))
    integration_points: int = key(1, "Gauss points per cell: quads 1 or 4, triangles 1 or 3", choices=(1, 3, 4))
    reference: Vec2 | None = key(None, "point the torque is taken about and the rotation is about [m]; default: the mesh centroid")
    motion: Motion = key(default_factory=Motion, doc="prescribed motion; all zero: fixed")


def _dofs(v):
    bad = [d for d in v if d not in ("x", "y", "theta")]
    return f"unknown degree of freedom {bad[0]!r} (x, y, theta)" if bad else None


@dataclass(frozen=True)
class Body:
    name: str = key(doc="name of the body, used in bodies.csv")
    density: float = key(doc="rho_r, density of the body [kg/m^3]", check=positive)
    mesh: MeshSpec = key(default_factory=lambda: MeshSpec(type="disk"), doc="the body's cells (disk, box or gmsh)")
    condition: str = key("no-slip", "velocity condition (27)-(30) on its surface", choices=("no-slip", "slip"))
    integration_points: int = key(1, "Gauss points per cell: quads 1 or 4, triangles 1 or 3", choices=(1, 3, 4))
    fixed: tuple[str, ...] = key((), "degrees of freedom held fixed: any of x, y, theta", check=_dofs)
    velocity: Vec2 = key((0.0, 0.0), "initial velocity of the centroid [m/s]")
    omega: float = key(0.0, "initial angular velocity [rad/s]")
    prescribed: bool = key(False, "move by [body.motion] instead of by the fluid")
    release: float = key(
        0.0, "time the body is let go [s]: held fixed before it while the fluid settles around it (0: free from the start)",
        check=non_negative,
    )
    motion: Motion = key(default_factory=Motion, doc="prescribed motion (with prescribed = true)")

    def validate(self):
        if self.release > 0 and (any(self.velocity) or self.omega):
            return "a body held until its release starts at rest: velocity and omega must be 0 with release > 0"
        return None
