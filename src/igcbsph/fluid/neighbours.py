"""Cell-linked-list neighbour search, O(N), with periodic images and a per-pair kernel cache, and
Verlet lists that keep a search's candidates over the steps in which no point moves far.

A pair stores its neighbour j, W and W'/r; its separation x_ij is read from the positions the
search was made at (separation()), with the pair's periodic image where the box has one (a byte):
the same numbers the search computed, without the 16 bytes a pair that storing them took."""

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

    Pair p belongs to query i for start[i] <= p < start[i+1]; w = W(r), f = W'(r)/r so that
    grad_i W_ij = x_ij * f. sep = (xq, xs, image, shifts): the query and source positions of
    the search (copies), and where the box is periodic the image of each pair (uint8, empty
    otherwise), a row of shifts = image_shifts(wrap): the multiple of each periodic length taken
    off; separation(*sep, p, i, j) gives x_ij = x_i - x_j (nearest periodic image) in a numba
    loop, x_ij and r the arrays of it.
    """

    start: np.ndarray
    j: np.ndarray
    w: np.ndarray
    f: np.ndarray
    sep: tuple

    @property
    def x_ij(self):
        """x_i - x_j of every pair (n, 2), as the search computed it."""
        return _separations(self.start, self.j, self.sep, np.empty((len(self.j), 2)))

    @property
    def r(self):
        """|x_ij|, as the search computed it."""
        x_ij = self.x_ij
        return np.sqrt(x_ij[:, 0] * x_ij[:, 0] + x_ij[:, 1] * x_ij[:, 1])

    @property
    def count(self):
        return self.start[1:] - self.start[:-1]

    def matrix(self, values, n_sources):
        """The (queries x sources) CSR matrix of values on the pairs. It holds its own copy of j:
        scipy keeps int32 indices as given, and the pair buffer is overwritten by the next search
        and would be reordered by scipy's in-place sorts."""
        return sp.csr_matrix((values, self.j.copy(), self.start), shape=(len(self.start) - 1, n_sources))


@numba.njit(cache=True, inline="always")
def separation(xq, xs, image, shifts, p, i, j):
    """x_ij = x_i - x_j of pair p (query i, source j) from the positions of its search, the
    periodic image taken off as the search took it; (xq, xs, image, shifts) = the pairs' sep,
    unpacked once outside the loop (inside a parallel loop the tuple costs time)."""
    dx = xq[i, 0] - xs[j, 0]
    dy = xq[i, 1] - xs[j, 1]
    if image.shape[0] > 0:
        c = U(image[p])
        dx -= shifts[c, 0]
        dy -= shifts[c, 1]
    return dx, dy


@numba.njit(cache=True, parallel=True)
def _separations(start, j, sep, out):
    xq, xs, image, shifts = sep
    for i in numba.prange(len(start) - 1):
        for p in range(U(start[i]), U(start[i + 1])):
            out[p, 0], out[p, 1] = separation(xq, xs, image, shifts, p, i, U(j[p]))
    return out


NO_IMAGE = np.empty(0, dtype=np.uint8)
NO_R2 = np.empty(0)


