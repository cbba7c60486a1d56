"""Walls that fluid cannot cross: a particle whose move would end inside a wall or body, or
closer to its surface than a set distance, is put back at that distance with its velocity
toward the wall (relative to the wall) removed. The impulse goes to the nearest integration
point as a reaction, so fluid plus walls and bodies still conserve momentum exactly.

The paper has no such guard: the pressure term alone keeps the fluid out, which fails under a
fast surge along a wall (the dam break) and at a body's water entry.
"""

import numpy as np

from .motion import point_kinematics, tangential
from .surface import closest_points, closest_points_brute, inside


def keep_out(B, x, u, m, wpairs, r_e, gap, dt, reaction):
    """Correct, in place, the particles at x (velocities u, masses m) that a step took into a
    part of the boundary B or within `gap` of its surface; the impulses go into reaction.
    wpairs: the particle-to-integration-point pairs. Returns how many were corrected."""
    wq = wpairs
    near = np.nonzero(np.diff(wq.start) > 0)[0]  # particles with an integration point in reach
    if len(near) == 0:
        return 0
    moved = 0
    for part in B.parts:
        seg = B.part_segments(part)
        xn = x[near]
        # the points farther than r_e from the part's surface are left out of the search: unless
        # they are inside it, they are not within a gap below r_e
        s, n, dist = closest_points(xn, seg, search_radius=r_e, beyond=gap >= r_e)  # n = (x - s) / dist
        into = inside(xn, seg)
        bad = into | (dist < gap)
        if not bad.any():
            continue
        deep = bad & np.isinf(dist)  # inside, farther than r_e from the surface
        if deep.any():
            s[deep], n[deep], dist[deep] = closest_points_brute(xn[deep], seg)
        idx = near[bad]
        # outward normal, from the surface into the fluid: x - s points inward for points inside
        n_out = np.where(into[bad, None], -n[bad], n[bad])
        v_wall, _ = point_kinematics(s[bad], part.ref0, part.state)
        v_wall = v_wall + tangential(part.surface_velocity, n_out)  # as in Boundary.place
        rel = u[idx] - v_wall
        un = np.sum(rel * n_out, axis=1)
        du = -np.minimum(un, 0.0)[:, None] * n_out  # remove the approach, keep the rest
        x[idx] = s[bad] + gap * n_out
        u[idx] += du
        # the impulse m du goes to the nearest integration point as the opposite reaction
        r = wq.r
        for i, d in zip(idx, du):
            a, b = wq.start[i], wq.start[i + 1]
            k = wq.j[a + int(np.argmin(r[a:b]))]
            reaction[k] -= m[i] * d / dt
        moved += len(idx)
    return moved
