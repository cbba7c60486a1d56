"""The case turned into a model: constants, particles on their lattice, walls and bodies, set-up removal and relaxation."""

from dataclasses import replace

import numpy as np

from ..bodies.contact import ContactSettings
from ..errors import CaseError
from ..fluid.kernels import KERNEL_IDS, lattice_distances, lattice_sum, smoothing_length
from ..fluid.neighbours import Box
from ..fluid.particles import from_regions
from ..model import Constants, Model
from ..pressure import petsc
from ..pressure.solvers import SolverSettings
from ..walls.boundary import assemble, covered, overlapping
from ..walls.container import fills_container
from ..walls.ghosts import GHOST_IDS
from .checks import check_inside_domain, check_periodic_lengths, check_regions_in_tanks
from .parts import bodies_from_config, walls_from_config
from .relax import free_surface_of_lattice, relax


def build_model(cfg, relaxation=True) -> Model:
    """Particles on their lattice, walls and bodies as integration points, and the model.

    relaxation=False skips the set-up relaxation (a resumed run replaces the particles anyway).
    """
    check_regions_in_tanks(cfg)
    c = constants_from(cfg)
    check_periodic_lengths(cfg, c.r_e)
    particles = from_regions(cfg.fluid.region, cfg.fluid.spacing, cfg.fluid.density)
    check_inside_domain(particles.x, cfg, "at set-up")
    wall_parts = walls_from_config(cfg, c.l0, c.r_e)
    body_parts, bodies = bodies_from_config(cfg, c.l0, c.r_e, len(wall_parts))
    parts = wall_parts + body_parts
    removed = 0
    lattice_x, lattice_m = particles.x, particles.m
    if parts:
        # Walls take the lattice points inside or within l0/2 of them. A body takes only those
        # inside it, so that the water it displaces is close to its own area: the l0/2 ring
        # around a cylinder of radius 10 l0 is 16 particles more, a void that the surface test
        # reads as free surface and that closes only over seconds, while buoyancy sees it (held
        # neutral cylinder, l0 = 0.005: +0.26 % of its weight at 1 s; with this rule within
        # 0.08 % from 0.2 s on). The set-up relaxation pushes the particles near the body off it.
        hit = covered(particles.x, wall_parts, c.l0) | covered(particles.x, body_parts, c.l0, margin=0.0)
        removed = int(hit.sum())
        particles = particles.subset(~hit)
        if particles.n == 0 and len(lattice_x):
            raise CaseError("every fluid particle lies inside a wall or body: check fluid.region against them")
    boundary = assemble(parts, c.r_e) if parts else None
    if boundary is not None and bodies:
        pair = overlapping(boundary)
        if pair:
            raise CaseError(f"body '{pair[0]}' overlaps '{pair[1]}' at the start")
    filled = c.beta > 0.0 and fills_container(particles.x, parts, c.box, c.l0)
    if filled:
        c = replace(c, beta=0.0, surface_neighbours=0.0)  # no free surface anywhere
    model = Model(particles, c, solver_settings(cfg.poisson), boundary, bodies, contact_settings(cfg.contact, c.r_e))
    model.fills_container = filled
    if relaxation and boundary is not None and cfg.fluid.relaxation_steps > 0 and removed > 0:
        frozen = free_surface_of_lattice(lattice_x, lattice_m, boundary, c)[~hit]
        relax(c, model.particles, model.boundary, frozen, cfg.fluid.relaxation_steps)
        model.update_neighbours()
    model.removed_at_setup = removed
    return model


def constants_from(cfg) -> Constants:
    kernel = KERNEL_IDS[cfg.kernel.type]
    l0 = cfg.fluid.spacing
    r_e = cfg.kernel.radius * l0
    h = smoothing_length(kernel, r_e)
    rho0 = cfg.fluid.density
    rho_ref = lattice_sum(l0, rho0, r_e, h, kernel) if cfg.isph.reference_density == "lattice" else rho0
    d = cfg.domain
    box = Box(
        lower=np.array(d.lower, dtype=np.float64),
        length=np.array(d.upper, dtype=np.float64) - np.array(d.lower, dtype=np.float64),
        periodic=np.array(d.periodic, dtype=np.bool_),
    )
    return Constants(
        l0=l0, rho0=rho0, nu=cfg.fluid.viscosity, g=np.array(cfg.physics.gravity, dtype=np.float64),
        alpha=cfg.isph.alpha, beta=cfg.isph.beta, kernel=kernel, r_e=r_e, h=h, rho_ref=rho_ref,
        alpha_compression_near_surface=cfg.isph.alpha_surface == "compression", box=box,
        shifting=cfg.shifting.coefficient if cfg.shifting.enabled else 0.0,
        surface_mirror=cfg.isph.surface_pressure == "mirror",
        lattice_f_sum=lattice_sum(l0, rho0, r_e, h, kernel, "f"),
        kernel_volume=lattice_sum(l0, 1.0, r_e, h, kernel),
        consistent_gradient=cfg.isph.gradient == "consistent",
        shifting_diffusion=cfg.shifting.diffusion if cfg.shifting.form == "constant" else 0.0,
        shifting_band=cfg.shifting.near_surface == "band",
        shifting_taylor=cfg.shifting.velocity == "taylor",
        shifting_peak=cfg.shifting.form == "peak",
        surface_neighbours=cfg.isph.surface_neighbours * (len(lattice_distances(1.0, cfg.kernel.radius)) - 1) if cfg.isph.beta > 0 else 0.0,
        ghost=GHOST_IDS[cfg.igcb.ghost],
        copy_divergence=cfg.igcb.divergence_velocity == "copy",
        neumann=cfg.igcb.neumann,
        wall_fit=cfg.igcb.projection_velocity == "wall",
        dry_pressure=cfg.igcb.dry_pressure,
        wall_gap=cfg.igcb.keep_out * l0,
        implicit_bodies=cfg.coupling.scheme == "implicit",
        normal_torque=cfg.coupling.torque == "normal",
    )


def contact_settings(contact, r_e) -> ContactSettings | None:
    """The [contact] table as bodies.contact takes it; None where contact is off."""
    if not contact.enabled:
        return None
    gap = r_e if contact.gap is None else contact.gap
    return ContactSettings(contact.restitution, contact.friction, gap, contact.steps, rolling=contact.rolling)


def solver_settings(poisson) -> SolverSettings:
    """The [poisson] table as the solvers take it."""
    if poisson.backend == "petsc" and not petsc.available():
        raise CaseError("poisson.backend = 'petsc': petsc4py does not import here (README: the PETSc backend)")
    return SolverSettings(poisson.solver, poisson.preconditioner, poisson.tolerance, poisson.max_iterations,
                          poisson.preconditioner_reuse, poisson.backend)
