"""Cell-linked-list neighbour search, O(N), with periodic images and a per-pair kernel cache."""

from dataclasses import dataclass

import numba
import numpy as np

from ..errors import RunFailure
from .kernels import dwdr, w


@dataclass(frozen=True)
class Box:
    """Periodicity of the domain: axis a is periodic over [lower[a], lower[a] + length[a])."""

    lower: np.ndarray  # (2,)
    length: np.ndarray  # (2,)
    periodic: np.ndarray  # (2,) bool

    @staticmethod
    def open():
        return Box(np.zeros(2), np.ones(2), np.zeros(2, dtype=np.bool_))

    def wrap(self, x):
        """Points x (n, 2) put back into the box along its periodic axes, in place."""
        for a in range(2):
            if self.periodic[a]:
                x[:, a] = self.lower[a] + np.mod(x[:, a] - self.lower[a], self.length[a])


@dataclass
class Pairs:
    """Neighbours of query points i among source points j, in CSR order, with the kernel cached.

    Pair p belongs to query i for start[i] <= p < start[i+1]; x_ij = x_i - x_j (nearest periodic
    image), w = W(r), f = W'(r)/r so that grad_i W_ij = x_ij * f, and r = |x_ij| on demand.
    """

    start: np.ndarray
    j: np.ndarray
    x_ij: np.ndarray
    w: np.ndarray
    f: np.ndarray

    @property
    def r(self):
        """|x_ij|, as the search computed it."""
        return np.sqrt(self.x_ij[:, 0] * self.x_ij[:, 0] + self.x_ij[:, 1] * self.x_ij[:, 1])

    @property
    def count(self):
        return self.start[1:] - self.start[:-1]


@numba.njit(cache=True)
def _grid(xs, xq, r_e, lower, length, periodic):
    """Cell geometry over sources and queries: origin, cell size and cell count per axis."""
    origin = np.empty(2)
    size = np.empty(2)
    ncell = np.empty(2, dtype=np.int64)
    for a in range(2):
        if periodic[a]:
            n = int(np.floor(length[a] / r_e))
            origin[a] = lower[a]
            ncell[a] = max(n, 1)
            size[a] = length[a] / ncell[a]
        else:
            lo = np.inf
            hi = -np.inf
            for p in range(xs.shape[0]):
                lo = min(lo, xs[p, a])
                hi = max(hi, xs[p, a])
            for p in range(xq.shape[0]):
                lo = min(lo, xq[p, a])
                hi = max(hi, xq[p, a])
            if xs.shape[0] + xq.shape[0] == 0:
                lo, hi = 0.0, 0.0
            origin[a] = lo
            size[a] = r_e
            ncell[a] = int(np.floor((hi - lo) / r_e)) + 1
    # a few points far away (a splash, a diverging run) must not make the grid huge: larger
    # cells keep the search exact, only slower
    budget = 4 * (xs.shape[0] + xq.shape[0]) + 1024
    while ncell[0] * ncell[1] > budget:
        for a in range(2):
            if not periodic[a] and ncell[a] > 1:
                size[a] *= 2.0
                ncell[a] = (ncell[a] + 1) // 2 + 1
        if (periodic[0] or ncell[0] <= 1) and (periodic[1] or ncell[1] <= 1):
            break
    return origin, size, ncell


@numba.njit(cache=True, inline="always")
def _cell(x, a, origin, size, ncell, periodic):
    c = int(np.floor((x - origin[a]) / size[a]))
    if periodic[a]:
        c = c % ncell[a]
    else:
        c = min(max(c, 0), ncell[a] - 1)
    return c


@numba.njit(cache=True)
def _bin(xs, origin, size, ncell, periodic):
    """Counting sort of the sources into cells: cell_start (ncells+1) and the sorted order."""
    n = xs.shape[0]
    cid = np.empty(n, dtype=np.int64)
    counts = np.zeros(ncell[0] * ncell[1] + 1, dtype=np.int64)
    for p in range(n):
        cx = _cell(xs[p, 0], 0, origin, size, ncell, periodic)
        cy = _cell(xs[p, 1], 1, origin, size, ncell, periodic)
        cid[p] = cx + ncell[0] * cy
        counts[cid[p] + 1] += 1
    cell_start = np.cumsum(counts)
    fill = cell_start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for p in range(n):
        order[fill[cid[p]]] = p
        fill[cid[p]] += 1
    return cell_start, order


@numba.njit(cache=True, inline="always")
def _offset(d, a, length, periodic):
    if periodic[a]:
        d -= length[a] * np.round(d / length[a])
    return d