def image_shifts(wrap):
    """The shift each image code c stands for: (lx sx, ly sy) with c = (sx + 1) + 3 (sy + 1),
    sx, sy in {-1, 0, 1}, computed as the search computes them (wrap = (lx, ly), 0 along an open
    axis)."""
    return np.array([[wrap[0] * float(c % 3 - 1), wrap[1] * float(c // 3 - 1)] for c in range(9)])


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


COUNT, NEIGHBOURS, PAIRS = 0, 1, 2  # what a scan stores: nothing, j, or j, |x_ij|^2 and the image


@numba.njit(cache=True, inline="always")
def _scan(i, xi, yi, q0, q1, k, kend, order, xs, r2max, wrap, exclude_self, stores, periodic, jj, rr, image):
    """Sources order[q0:q1] within r_e of query i at (xi, yi): counted (stores COUNT), or written
    from slot k on, below kend: j (NEIGHBOURS), and |x_ij|^2 and, in a periodic box, the image
    (PAIRS). wrap = (lx, ly): the periodic lengths, 0 along an open axis.

    Without branches on the distance test, which fails for about half the candidates in no order
    a branch predictor could learn: every candidate is written to slot k, and k moves on past
    the ones kept. Called with stores and periodic constant, the loop compiles without the
    tests the other cases need.
    """
    lx, ly = wrap
    for q in range(U(q0), U(q1)):
        j = order[q]
        dx = xi - xs[U(j), 0]
        dy = yi - xs[U(j), 1]
        sx = sy = 0.0
        if periodic:
            if lx > 0.0:
                sx = np.round(dx / lx)
                dx -= lx * sx
            if ly > 0.0:
                sy = np.round(dy / ly)
                dy -= ly * sy
        r2 = dx * dx + dy * dy
        keep = (r2 < r2max) & ((not exclude_self) | (j != i))
        if stores != COUNT and k < kend:
            jj[k] = j
            if stores == PAIRS:
                rr[k] = r2
                if periodic:
                    image[k] = np.uint8(sx + 1.0 + 3.0 * (sy + 1.0))
        k += keep
    return k


@numba.njit(cache=True, parallel=True)
def _kernel_values(h, kind, r2, ww, ff):
    """W and W'/r of every pair from its |x_ij|^2 as the search computed it (ww may be r2 itself:
    each pair's is read before its W is written): a pass of its own, which compiles to code
    without branches (inside the search's loop it would not). W'/r = norm / h^2 s'(q) / q: one
    division a pair, q = r / h taken as r times 1 / h."""
    inv_h = 1.0 / h
    k = norm(h, kind)
    kf = k * inv_h * inv_h
    for p in numba.prange(r2.shape[0]):
        q = np.sqrt(r2[p]) * inv_h
        s, d = shape(q, kind)
        ww[p] = k * s
        ff[p] = kf * d / q if q > 0.0 else 0.0


@numba.njit(cache=True, parallel=True)
def _search(xq, xs, r_e, length, periodic, exclude_self, grid, fill, start, jj, rr, image):
    """One sweep over the queries: count neighbours (fill=False) or write them (fill=True: j, and
    |x_ij|^2 and the images where rr is not empty), with the sources binned once for both
    sweeps (grid: origin, size, ncell, cell_start, order)."""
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
    stores = COUNT if not fill else PAIRS if rr.shape[0] > 0 else NEIGHBOURS
    any_periodic = periodic[0] or periodic[1]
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
                              exclude_self, stores, any_periodic, jj, rr, image)
            else:
                # the row's cells cx-1..cx+1 are consecutive, and so are their sources
                q0 = cell_start[row + max(cx - 1, 0)]
                q1 = cell_start[row + min(cx + 2, ncell[0])]
                k = _scan(i, xi, yi, q0, q1, k, kend, order, xs, r2max, wrap, exclude_self, stores, any_periodic, jj,
                          rr, image)
        counts[i] = k
    return counts


class PairBuffers:
    """Arrays a search writes its pairs into (j, W, W'/r and, in a periodic box, the images),
    kept from one search to the next of the same kind: the pair arrays are the largest of a step,
    and fresh ones cost their page faults again every time. A search into these buffers
    overwrites the pairs the last one returned. W holds |x_ij|^2 until the kernel pass."""

    HEADROOM = 1.25  # capacity over the pairs found, when the buffers must grow

    def __init__(self, periodic, headroom=HEADROOM):
        self.periodic, self.headroom = periodic, headroom
        self.capacity = -1

    def take(self, n):
        """j, w, f and image of n pairs (image empty outside a periodic box), also kept as current."""
        if n > self.capacity:
            self.capacity = c = int(self.headroom * n) + 1
            self.j, self.w, self.f = np.empty(c, dtype=np.int32), np.empty(c), np.empty(c)
            self.image = np.empty(c, dtype=np.uint8) if self.periodic else NO_IMAGE
        self.current = self.j[:n], self.w[:n], self.f[:n], self.image[:n]
        return self.current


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


def _wrap(box):
    """The periodic lengths (lx, ly), 0 along an open axis."""
    return (float(box.length[0]) if box.periodic[0] else 0.0, float(box.length[1]) if box.periodic[1] else 0.0)


def _sweeps(xq, xs, r_e, box, exclude_self, buffers=None):
    """Bin the sources, count each query's neighbours, then write them: into buffers (j, |x_ij|^2
    and the images), or as j alone (the candidates of a Verlet list) without. (start, j)."""
    origin, size, ncell = _grid(xs, xq, float(r_e), box.lower, box.length, box.periodic)
    grid = (origin, size, ncell, *_bin(xs, origin, size, ncell, box.periodic))
    args = (xq, xs, float(r_e), box.length, box.periodic, exclude_self, grid)
    start = np.zeros(len(xq) + 1, dtype=np.int64)
    counts = _search(*args, False, start, np.empty(0, dtype=np.int32), NO_R2, NO_IMAGE)
    np.cumsum(counts, out=start[1:])
    n = int(start[-1])
    if buffers is None:
        j, r2, image = np.empty(n, dtype=np.int32), NO_R2, NO_IMAGE
    else:
        j, r2, _, image = buffers.take(n)
    _search(*args, True, start, j, r2, image)
    return start, j


def _positions(x_query, x_source):
    """Copies of the query and source positions (one for both when they are the same array): the
    pairs read their separations from them while the points move on."""
    xq = np.array(x_query, dtype=np.float64, order="C")
    return xq, (xq if x_source is x_query else np.array(x_source, dtype=np.float64, order="C"))


def _finish(h, kind, start, buffers, xq, xs, wrap):
    """The Pairs of the search just written into buffers: W and W'/r from its |x_ij|^2 (in w)."""
    j, w, f, image = buffers.current
    _kernel_values(float(h), int(kind), w, w, f)
    return Pairs(start, j, w, f, (xq, xs, image, image_shifts(wrap)))


def find_pairs(x_query, x_source, r_e, h, kind, box: Box, exclude_self=False) -> Pairs:
    """All (i, j) with |x_i - x_j| < r_e, i a query point and j a source point."""
    xq, xs = _positions(x_query, x_source)
    _check_positions(xq, xs, r_e, box)
    buffers = PairBuffers(bool(box.periodic.any()), headroom=1.0)
    start, _ = _sweeps(xq, xs, r_e, box, exclude_self, buffers)
    return _finish(h, kind, start, buffers, xq, xs, _wrap(box))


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
def _kept(xq, xs, cstart, cj, r2max, wrap, fill, start, jj, rr, image):
    """The candidates cj[cstart[i]:cstart[i+1]] of each query i now within r_e (_scan over them):
    counted (fill=False) or written with |x_ij|^2 and their images from start[i] on (fill=True),
    in the candidates' order. One loop for each case, each scan with its constants."""
    nq = xq.shape[0]
    counts = np.empty(nq, dtype=np.int64)
    periodic = wrap[0] > 0.0 or wrap[1] > 0.0
    if not fill and not periodic:
        for i in numba.prange(nq):
            counts[i] = _scan(i, xq[i, 0], xq[i, 1], cstart[i], cstart[i + 1], 0, 0, cj, xs, r2max, wrap, False,
                              COUNT, False, jj, rr, image)
    elif not fill:
        for i in numba.prange(nq):
            counts[i] = _scan(i, xq[i, 0], xq[i, 1], cstart[i], cstart[i + 1], 0, 0, cj, xs, r2max, wrap, False,
                              COUNT, True, jj, rr, image)
    elif not periodic:
        for i in numba.prange(nq):
            counts[i] = _scan(i, xq[i, 0], xq[i, 1], cstart[i], cstart[i + 1], start[i], start[i + 1], cj, xs, r2max,
                              wrap, False, PAIRS, False, jj, rr, image)
    else:
        for i in numba.prange(nq):
            counts[i] = _scan(i, xq[i, 0], xq[i, 1], cstart[i], cstart[i + 1], start[i], start[i + 1], cj, xs, r2max,
                              wrap, False, PAIRS, True, jj, rr, image)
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
        self.buffers = PairBuffers(bool(box.periodic.any()))
        self.xq0 = self.xs0 = None
        self.builds = 0  # the full searches made (tests, benchmarks)

    def pairs(self, x_query, x_source) -> Pairs:
        """find_pairs(x_query, x_source, ...), from the candidates, searched again when stale;
        the pairs the last call returned are overwritten."""
        xq, xs = _positions(x_query, x_source)
        if self._stale(xq, xs):
            self._build(xq, xs)  # copies of their own, which the pairs only read
        wrap = _wrap(self.box)
        args = (xq, xs, self.cstart, self.cj, self.r_e * self.r_e, wrap)
        start = np.zeros(len(xq) + 1, dtype=np.int64)
        np.cumsum(_kept(*args, False, start, np.empty(0, dtype=np.int32), NO_R2, NO_IMAGE), out=start[1:])
        j, r2, _, image = self.buffers.take(int(start[-1]))
        _kept(*args, True, start, j, r2, image)
        return _finish(self.h, self.kind, start, self.buffers, xq, xs, wrap)

    def _stale(self, xq, xs):
        if self.xq0 is None or self.xq0.shape != xq.shape or self.xs0.shape != xs.shape:
            return True
        b = self.box
        move = _largest_move(xq, self.xq0, b.length, b.periodic)
        move += move if xs is xq else _largest_move(xs, self.xs0, b.length, b.periodic)
        return not move < self.skin  # NaN and inf too: the search then names the point

    def _build(self, xq0, xs0):
        _check_positions(xq0, xs0, self.r_e, self.box)
        self.cstart, self.cj = _sweeps(xq0, xs0, self.r_e + self.skin, self.box, self.exclude_self)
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
