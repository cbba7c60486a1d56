"""Probes: pressure and velocity sampled at points by SPH interpolation, and free-surface gauges.

At a point x the sampled value is the Shepard-normalised sum
    f(x) = sum_j V_j f_j W(x - x_j) / sum_j V_j W(x - x_j),   V_j = m_j / rho_j,
which stays first-order accurate where the kernel is cut by a wall or the free surface. A gauge
finds the free surface on its line as the first point, going from its start, where the kernel sum
of the particles' rest volumes K(x) = sum_j (m_j / rho0) W(x - x_j), 1 inside the fluid, falls
to 0.5 (the level half a spacing above the top particles of a lattice). A point with no
particle within r_e reads p = 0 and u = 0 (empty space at the free-surface pressure); a gauge
dry at its start reads its start, one wet to its end reads its end.
"""

import numpy as np

from ..fluid.neighbours import find_pairs
from ..walls.ghosts import SHEPARD, interpolation
from ..walls.operators import volume_sum

LEVEL = 0.5  # K at the free surface


class Probes:
    """The case's [[probe]] tables and their sample points (gauges: every l0 / 4 along the line)."""

    def __init__(self, specs, l0):
        self.specs = list(specs)
        self.lines = []
        for spec in self.specs:
            if spec.type == "gauge":
                a, b = np.array(spec.start, dtype=np.float64), np.array(spec.end, dtype=np.float64)
                n = max(int(np.ceil(np.linalg.norm(b - a) / (0.25 * l0))), 1) + 1
                self.lines.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
            else:
                self.lines.append(np.array([spec.position], dtype=np.float64))

    @property
    def names(self):
        return [s.name for s in self.specs]

    def sample(self, P, c):
        """Rows (name, x, y, p, ux, uy), one per probe, for the particles P as they are now
        (c: the model's constants, for the kernel and the domain)."""
        pts = np.concatenate(self.lines)
        q = find_pairs(pts, P.x, c.r_e, c.h, c.kernel, c.box)
        vol = P.m / P.rho
        # the gauges' K with the particles' rest volumes m / rho0: a surface particle's
        # summation density is low (its kernel is cut), so m / rho would swell it and move the
        # crossing K = 0.5 out by a fraction of l0
        kernel_sum = volume_sum(q.start, q.j, q.w, P.m / c.rho0)
        # the ghosts' Shepard rows (23): a point without particles in reach reads 0
        G, _ = interpolation(q, P.n, vol, volume_sum(q.start, q.j, q.w, vol), SHEPARD, 0.0)
        total = G @ np.column_stack([P.p, P.u])
        rows, first = [], 0
        for spec, line in zip(self.specs, self.lines):
            k = slice(first, first + len(line))
            first += len(line)
            if spec.type == "point":
                rows.append((spec.name, *line[0], *total[k][0]))
                continue
            x, f = surface_on_line(line, kernel_sum[k], total[k])
            rows.append((spec.name, *x, *f))
        return rows


def surface_on_line(points, kernel_sum, values):
    """The first crossing of K = LEVEL along points, by linear interpolation, and values there."""
    below = np.nonzero(kernel_sum < LEVEL)[0]
    if len(below) == 0:
        return points[-1], values[-1]
    k = int(below[0])
    if k == 0:
        return points[0], values[0]
    s = (kernel_sum[k - 1] - LEVEL) / (kernel_sum[k - 1] - kernel_sum[k])
    return points[k - 1] + s * (points[k] - points[k - 1]), values[k - 1] + s * (values[k] - values[k - 1])