@numba.njit(cache=True, parallel=True)
def _search(xq, xs, r_e, h, kind, length, periodic, exclude_self, grid, fill, start, jj, xij, ww, ff):
    """One sweep over the queries: count neighbours (fill=False) or write them (fill=True), with
    the sources binned once for both sweeps (grid: origin, size, ncell, cell_start, order)."""
    origin, size, ncell, cell_start, order = grid
    nq = xq.shape[0]
    counts = np.zeros(nq, dtype=np.int64)
    r2max = r_e * r_e
    # in a periodic axis with fewer than 3 cells the offsets -1, 0, 1 would visit a cell twice:
    # 2 cells take offsets 0, 1 and 1 cell takes 0 only
    lo = np.empty(2, dtype=np.int64)
    hi = np.empty(2, dtype=np.int64)
    for a in range(2):
        lo[a] = -1 if (not periodic[a] or ncell[a] >= 3) else 0
        hi[a] = 1 if (not periodic[a] or ncell[a] >= 2) else 0
    for i in numba.prange(nq):
        cx = _cell(xq[i, 0], 0, origin, size, ncell, periodic)
        cy = _cell(xq[i, 1], 1, origin, size, ncell, periodic)
        k = start[i] if fill else 0
        for oy in range(lo[1], hi[1] + 1):
            ny = cy + oy
            if periodic[1]:
                ny = ny % ncell[1]
            elif ny < 0 or ny >= ncell[1]:
                continue
            for ox in range(lo[0], hi[0] + 1):
                nx = cx + ox
                if periodic[0]:
                    nx = nx % ncell[0]
                elif nx < 0 or nx >= ncell[0]:
                    continue
                c = nx + ncell[0] * ny
                for q in range(cell_start[c], cell_start[c + 1]):
                    j = order[q]
                    if exclude_self and j == i:
                        continue
                    dx = _offset(xq[i, 0] - xs[j, 0], 0, length, periodic)
                    dy = _offset(xq[i, 1] - xs[j, 1], 1, length, periodic)
                    r2 = dx * dx + dy * dy
                    if r2 >= r2max:
                        continue
                    if fill:
                        r = np.sqrt(r2)
                        jj[k] = j
                        xij[k, 0] = dx
                        xij[k, 1] = dy
                        ww[k] = w(r, h, kind)
                        ff[k] = dwdr(r, h, kind) / r if r > 0.0 else 0.0
                    k += 1
        counts[i] = k
    return counts


class PairBuffers:
    """Arrays a search writes its pairs into, kept from one search to the next of the same kind:
    the pair arrays are the largest of a step, and fresh ones cost their page faults again every
    time. A search into these buffers overwrites the pairs the last one returned."""

    HEADROOM = 1.25  # capacity over the pairs found, when the buffers must grow

    def __init__(self):
        self.capacity = -1

    def take(self, n):
        if n > self.capacity:
            self.capacity = int(self.HEADROOM * n) + 1
            c = self.capacity
            self.j, self.x_ij, self.w, self.f = np.empty(c, dtype=np.int64), np.empty((c, 2)), np.empty(c), np.empty(c)
        return self.j[:n], self.x_ij[:n], self.w[:n], self.f[:n]


FAR = 1e9  # in r_e: a point this far from the domain is a diverged run, not a position


def find_pairs(x_query, x_source, r_e, h, kind, box: Box, exclude_self=False, buffers: PairBuffers | None = None) -> Pairs:
    """All (i, j) with |x_i - x_j| < r_e, i a query point and j a source point; written into
    buffers when given (the pairs of their last search are then overwritten)."""
    xq = np.ascontiguousarray(x_query, dtype=np.float64)
    xs = np.ascontiguousarray(x_source, dtype=np.float64)
    for name, x in (("query", xq), ("source", xs)):
        bad = ~np.isfinite(x).all(axis=1)
        if bad.any():
            raise RunFailure(f"non-finite position of {name} point {int(np.argmax(bad))} in the neighbour search")
        # finite but absurd (a run diverging within a step): the cell count would overflow
        far = np.abs(x - box.lower).max(axis=1, initial=0.0) > FAR * r_e
        if far.any():
            k = int(np.argmax(far))
            raise RunFailure(f"{name} point {k} at ({x[k, 0]:.3g}, {x[k, 1]:.3g}) m is over {FAR:.0e} r_e from the domain "
                             "in the neighbour search: the run has diverged")
    origin, size, ncell = _grid(xs, xq, float(r_e), box.lower, box.length, box.periodic)
    grid = (origin, size, ncell, *_bin(xs, origin, size, ncell, box.periodic))
    args = (xq, xs, float(r_e), float(h), int(kind), box.length, box.periodic, exclude_self, grid)
    empty_i = np.empty(0, dtype=np.int64)
    empty_f = np.empty(0)
    start = np.zeros(len(xq) + 1, dtype=np.int64)
    counts = _search(*args, False, start, empty_i, np.empty((0, 2)), empty_f, empty_f)
    np.cumsum(counts, out=start[1:])
    n = int(start[-1])
    if buffers is None:
        j, x_ij, ww, f = np.empty(n, dtype=np.int64), np.empty((n, 2)), np.empty(n), np.empty(n)
    else:
        j, x_ij, ww, f = buffers.take(n)
    _search(*args, True, start, j, x_ij, ww, f)
    return Pairs(start, j, x_ij, ww, f)
