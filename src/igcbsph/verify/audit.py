"""The momentum audit: over one step the fluid's and the dynamic bodies' momentum changes by dt
times gravity less the force of every part that is not a dynamic body (fixed and moving walls,
prescribed bodies), contacts included."""

import numpy as np


def momentum(model):
    """Linear momentum of the fluid and the bodies the fluid moves."""
    P = model.particles
    total = (P.m[:, None] * P.u).sum(axis=0)
    for b in model.dynamic_bodies:
        total = total + b.mass * b.v
    return total


def audited_step(cfg, model, advance=None):
    """Advance one step of dt (by advance(), default model.advance(dt)); return (change, expected,
    scale) of the fluid + dynamic-body momentum.

    expected = dt (weight of the fluid and of the dynamic bodies - the fluid's and the contacts'
    force on every part that is not a dynamic body (fixed and sliding walls, prescribed bodies) +
    the fluid's internal force). A dynamic body's degree of freedom held now (before its release, or not free in the
    case) is a support: its weight and the fluid's force on it leave that component out of the
    body's momentum, so that component of the force counts as a wall's (and of its weight not at
    all). scale: the sum of the magnitudes the balance is made of, dt (|weight| + |each part's
    force| + |internal force|) + sum m |du| over the particles and dynamic bodies (the pair forces
    cancel to the round-off of this last sum, the only scale of a periodic case without walls)."""
    P = model.particles
    dt = cfg.time.dt
    g = np.array(cfg.physics.gravity, dtype=float)
    n, u0 = P.n, P.u.copy()
    v0 = [b.v.copy() for b in model.dynamic_bodies]
    before = momentum(model)
    if advance is None:
        model.advance(dt)
    else:
        advance()
    if P.n != n:
        raise RuntimeError(f"the step changed the particle count from {n} to {P.n}")
    fluid_weight = P.m.sum() * g
    force = fluid_weight + model.internal_force
    magnitudes = np.abs(fluid_weight).sum() + np.abs(model.internal_force).sum()
    dynamic = {b.part for b in model.dynamic_bodies}
    loads = model.with_contact(model.forces)  # the fluid's and the contacts' force on each part
    for part, f in enumerate(loads):
        magnitudes += np.abs(f[:2]).sum()
        if part not in dynamic:
            force = force - np.array(f[:2])
    for b in model.dynamic_bodies:
        free = b.active[:2]
        force = force + np.where(free, b.mass * g, -np.array(loads[b.part][:2]))
        magnitudes += np.abs(b.mass * g).sum()
    kicks = (P.m * np.linalg.norm(P.u - u0, axis=1)).sum()
    kicks += sum(b.mass * np.linalg.norm(b.v - v) for b, v in zip(model.dynamic_bodies, v0))
    return momentum(model) - before, dt * force, dt * magnitudes + kicks
