"""The wall conditions at the integration points: the ghosts' rows (23)-(24), the velocity by the
mirror (27)-(30) and the Neumann pressure (25)-(26) (docs/method.md, sections 3-4)."""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..fluid.neighbours import find_pairs
from . import ghosts
from . import operators as wop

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


@dataclass
class GhostRows:
    """What the integration points read from the fluid this step.

    G: the ghosts' rows (23)-(24), phi_g = G phi; G_p: the same for the pressure, 0 at the points
    in the air (igcb.dry_pressure); G_wall: u* fitted at the wall's surface point
    (igcb.projection_velocity = 'wall'), else None; supported: a ghost with fluid in reach;
    wetted: a fit centre with water in reach (the projection applies there); dry: a fit centre
    in the air by geometry (None where neither the fit nor the dry pressure needs it).
    """

    G: sp.csr_matrix
    supported: np.ndarray
    G_p: sp.csr_matrix = None
    G_wall: sp.csr_matrix = None
    wetted: np.ndarray = None
    dry: np.ndarray = None


def ghost_rows(c, x, vol, B, gpairs, gwpairs, fit_needed, static=None, lists=None) -> GhostRows:
    """The ghosts' interpolation and, where fit_needed or igcb.dry_pressure = 'atmospheric', the
    wall fit about a point WALL_FIT_CENTRE l0 inside each wall point, for fluid at x of volumes
    vol. static: a dict that keeps the fit centres' pairs with the integration points while no
    part moves (None: found afresh). lists: the neighbour lists 'centre' (fit centres to fluid)
    and 'centre_wall' (to integration points) kept across steps (fluid.neighbours); None: each
    search made afresh."""
    gp = gpairs
    kernel_sum = wop.volume_sum(gp.start, gp.j, gp.w, vol) + wop.volume_sum(gwpairs.start, gwpairs.j, gwpairs.w, B.w)
    # MLS rows are guarded against an ill-posed fit, as the wall fit's below
    guarded = c.ghost == ghosts.MLS
    gain = FIT_GAIN if guarded else (np.inf, np.inf)
    spread = (FIT_SPREAD[0] * c.l0, FIT_SPREAD[1] * c.l0) if guarded else (0.0, 0.0)
    n = len(x)
    G, _ = ghosts.interpolation(gp, n, vol, kernel_sum, c.ghost, c.beta, gain=gain, normal=B.n, spread=spread)
    rows = GhostRows(G=G, supported=np.diff(gp.start) > 0)
    if fit_needed or c.dry_pressure == "atmospheric":
        # the fit centre, WALL_FIT_CENTRE l0 off the wall on the fluid's side
        out = B.xg - B.s
        centre = B.s + WALL_FIT_CENTRE * c.l0 * out / np.linalg.norm(out, axis=1)[:, None]
        cq = lists["centre"].pairs(centre, x) if lists else find_pairs(centre, x, c.r_e, c.h, c.kernel, c.box)
        if static is not None and "centre_wall" in static:
            cw = static["centre_wall"]
        elif static is None and lists:
            cw = lists["centre_wall"].pairs(centre, B.x)
        else:
            cw = find_pairs(centre, B.x, c.r_e, c.h, c.kernel, c.box)
            if static is not None:
                static["centre_wall"] = cw
        water = wop.volume_sum(cq.start, cq.j, cq.w, vol)
        centre_sum = water + wop.volume_sum(cw.start, cw.j, cw.w, B.w)
        # a point with only a film or a drop by it is not wetted: the projection there would hold
        # on the wall fluid that leaves it (a cylinder rising out of the water), so it takes (25)
        rows.wetted = water >= WETTED
        # a point whose fit centre's kernel is more than half empty, neither water nor wall, is
        # in the air (above the water line; its pressure row below)
        rows.dry = centre_sum < DRY * c.kernel_volume
        if fit_needed:
            # the projection condition needs u* at the wall, not at the ghost: u*_g . n differs
            # from it by about d/2 d(u.n)/dn, which divided by dt is a spurious wall pressure
            # gradient wherever the normal velocity varies near the wall (a standing wave's). So
            # u* is fitted linearly about the fit centre, the same for all the points of a wall
            # position, and the fit evaluated at the surface point s (Shepard rows: the value at
            # that point)
            rows.G_wall, _ = ghosts.interpolation(cq, n, vol, centre_sum, c.ghost, c.beta, at=B.s - centre, gain=FIT_GAIN)
    return rows


