"""The force and moment of the fluid on each wall and body, (36)-(37), from the reactions at
its integration points (42)-(43)."""

import numpy as np


def moment(r, f):
    """sum_k r_k x f_k (the z component) of forces f at arms r."""
    return float(np.sum(r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]))


def part_forces(B, reaction, viscous, body_parts, normal_torque):
    """(36)-(37) (fx, fy, M) for each part, M about its reference point.

    With normal_torque (coupling.torque = 'normal') the moment on a body (a part in body_parts)
    of the reactions less their viscous part is that of their components along the normal of
    the face holding each point's surface point s_k, at the face's midpoint: the moment of the
    pressure over the mesh's surface by the midpoint rule, none on a polygon inscribed in a
    circle. (The pair forces along x_ik carry tangential parts that cancel only on an ordered
    support: the particles' disorder turns a round body.) viscous None: no viscous part.
    """
    out = []
    for n, p in enumerate(B.parts):
        k = p.ips
        f = reaction[k]
        ref = p.ref0 + p.state.c
        if normal_torque and n in body_parts:
            fv = viscous[k] if viscous is not None else np.zeros_like(f)
            fn = np.sum((f - fv) * B.face_n[k], axis=1)[:, None] * B.face_n[k]
            torque = moment(B.x[k] - ref, fv) + moment(B.face_mid[k] - ref, fn)
        else:
            torque = moment(B.x[k] - ref, f)
        out.append((f[:, 0].sum(), f[:, 1].sum(), torque))
    return out


def untaken_torque(B, reaction, forces, bodies):
    """The moment of every reaction at its point (37) on the bodies, less what they take under
    the normal rule: internal to the fluid and its walls, reported in run.json."""
    total = 0.0
    for body in bodies:
        p = B.parts[body.part]
        r = B.x[p.ips] - (p.ref0 + p.state.c)
        total += moment(r, reaction[p.ips]) - forces[body.part][2]
    return total
