"""Fluid particles: the state arrays and the square lattice generated from l0."""

from dataclasses import dataclass

import numpy as np

from ..config.expressions import evaluate


@dataclass
class Particles:
    """Struct of arrays, SI units: positions x, velocities u, pressure p, summation density rho."""

    x: np.ndarray  # (N, 2)
    u: np.ndarray  # (N, 2)
    p: np.ndarray  # (N,)
    rho: np.ndarray  # (N,)
    m: np.ndarray  # (N,)
    surface: np.ndarray  # (N,) bool, free-surface particles (p = 0)

    @property
    def n(self):
        return len(self.x)

    def subset(self, keep):
        return Particles(*(getattr(self, f)[keep] for f in ("x", "u", "p", "rho", "m", "surface")))


def lattice(region, l0):
    """Lattice points of spacing l0 filling one [[fluid.region]]: cell centres of a square grid."""
    if region.shape == "rectangle":
        nx = max(int(round(region.size[0] / l0)), 1)
        ny = max(int(round(region.size[1] / l0)), 1)
        gx = region.lower[0] + (np.arange(nx) + 0.5) * l0
        gy = region.lower[1] + (np.arange(ny) + 0.5) * l0
        X, Y = np.meshgrid(gx, gy)
        return np.column_stack([X.ravel(), Y.ravel()])
    # circle: lattice through the centre, every point strictly inside the radius
    n = int(np.ceil(region.radius / l0)) + 1
    g = np.arange(-n, n + 1) * l0
    X, Y = np.meshgrid(g, g)
    keep = X**2 + Y**2 < region.radius**2
    return np.column_stack([X[keep] + region.center[0], Y[keep] + region.center[1]])


def from_regions(regions, l0, rho0):
    """Particles of all regions, with their initial velocity and pressure fields; mass rho0 l0^2."""
    xs, us, ps = [np.zeros((0, 2))], [np.zeros((0, 2))], [np.zeros(0)]  # no region: a dry case
    for k, region in enumerate(regions):
        x = lattice(region, l0)
        where = f"fluid.region[{k}]"
        u = np.column_stack(
            [evaluate(region.velocity[a], x[:, 0], x[:, 1], f"{where}.velocity[{a}]") for a in range(2)]
        )
        xs.append(x)
        us.append(u)
        ps.append(evaluate(region.pressure, x[:, 0], x[:, 1], f"{where}.pressure"))
    x = np.concatenate(xs)
    n = len(x)
    return Particles(
        x=x,
        u=np.concatenate(us),
        p=np.concatenate(ps),
        rho=np.full(n, rho0),
        m=np.full(n, rho0 * l0 * l0),
        surface=np.zeros(n, dtype=np.bool_),
    )
