"""The case file's method tables: kernel, isph, poisson, shifting, coupling and igcb (docs/method.md)."""

from dataclasses import dataclass

from .schema import in_range, key, positive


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
        "amg",
        "preconditioner: 'amg' (classical Ruge-Stueben; the fastest step at every size measured, "
        "benchmarks/preconditioner.py), 'sa-amg' (smoothed aggregation), 'ilu', 'jacobi', 'none'",
        choices=("amg", "sa-amg", "ilu", "jacobi", "none"),
    )
    tolerance: float = key(1.0e-8, "relative residual at which the solve stops", check=in_range(1e-14, 1e-2))
    max_iterations: int = key(500, "iterations before the solve is declared failed", check=positive)
    preconditioner_reuse: int = key(10, "steps a preconditioner is kept before it is rebuilt (1: every step)", check=positive)
    backend: str = key(
        "scipy",
        "the solve's library: 'scipy' (scipy's Krylov solvers, pyamg's AMG) or 'petsc' (petsc4py's KSP, hypre's "
        "BoomerAMG for 'amg', GAMG for 'sa-amg'; where petsc4py is installed, README)",
        choices=("scipy", "petsc"),
    )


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
class Coupling:
    scheme: str = key(
        "implicit",
        "fluid-body coupling: 'implicit' (the bodies' accelerations solved with the pressure) or "
        "'staggered' (the paper's conventional serial staggered scheme: the acceleration of the "
        "previous step in (26); unstable for the paper's cylinder: the added mass, docs/method.md)",
        choices=("implicit", "staggered"),
    )
    integrator: str = key(
        "symplectic",
        "body update (31)-(32): 'symplectic' (semi-implicit Euler: moved with the new velocity) or 'euler' "
        "(explicit, the paper's; it amplifies an oscillation, so a lightly damped contact grows)",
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
