"""Cell-linked-list neighbour search, O(N), with periodic images and a per-pair kernel cache."""

from dataclasses import dataclass

import numba
import numpy as np

from ..errors import RunFailure
from .kernels import w_dwdr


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
def _scan(i, xi, yi, q0, q1, k, kend, order, xs, r2max, wrap, exclude_self, fill, jj, xij):
    """Sources order[q0:q1] within r_e of query i at (xi, yi): counted, or (j, x_ij) written from
    slot k on, below kend. wrap = (lx, ly): the periodic lengths, 0 along an open axis.

    Without branches on the distance test, which fails for about half the candidates in no order
    a branch predictor could learn: every candidate is written to slot k, and k moves on past
    the ones kept.
    """
    lx, ly = wrap
    for q in range(q0, q1):
        j = order[q]
        dx = xi - xs[j, 0]
        dy = yi - xs[j, 1]
        if lx > 0.0:
            dx -= lx * np.round(dx / lx)
        if ly > 0.0:
            dy -= ly * np.round(dy / ly)
        keep = (dx * dx + dy * dy < r2max) & ((not exclude_self) | (j != i))
        if fill and k < kend:
            jj[k] = j
            xij[k, 0] = dx
            xij[k, 1] = dy
        k += keep
    return k


@numba.njit(cache=True, parallel=True)
def _kernel_values(h, kind, xij, ww, ff):
    """W and W'/r of every pair: a pass of its own, which compiles to code without branches
    (inside the search's loop it would not)."""
    for p in numba.prange(xij.shape[0]):
        r = np.sqrt(xij[p, 0] * xij[p, 0] + xij[p, 1] * xij[p, 1])
        wk, dk = w_dwdr(r, h, kind)
        ww[p] = wk
        ff[p] = dk / r if r > 0.0 else 0.0


@numba.njit(cache=True, parallel=True)
def _search(xq, xs, r_e, length, periodic, exclude_self, grid, fill, start, jj, xij):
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
    # scalars, not array reads the pair writes could alias in the inner loop
    wrap = (length[0] if periodic[0] else 0.0, length[1] if periodic[1] else 0.0)
    for i in numba.prange(nq):
        xi, yi = xq[i, 0], xq[i, 1]
        cx = _cell(xi, 0, origin, size, ncell, periodic)
        cy = _cell(yi, 1, origin, size, ncell, periodic)
        k = start[i] if fill else 0
        kend = start[i + 1] if fill else 0
        for oy in range(lo[1], hi[1] + 1):
            ny = cy + oy
            if periodic[1]:
                ny = ny % ncell[1]
            elif ny < 0 or ny >= ncell[1]:
                continue
            row = ncell[0] * ny
            if periodic[0]:
                for ox in range(lo[0], hi[0] + 1):
                    c = row + (cx + ox) % ncell[0]
                    k = _scan(i, xi, yi, cell_start[c], cell_start[c + 1], k, kend, order, xs, r2max, wrap,
                              exclude_self, fill, jj, xij)
            else:
                # the row's cells cx-1..cx+1 are consecutive, and so are their sources
                q0 = cell_start[row + max(cx - 1, 0)]
                q1 = cell_start[row + min(cx + 2, ncell[0])]
                k = _scan(i, xi, yi, q0, q1, k, kend, order, xs, r2max, wrap, exclude_self, fill, jj, xij)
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


@numba.njit(cache=True)
def _first_astray(x, lower, far):
    """The first point not finite or farther than far from lower along an axis; -1 if none."""
    for p in range(x.shape[0]):
        for a in range(2):
            if not abs(x[p, a] - lower[a]) <= far:  # NaN fails the test too
                return p
    return -1


FAR = 1e9  # in r_e: a point this far from the domain is a diverged run, not a position


def find_pairs(x_query, x_source, r_e, h, kind, box: Box, exclude_self=False, buffers: PairBuffers | None = None) -> Pairs:
    """All (i, j) with |x_i - x_j| < r_e, i a query point and j a source point; written into
    buffers when given (the pairs of their last search are then overwritten)."""
    xq = np.ascontiguousarray(x_query, dtype=np.float64)
    xs = np.ascontiguousarray(x_source, dtype=np.float64)
    for name, x in (("query", xq), ("source", xs)):
        k = _first_astray(x, box.lower, FAR * r_e)
        if k >= 0 and not np.isfinite(x[k]).all():
            raise RunFailure(f"non-finite position of {name} point {k} in the neighbour search")
        # finite but absurd (a run diverging within a step): the cell count would overflow
        if k >= 0:
            raise RunFailure(f"{name} point {k} at ({x[k, 0]:.3g}, {x[k, 1]:.3g}) m is over {FAR:.0e} r_e from the domain "
                             "in the neighbour search: the run has diverged")
    origin, size, ncell = _grid(xs, xq, float(r_e), box.lower, box.length, box.periodic)
    grid = (origin, size, ncell, *_bin(xs, origin, size, ncell, box.periodic))
    args = (xq, xs, float(r_e), box.length, box.periodic, exclude_self, grid)
    start = np.zeros(len(xq) + 1, dtype=np.int64)
    counts = _search(*args, False, start, np.empty(0, dtype=np.int64), np.empty((0, 2)))
    np.cumsum(counts, out=start[1:])
    n = int(start[-1])
    if buffers is None:
        j, x_ij, ww, f = np.empty(n, dtype=np.int64), np.empty((n, 2)), np.empty(n), np.empty(n)
    else:
        j, x_ij, ww, f = buffers.take(n)
    _search(*args, True, start, j, x_ij)
    _kernel_values(float(h), int(kind), x_ij, ww, f)
    return Pairs(start, j, x_ij, ww, f)
