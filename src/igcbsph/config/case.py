"""The case file: every key, its default and its check, read once into frozen configuration."""

import copy
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import CaseError
from .expressions import evaluate
from .schema import build, commented, each, in_range, key, non_negative, positive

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
        return None if self.region else "at least one [[fluid.region]] is required"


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
class Physics:
    gravity: Vec2 = key((0.0, -9.8), "g, gravitational acceleration [m/s^2]")


@dataclass(frozen=True)
class Kernel:
    type: str = key("quintic", "smoothing kernel", choices=("quintic", "wendland2", "cubic"))
    radius: float = key(
        3.65,
        "influence radius r_e in units of l0 (the kernel's support; the paper's 3.3). The quintic's square "
        "lattice is stable under pressure only for 3.6-3.9, and its first row over a floor only up to "
        "3.68 (docs/method.md, 7.1)",
        check=in_range(1.5, 6.0),
    )


@dataclass(frozen=True)
class ISPH:
    alpha: float = key(2.0e-2, "stabilization parameter of the density term in (4) (the paper: 5e-3)", check=in_range(0.0, 1.0))
    beta: float = key(
        0.95,
        "free-surface threshold: rho < beta rho0 marks a surface particle (p = 0). Not used where the "
        "fluid fills the space its walls, bodies and periodic box leave it (no free surface there: "
        "the pressure level is pinned instead); 0: no surface particle anywhere",
        check=in_range(0.0, 1.0),
    )
    surface_neighbours: float = key(
        0.25,
        "a particle with fewer fluid neighbours than this fraction of a full lattice's is a surface "
        "particle too, whatever its density with the walls' part (18): a film or a drop on a wall "
        "(0: off, the paper; no effect where beta = 0)",
        check=in_range(0.0, 1.0),
    )
    alpha_surface: str = key(
        "compression",
        "density term at surface particles and their neighbours: 'full' (the paper) or 'compression' "
        "(alpha * min(0, rho0 - rho) there)",
        choices=("full", "compression"),
    )
    surface_pressure: str = key(
        "mirror",
        "free-surface condition: 'zero' (p = 0 at surface particles, the paper) or 'mirror' (surface "
        "particles solved too, with p = -p_i in the empty part of the kernels by the surface: p = 0 at "
        "the surface)",
        choices=("zero", "mirror"),
    )
    gradient: str = key(
        "symmetric",
        "pressure gradient (9), (19): 'symmetric' (p_i + p_j, the paper) or 'consistent' (the same less "
        "its zero-order part 2 p_i sum V grad W, except at surface particles and their neighbours, where "
        "the symmetric form is the difference form completed by the mirror pressure; the walls' "
        "reactions keep the symmetric part). Under pressure the zero-order part makes the square "
        "lattice slide towards a hexagonal one (docs/method.md, 7.1)",
        choices=("symmetric", "consistent"),
    )
    reference_density: str = key(
        "lattice",
        "rho0 in the density term: 'lattice' (the summation density of a full lattice) or 'nominal'",
        choices=("lattice", "nominal"),
    )


@dataclass(frozen=True)
class Poisson:
    solver: str = key("bicgstab", "Krylov solver of the pressure Poisson system", choices=("bicgstab", "gmres", "direct"))
    preconditioner: str = key(
        "auto",
        "preconditioner: 'auto' (ILU below 4,000 unknowns, classical AMG from there: the faster of the "
        "two at each size, benchmarks/step_cost.py), 'amg' (classical Ruge-Stueben), 'sa-amg' "
        "(smoothed aggregation), 'ilu', 'jacobi', 'none'",
        choices=("auto", "amg", "sa-amg", "ilu", "jacobi", "none"),
    )
    tolerance: float = key(1.0e-8, "relative residual at which the solve stops", check=in_range(1e-14, 1e-2))
    max_iterations: int = key(500, "iterations before the solve is declared failed", check=positive)
    preconditioner_reuse: int = key(10, "steps a preconditioner is kept before it is rebuilt (1: every step)", check=positive)


