"""Cell-linked-list neighbour search, O(N), with periodic images and a per-pair kernel cache, and
Verlet lists that keep a search's candidates over the steps in which no point moves far."""

from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp

from ..errors import RunFailure
from .indexing import U
from .kernels import norm, shape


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

    def matrix(self, values, n_sources):
        """The (queries x sources) CSR matrix of values on the pairs. It holds its own copy of j:
        scipy keeps int32 indices as given, and the pair buffer is overwritten by the next search
        and would be reordered by scipy's in-place sorts."""
        return sp.csr_matrix((values, self.j.copy(), self.start), shape=(len(self.start) - 1, n_sources))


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
    slot k on, below kend (j alone where xij is empty). wrap = (lx, ly): the periodic lengths, 0
    along an open axis.

    Without branches on the distance test, which fails for about half the candidates in no order
    a branch predictor could learn: every candidate is written to slot k, and k moves on past
    the ones kept.
    """
    lx, ly = wrap
    for q in range(U(q0), U(q1)):
        j = order[q]
        dx = xi - xs[U(j), 0]
        dy = yi - xs[U(j), 1]
        if lx > 0.0:
            dx -= lx * np.round(dx / lx)
        if ly > 0.0:
            dy -= ly * np.round(dy / ly)
        keep = (dx * dx + dy * dy < r2max) & ((not exclude_self) | (j != i))
        if fill and k < kend:
            jj[k] = j
            if xij.shape[0] > 0:  # the same for the whole sweep: empty when only j is wanted
                xij[k, 0] = dx
                xij[k, 1] = dy
        k += keep
    return k


@numba.njit(cache=True, parallel=True)
def _kernel_values(h, kind, xij, ww, ff):
    """W and W'/r of every pair: a pass of its own, which compiles to code without branches
    (inside the search's loop it would not). W'/r = norm / h^2 s'(q) / q: one division a pair,
    q = r / h taken as r times 1 / h."""
    inv_h = 1.0 / h
    k = norm(h, kind)
    kf = k * inv_h * inv_h
    for p in numba.prange(xij.shape[0]):
        q = np.sqrt(xij[p, 0] * xij[p, 0] + xij[p, 1] * xij[p, 1]) * inv_h
        s, d = shape(q, kind)
        ww[p] = k * s
        ff[p] = kf * d / q if q > 0.0 else 0.0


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
            self.j, self.x_ij, self.w, self.f = np.empty(c, dtype=np.int32), np.empty((c, 2)), np.empty(c), np.empty(c)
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


def _check_positions(xq, xs, r_e, box):
    for name, x in (("query", xq), ("source", xs)):
        k = _first_astray(x, box.lower, FAR * r_e)
        if k >= 0 and not np.isfinite(x[k]).all():
            raise RunFailure(f"non-finite position of {name} point {k} in the neighbour search")
        # finite but absurd (a run diverging within a step): the cell count would overflow
        if k >= 0:
            raise RunFailure(f"{name} point {k} at ({x[k, 0]:.3g}, {x[k, 1]:.3g}) m is over {FAR:.0e} r_e from the domain "
                             "in the neighbour search: the run has diverged")


def _sweeps(xq, xs, r_e, box, exclude_self, take):
    """Bin the sources, count each query's neighbours, then write them into take(n) -> (j, x_ij)."""
    origin, size, ncell = _grid(xs, xq, float(r_e), box.lower, box.length, box.periodic)
    grid = (origin, size, ncell, *_bin(xs, origin, size, ncell, box.periodic))
    args = (xq, xs, float(r_e), box.length, box.periodic, exclude_self, grid)
    start = np.zeros(len(xq) + 1, dtype=np.int64)
    counts = _search(*args, False, start, np.empty(0, dtype=np.int32), np.empty((0, 2)))
    np.cumsum(counts, out=start[1:])
    j, x_ij = take(int(start[-1]))
    _search(*args, True, start, j, x_ij)
    return start, j, x_ij


def find_pairs(x_query, x_source, r_e, h, kind, box: Box, exclude_self=False, buffers: PairBuffers | None = None) -> Pairs:
    """All (i, j) with |x_i - x_j| < r_e, i a query point and j a source point; written into
    buffers when given (the pairs of their last search are then overwritten)."""
    xq = np.ascontiguousarray(x_query, dtype=np.float64)
    xs = np.ascontiguousarray(x_source, dtype=np.float64)
    _check_positions(xq, xs, r_e, box)
    take = _taker(buffers)
    start, j, x_ij = _sweeps(xq, xs, r_e, box, exclude_self, take)
    _kernel_values(float(h), int(kind), x_ij, take.w, take.f)
    return Pairs(start, j, x_ij, take.w, take.f)


class _taker:
    """take(n) -> (j, x_ij) of n pairs, from buffers or fresh, with w and f kept beside them."""

    def __init__(self, buffers: PairBuffers | None):
        self.buffers = buffers

    def __call__(self, n):
        if self.buffers is None:
            self.j, self.x_ij, self.w, self.f = np.empty(n, dtype=np.int32), np.empty((n, 2)), np.empty(n), np.empty(n)
        else:
            self.j, self.x_ij, self.w, self.f = self.buffers.take(n)
        return self.j, self.x_ij


@numba.njit(cache=True)
def _largest_move(x, x0, length, periodic):
    """max_p |x_p - x0_p|, the nearest periodic image of each move."""
    d2 = 0.0
    for p in range(x.shape[0]):
        s = 0.0
        for a in range(2):
            d = x[p, a] - x0[p, a]
            if periodic[a]:
                d -= length[a] * np.round(d / length[a])
            s += d * d
        d2 = max(d2, s)
        if not s == s:  # NaN: no move is known
            return np.inf
    return np.sqrt(d2)


@numba.njit(cache=True, parallel=True)
def _kept(xq, xs, cstart, cj, r2max, wrap, fill, start, jj, xij):
    """The candidates cj[cstart[i]:cstart[i+1]] of each query i now within r_e (_scan over them):
    counted (fill=False) or written with x_ij from start[i] on (fill=True), in the candidates'
    order."""
    nq = xq.shape[0]
    counts = np.empty(nq, dtype=np.int64)
    for i in numba.prange(nq):
        k = start[i] if fill else 0
        kend = start[i + 1] if fill else 0
        counts[i] = _scan(i, xq[i, 0], xq[i, 1], cstart[i], cstart[i + 1], k, kend, cj, xs, r2max, wrap, False, fill,
                          jj, xij)
    return counts


class NeighbourList:
    """A Verlet list: the pairs of find_pairs, found among candidates within r_e + skin that a full
    search made at reference positions, kept while the largest move of a query point since then
    plus the largest move of a source point stays below the skin (a pair now within r_e was then
    within r_e + skin). The pairs are those of find_pairs, in the order of the candidates' search:
    a function of the reference positions, which state() gives so that a restart finds the same
    candidates and the same sums, bit for bit."""

    SKIN = 0.15  # of r_e

    def __init__(self, r_e, h, kind, box: Box, exclude_self=False, skin=SKIN):
        self.r_e, self.h, self.kind, self.box = float(r_e), float(h), int(kind), box
        self.exclude_self = exclude_self
        self.skin = skin * self.r_e
        self.buffers = PairBuffers()
        self.xq0 = self.xs0 = None
        self.builds = 0  # the full searches made (tests, benchmarks)

    def pairs(self, x_query, x_source) -> Pairs:
        """find_pairs(x_query, x_source, ...), from the candidates, searched again when stale;
        the pairs the last call returned are overwritten."""
        xq = np.ascontiguousarray(x_query, dtype=np.float64)
        xs = np.ascontiguousarray(x_source, dtype=np.float64)
        if self._stale(xq, xs):
            x0 = xq.copy()
            self._build(x0, x0 if xs is xq else xs.copy())
        take = _taker(self.buffers)
        b = self.box
        wrap = (b.length[0] if b.periodic[0] else 0.0, b.length[1] if b.periodic[1] else 0.0)
        args = (xq, xs, self.cstart, self.cj, self.r_e * self.r_e, wrap)
        start = np.zeros(len(xq) + 1, dtype=np.int64)
        np.cumsum(_kept(*args, False, start, np.empty(0, dtype=np.int32), np.empty((0, 2))), out=start[1:])
        j, x_ij = take(int(start[-1]))
        _kept(*args, True, start, j, x_ij)
        _kernel_values(self.h, self.kind, x_ij, take.w, take.f)
        return Pairs(start, j, x_ij, take.w, take.f)

    def _stale(self, xq, xs):
        if self.xq0 is None or self.xq0.shape != xq.shape or self.xs0.shape != xs.shape:
            return True
        b = self.box
        move = _largest_move(xq, self.xq0, b.length, b.periodic)
        move += move if xs is xq else _largest_move(xs, self.xs0, b.length, b.periodic)
        return not move < self.skin  # NaN and inf too: the search then names the point

    def _build(self, xq0, xs0):
        _check_positions(xq0, xs0, self.r_e, self.box)
        self.cstart, self.cj, _ = _sweeps(xq0, xs0, self.r_e + self.skin, self.box, self.exclude_self,
                                          lambda n: (np.empty(n, dtype=np.int32), np.empty((0, 2))))
        self.xq0, self.xs0 = xq0, xs0
        self.builds += 1

    def state(self) -> dict:
        """The reference positions of the candidates (empty before the first search)."""
        return {} if self.xq0 is None else {"xq": self.xq0, "xs": self.xs0}

    def restore(self, state: dict):
        """The candidates of a state(): the same full search at the same reference positions."""
        if state:
            self._build(np.array(state["xq"], dtype=np.float64), np.array(state["xs"], dtype=np.float64))
        else:
            self.xq0 = self.xs0 = None
