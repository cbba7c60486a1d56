"""Checks of a case against its geometry, and the time-step limits (CFL and viscous)."""

import math

import numpy as np

from ..bodies.contact import starting_contacts
from ..errors import CaseError, RunFailure


def check_periodic_lengths(cfg, r_e):
    """A periodic length under 2 r_e would put a neighbour and its own image both in reach,
    and the search keeps one image only: the kernel sums would be short."""
    for axis, name in enumerate("xy"):
        length = cfg.domain.upper[axis] - cfg.domain.lower[axis]
        if cfg.domain.periodic[axis] and length < 2.0 * r_e:
            raise CaseError(
                f"domain: periodic in {name} over {length:g} m, shorter than 2 r_e = {2.0 * r_e:g} m "
                "(a neighbour and its periodic image would both be in reach)"
            )


def check_inside_domain(x, cfg, when):
    lo = np.array(cfg.domain.lower)
    hi = np.array(cfg.domain.upper)
    out = np.any((x < lo) | (x > hi), axis=1)
    if out.any():
        k = int(np.argmax(out))
        msg = (f"particle {k} at ({x[k, 0]:.4g}, {x[k, 1]:.4g}) is outside the domain "
               f"({lo[0]:g}, {lo[1]:g})-({hi[0]:g}, {hi[1]:g})")
        if when == "at set-up":
            raise CaseError(f"fluid.region: {msg} at set-up")
        raise RunFailure(msg)


def time_step_limits(cfg, model) -> dict:
    """CFL and viscous limits of dt (Cummins & Rudman 1999; Morris et al. 1997).

    The velocity scale U is time.velocity_scale, or else the larger of the fastest initial
    particle and the long-wave speed sqrt(g H) over the fluid's height H.
    """
    c = model.c
    u = cfg.time.velocity_scale
    if u == 0.0:
        x = model.particles.x
        depth = float(x[:, 1].max() - x[:, 1].min()) + c.l0 if len(x) else 0.0
        u = max(float(np.linalg.norm(model.particles.u, axis=1).max(initial=0.0)), math.sqrt(np.linalg.norm(c.g) * depth))
    cfl = 0.25 * c.h / u if u > 0 else math.inf
    visc = 0.125 * c.h**2 / c.nu if c.nu > 0 else math.inf
    return {"velocity_scale": u, "cfl": cfl, "viscous": visc}


def check_time_step(cfg, limits, log):
    """time.dt against the limits: an error, or with time.limits = 'warn' a warning."""
    for name, what in (("cfl", "CFL limit 0.25 h / U"), ("viscous", "viscous limit 0.125 h^2 / nu")):
        if cfg.time.dt > limits[name]:
            msg = (f"time.dt = {cfg.time.dt:g} s exceeds the {what} = {limits[name]:.3g} s"
                   + (f" (U = {limits['velocity_scale']:.3g} m/s)" if name == "cfl" else ""))
            if cfg.time.limits == "error":
                raise CaseError(f"{msg}; lower dt, or set time.limits = 'warn' to proceed")
            log.warning(msg)


def check_wall_condition(cfg, log):
    """2x2 Gauss points under the paper's (25) oscillate odd-even at concave corners (the wall
    part of (18) then overshoots the lattice there by 2.3 %); the projection form settles."""
    if cfg.igcb.neumann != "paper":
        return
    for where, parts in (("wall", cfg.wall), ("body", cfg.body)):
        for k, part in enumerate(parts):
            if part.integration_points > 1:
                log.warning(
                    f"{where}.{k} ('{part.name}'): {part.integration_points} integration points with "
                    "igcb.neumann = 'paper' can oscillate odd-even at corners and blow up; "
                    "igcb.neumann = 'auto' (the default) or 'projection' does not"
                )
                return


def check_regions_in_tanks(cfg):
    """Every fluid region lies inside every tank wall (its inside, up to its top if open)."""
    for w in cfg.wall:
        if w.mesh.type != "tank":
            continue
        lo = np.array(w.mesh.lower)
        hi = lo + np.array(w.mesh.size)
        if not w.mesh.closed_top:
            hi[1] = math.inf
        for k, r in enumerate(cfg.fluid.region):
            if r.shape == "rectangle":
                a, b = np.array(r.lower), np.array(r.lower) + np.array(r.size)
            else:
                a, b = np.array(r.center) - r.radius, np.array(r.center) + r.radius
            tol = 1e-9 * max(1.0, float(np.abs(hi[np.isfinite(hi)]).max()))
            if np.any(a < lo - tol) or np.any(b > hi + tol):
                raise CaseError(
                    f"fluid.region[{k}]: ({a[0]:g}, {a[1]:g})-({b[0]:g}, {b[1]:g}) reaches outside the tank "
                    f"'{w.name}' (inside ({lo[0]:g}, {lo[1]:g})-({hi[0]:g}, {hi[1]:g}))"
                )


def check_contact_gaps(model, dt, log):
    """A held body that starts within the contact gap of a part is pushed by that contact the
    moment the pair's first body is released, as if it had been dropped into it: a warning."""
    if not model.contacts:
        return
    gap = model.contacts.settings.gap
    for body, other, overlap in starting_contacts(model.boundary.parts, model.dynamic_bodies, model.contacts.settings, dt):
        log.warning(f"body '{body}' starts {max(gap - overlap, 0.0):.3g} m from '{other}', within contact.gap = {gap:.3g} m, "
                    "and one of them is held: the contact pushes them apart from the release on; "
                    "start them farther apart, or lower contact.gap")
