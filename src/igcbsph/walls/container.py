"""Whether the fluid fills the space its walls, bodies and periodic box leave it.

An incompressible fluid that fills its container has no free surface, whatever its density sum
says where the particles are disordered: then no particle takes the free-surface condition
(beta is not used) and the pressure level is pinned instead (pressure.py, Model.solve_pressure).

The space is sampled on a grid of spacing l0 / 4 over the domain. Grid points inside a wall's or
a body's cells are solid; the free points connected (through the periodic sides too) to a point
holding a particle are the space the fluid can reach. The fluid fills it when every such point
lies within EMPTY of a particle. On the square lattice no point is farther than l0 / sqrt(2)
from a particle, and the first row sits l0 / 2 from a wall; a missing row of fluid leaves
points 1.5 l0 from the nearest particle. Nothing short of a row can be told from a full box.
"""

import itertools

import numpy as np
import scipy.sparse as sp
from scipy import ndimage
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .boundary import covered

EMPTY = 1.0  # in l0: a reachable point farther than this from every particle is empty space
SAMPLING = 0.25  # grid spacing in l0


def fills_container(x, parts, box, l0):
    """True if the particles at x leave no empty space in the free space they can reach."""
    step = SAMPLING * l0
    n = np.maximum(np.ceil(box.length / step).astype(np.int64), 1)
    cell = box.length / n
    gx = box.lower[0] + (np.arange(n[0]) + 0.5) * cell[0]
    gy = box.lower[1] + (np.arange(n[1]) + 0.5) * cell[1]
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    points = np.column_stack([X.ravel(), Y.ravel()])
    free = ~covered(points, parts, l0, margin=0.0).reshape(n[0], n[1])
    labels, count = ndimage.label(free)
    labels = _join_periodic(labels, count, free, box.periodic)
    k = np.floor((x - box.lower) / cell).astype(np.int64)
    k = np.clip(k, 0, n - 1)
    reached = np.unique(labels[k[:, 0], k[:, 1]])
    reachable = np.isin(labels, reached[reached > 0]).ravel()
    if not reachable.any():
        return False
    distance, _ = cKDTree(_with_images(x, box)).query(points[reachable])
    return bool(distance.max() <= EMPTY * l0)


def _with_images(x, box):
    """x and its images one box length away along the periodic axes."""
    shifts = [(-1, 0, 1) if p else (0,) for p in box.periodic]
    return np.concatenate([x + np.array(s) * box.length for s in itertools.product(*shifts)])


def _join_periodic(labels, count, free, periodic):
    """Labels with the components that touch across a periodic side given one label."""
    a, b = [np.arange(count + 1)], [np.arange(count + 1)]
    for axis in (0, 1):
        if periodic[axis]:
            first, last = np.take(labels, 0, axis=axis), np.take(labels, -1, axis=axis)
            both = (first > 0) & (last > 0)
            a.append(first[both])
            b.append(last[both])
    a, b = np.concatenate(a), np.concatenate(b)
    graph = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(count + 1, count + 1))
    _, root = connected_components(graph, directed=False)
    return np.where(free, root[labels] + 1, 0)