def pressure_rows(c, rows: GhostRows, gpairs, surface, p_lagged):
    """G_p: the ghosts' pressure rows, 0 at the points in the air (igcb.dry_pressure)."""
    air = None
    if c.dry_pressure in ("clipped", "atmospheric"):
        # where the ghost's fit, read with the last step's pressures, falls below the air's by a
        # free surface: a lagged active set of p_g >= 0, which switches a point where its
        # extrapolated pressure crosses zero, so without a jump
        gp = gpairs
        by_surface = wop.volume_sum(gp.start, gp.j, gp.w, surface.astype(np.float64)) > 0.0
        fit_lag = rows.G @ p_lagged
        air = by_surface & (fit_lag < 0.0)
    if c.dry_pressure == "atmospheric":
        # and every point in the air by geometry, unless water is pressed on it (a jet running up
        # a wall): above the water line the fit extrapolates the hydrostatic profile to suctions
        # and positive values alike, which move the contact line along the wall. The geometry
        # alone misses the suction under a film left on a body that rises out of the water, the
        # sign alone the air above the water line
        pressed = fit_lag > PRESSED * c.rho0 * np.linalg.norm(c.g) * c.l0
        air |= rows.dry & ~pressed
    rows.G_p = sp.diags((~air).astype(np.float64)) @ rows.G if air is not None and air.any() else rows.G


def projection_points(B, mode, body_parts):
    """The integration points whose Neumann condition (26) is the projection form, not (25): all
    ('projection'), none ('paper', or no boundary: None), or the walls' ('auto': (25) at the
    parts of the bodies the fluid moves, body_parts; docs/method.md, 4.3)."""
    if B is None or mode == "paper":
        return None
    at = np.ones(B.size, dtype=np.bool_)
    if mode == "auto":
        for part in body_parts:
            at[B.parts[part].ips] = False
    return at if at.any() else None


def mirror(u_g, v, n, no_slip):
    """(27)-(30) the velocity at the integration points from the ghosts' u_g, relative to the
    wall's v: slip M = I - 2 n n (27)-(28), no slip R = -I (29)-(30)."""
    rel = u_g - v
    slip = v + rel - 2.0 * np.sum(rel * n, axis=1)[:, None] * n
    return np.where(no_slip[:, None], v - rel, slip)


def wall_velocity(rows: GhostRows, B, u, condition=True):
    """u at the integration points from the ghosts: the mirror (27)-(30) if condition, else a
    copy of u_g (the wall's own velocity where a ghost has no fluid in reach)."""
    u_g = rows.G @ u
    u_g[~rows.supported] = B.v[~rows.supported]
    if not condition:
        return u_g
    return mirror(u_g, B.v, B.n, B.no_slip)


def neumann_offset(c, B, rows: GhostRows, projection_at, u_star_wall, dt):
    """(26) p_k = p_g + d dp/dn: the part of the integration-point pressure not depending on p.

    'paper': dp/dn = rho (g - a_wall) . n (25). 'projection': dp/dn = rho/dt (u*_k - v^{n+1}) . n,
    the Neumann condition of the projection, with u*_k the predicted velocity at the ghost or,
    with igcb.projection_velocity = 'wall', at the wall's surface point (a linear fit about a
    point WALL_FIT_CENTRE l0 inside, evaluated there). It is (25) when the fluid does not cross
    the wall and pushes back fluid that does (v^{n+1} = v + dt a_wall). projection_at: the points
    under the projection form (None: none); u_star_wall: u* there (None before the first step).
    """
    dn = np.sum((c.g - B.a) * B.n, axis=1)
    if projection_at is not None and u_star_wall is not None:
        projection = np.sum(((u_star_wall - B.v) / dt - B.a) * B.n, axis=1)
        at = projection_at & rows.wetted if c.wall_fit else projection_at
        dn = np.where(at, projection, dn)
    return B.d * c.rho0 * dn