@dataclass(frozen=True)
class Shifting:
    enabled: bool = key(True, "particle shifting (Lind et al. 2012); off: the paper's method")
    coefficient: float = key(4.0, "A in dr = -A h U dt grad C (forms 'peak' and 'velocity'; Lind et al. 2012 use 2 with U = |u_i|)", check=positive)
    form: str = key(
        "peak",
        "shifting distance: 'peak' (-A h U dt grad C with U the fluid's largest speed, the reference "
        "speed of Sun et al. 2017), 'velocity' (U = |u_i|, Lind et al. 2012: no shift where the flow "
        "stagnates) or 'constant' (-D h^2 grad C every step, D = shifting.diffusion: it also acts in "
        "still water)",
        choices=("peak", "velocity", "constant"),
    )
    diffusion: float = key(0.05, "D in dr = -D h^2 grad C (form 'constant')", check=in_range(0.0, 0.25))
    near_surface: str = key(
        "surface",
        "at the free surface: 'surface' (only the tangential part at surface particles, Lind et al. 2012) "
        "or 'band' (only the tangential part at surface particles and their neighbours, the normal from "
        "the kernel's zero-order moment, as Khayyer et al. 2017; none at band particles next to a wall)",
        choices=("surface", "band"),
    )
    velocity: str = key(
        "taylor",
        "the velocity a shifted particle carries: 'taylor' (u + (dr . grad) u, Lind et al. 2012; not "
        "conservative) or 'kept' (u unchanged, so sum m u is unchanged by the shift)",
        choices=("taylor", "kept"),
    )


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


@dataclass(frozen=True)
class Coupling:
    scheme: str = key(
        "implicit",
        "fluid-body coupling: 'implicit' (the bodies' accelerations solved with the pressure) or "
        "'staggered' (the paper's conventional serial staggered scheme: the acceleration of the "
        "previous step in (26); unstable for the paper's cylinder: the added mass, docs/method.md)",
        choices=("implicit", "staggered"),
    )
    integrator: str = key(
        "euler",
        "body update (31)-(32): 'euler' (explicit, the paper's) or 'symplectic' (semi-implicit Euler)",
        choices=("euler", "symplectic"),
    )
    torque: str = key(
        "normal",
        "moment (37) on a body: 'reactions' (the paper: every reaction at its integration point, so "
        "fluid and bodies conserve angular momentum exactly) or 'normal' (the viscous reactions so; "
        "the others, pressure and keep-out, by their component along the normal of the face that "
        "holds the point's surface point, at the face's midpoint: the moment of the pressure over "
        "the surface, none on a circle. The pair forces' tangential parts otherwise turn a round "
        "body by the particles' disorder. What the body does not take is reported in run.json)",
        choices=("normal", "reactions"),
    )


@dataclass(frozen=True)
class IGCB:
    ghost: str = key(
        "mls",
        "ghost-point interpolation (23)-(24): 'shepard' (the paper), 'mls' (linear wherever the fit is "
        "well posed: a row whose weights' magnitudes sum past 3 is blended toward Shepard, and is "
        "Shepard from 6; so is a row whose fluid spreads less than 0.3 l0 along the wall normal, "
        "Shepard from 0.2 l0: a film), or 'hybrid' (MLS where the ghost's full kernel sum is at "
        "least beta, Shepard elsewhere)",
        choices=("hybrid", "shepard", "mls"),
    )
    divergence_velocity: str = key(
        "copy",
        "integration-point velocity in the divergence (22): 'copy' the ghost's u* (no jump in the "
        "normal component) or 'mirror' it by the wall condition (the paper)",
        choices=("copy", "mirror"),
    )
    keep_out: float = key(
        0.25,
        "a particle whose move ends inside a wall or closer than this many l0 to it is put back there, "
        "its approach velocity removed and the impulse given to the wall (0: off, the paper)",
        check=in_range(0.0, 0.5),
    )
    neumann: str = key(
        "auto",
        "wall pressure gradient in (26): 'paper' rho (g - a_wall) . n (25), or 'projection' "
        "rho/dt (u*_g - v_wall^{n+1}) . n, which equals (25) for fluid that does not cross the wall "
        "and pushes back fluid that does; 'auto': projection at the walls (under (25) their concave "
        "corners oscillate), (25) at the bodies the fluid moves (there the projection reads u* off "
        "the film a body lifts out of the water and throws it, turning the body)",
        choices=("auto", "projection", "paper"),
    )
    projection_velocity: str = key(
        "wall",
        "u*_g in the projection condition: 'ghost' (u* at the ghost point, d/2 inside the fluid) or "
        "'wall' (a linear fit about a point 0.75 l0 inside, evaluated at the wall: the ghost's value is "
        "off by d/2 d(u.n)/dn, which over dt is a spurious wall pressure gradient in a standing wave; "
        "a point with under 0.5 of a kernel of water at that centre, a film, takes (25))",
        choices=("ghost", "wall"),
    )
    dry_pressure: str = key(
        "atmospheric",
        "pressure at the wall points by the free surface: 'extrapolated' from the ghost's fit as anywhere "
        "else (the paper; above the water line the fit extrapolates the hydrostatic profile to a "
        "suction that pulls the contact line down the wall), 'clipped' (the air's pressure, p_g = 0, "
        "where the fit read with the last step's pressures falls below it at a ghost with a surface "
        "particle in its kernel: p_g >= 0 there, switched without a jump) or 'atmospheric' (as "
        "'clipped', and p_g = 0 at every point whose fit centre, 0.75 l0 off the wall, has under half "
        "a kernel of water and wall, the points in the air, unless the fit reads over 5 rho g l0 "
        "there: water pressed on the wall)",
        choices=("extrapolated", "clipped", "atmospheric"),
    )


@dataclass(frozen=True)
class Config:
    case: Case
    fluid: Fluid
    time: Time
    output: Output
    domain: Domain
    physics: Physics
    kernel: Kernel
    isph: ISPH
    poisson: Poisson
    shifting: Shifting
    igcb: IGCB
    coupling: Coupling
    guard: Guard
    wall: tuple[Wall, ...] = key((), "a wall: a mesh of cells, fixed or moving")
    body: tuple[Body, ...] = key((), "a rigid body: a mesh of cells with a density, moved by the fluid")
    probe: tuple[Probe, ...] = key((), "a probe sampled every step into probes.csv: a point or a free-surface gauge")


def parse_value(text: str):
    """A --set value: TOML syntax (numbers, booleans, [lists], "strings"), else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(table: dict, dotted: str, value, where: str):
    """Set table[a][b][c] = value for dotted 'a.b.c'; a number selects an array-of-tables entry."""
    parts = dotted.split(".")
    node = table
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise CaseError(f"{where}: --set {dotted}: '{part}' is not an index of {len(node)} entries")
            if last:
                node[int(part)] = value
            else:
                node = node[int(part)]
            continue
        if not isinstance(node, dict):
            raise CaseError(f"{where}: --set {dotted}: '{'.'.join(parts[:k])}' is not a table")
        if last:
            node[part] = value
        else:
            node = node.setdefault(part, {})


def load(source, overrides=()) -> Config:
    """Read, override and validate a case: source is a case file's path or a dict shaped like
    one ({"fluid": {"spacing": 0.01}, ...}); overrides are KEY=VALUE strings (as --set takes
    them) or a dict of dotted keys and values ({"fluid.spacing": 0.01})."""
    if isinstance(source, Mapping):
        table, path = copy.deepcopy(dict(source)), Path("case")
    else:
        path = Path(source)
        try:
            text = path.read_text()
        except FileNotFoundError:
            raise CaseError(f"{path}: case file not found") from None
        except IsADirectoryError:
            raise CaseError(f"{path}: is a folder, not a case file") from None
        except OSError as exc:
            raise CaseError(f"{path}: cannot be read: {exc.strerror}") from None
        try:
            table = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise CaseError(f"{path}: malformed TOML: {exc}") from None
    if isinstance(overrides, Mapping):
        for k, v in overrides.items():
            apply_override(table, str(k).strip(), _toml_like(v), str(path))
    else:
        for item in overrides:
            if "=" not in item:
                raise CaseError(f"{path}: --set {item}: expected KEY=VALUE")
            k, v = item.split("=", 1)
            apply_override(table, k.strip(), parse_value(v.strip()), str(path))
    for group in ("wall", "body"):
        for item in table.get(group, []) if isinstance(table.get(group), list) else []:
            mesh = item.get("mesh") if isinstance(item, dict) else None
            if isinstance(mesh, dict) and isinstance(mesh.get("file"), str) and mesh["file"]:
                # mesh files are named relative to the case file
                mesh["file"] = str((path.parent / mesh["file"]).resolve())
    return build(Config, table, f"{path}:")


def _toml_like(v):
    """A Python value as TOML would have given it: tuples and arrays as lists."""
    if isinstance(v, (tuple, list)) or hasattr(v, "tolist"):
        v = v.tolist() if hasattr(v, "tolist") else v
        return [_toml_like(x) for x in v] if isinstance(v, (tuple, list)) else v
    return v


def defaults_text() -> str:
    head = "# igcbsph case file: every key with its default. SI units throughout.\n"
    examples = {"time.dt": 5.0e-4, "time.end": 1.0, "output.every": 0.05}
    return head + commented(Config, examples=examples) + "\n"
