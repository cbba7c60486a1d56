"""The wall surface as boundary segments, and for each integration point its closest surface point, inward normal and ghost point x_g = 2 s - x."""

import numba
import numpy as np

from .meshes import boundary_edges

# Beyond this many bins the grid costs more than it saves: the bin size grows instead.
_MAX_BINS = 4_000_000


def segments(mesh, edges=None):
    """Segments (S,2,2) (start, end) of the given node pairs, default all boundary edges."""
    if edges is None:
        edges = boundary_edges(mesh)
    return np.ascontiguousarray(mesh.points[edges], dtype=np.float64)


def outward_normals(seg):
    """Unit normals (S,2) on the right of each segment (start -> end): outward of a boundary
    edge oriented with its cell on the left (meshes.boundary_edges)."""
    d = seg[:, 1] - seg[:, 0]
    return np.column_stack([d[:, 1], -d[:, 0]]) / np.linalg.norm(d, axis=1)[:, None]


def ghost_points(x, s):
    """Ghost points 2 s - x: mirror across a flat face, point reflection through a corner."""
    return 2.0 * s - x


@numba.njit(cache=True)
def _to_segment(px, py, seg, j):
    """Closest point on segment j to (px, py) and the squared distance."""
    ax, ay = seg[j, 0, 0], seg[j, 0, 1]
    dx, dy = seg[j, 1, 0] - ax, seg[j, 1, 1] - ay
    l2 = dx * dx + dy * dy
    t = 0.0
    if l2 > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / l2
        t = min(1.0, max(0.0, t))
    sx, sy = ax + t * dx, ay + t * dy
    return sx, sy, (px - sx) ** 2 + (py - sy) ** 2


@numba.njit(cache=True)
def nearest_segment(x, seg):
    """Index of the segment nearest each point (K,2): the face a surface point lies on."""
    out = np.empty(len(x), dtype=np.int64)
    for i in range(len(x)):
        best = np.inf
        for j in range(seg.shape[0]):
            _, _, d2 = _to_segment(x[i, 0], x[i, 1], seg, j)
            if d2 < best:
                best, out[i] = d2, j
    return out


@numba.njit(cache=True)
def _finish(i, px, py, sx, sy, d2, j, seg, s, n, dw):
    """Store s, d_w and the inward normal; on the surface use the edge's inward normal."""
    d = np.sqrt(d2)
    ex, ey = seg[j, 1, 0] - seg[j, 0, 0], seg[j, 1, 1] - seg[j, 0, 1]
    le = np.sqrt(ex * ex + ey * ey)
    s[i, 0], s[i, 1] = sx, sy
    dw[i] = d
    if d > 1e-12 * le:
        n[i, 0], n[i, 1] = (px - sx) / d, (py - sy) / d
    else:
        # Wall on the left of a counter-clockwise boundary edge: the left normal points in.
        n[i, 0], n[i, 1] = -ey / le, ex / le


TIE = 1e-9  # relative difference in squared distance under which two faces are equally close


@numba.njit(cache=True)
def _tied(sx, sy, best, d2, pts, count):
    """Keep (sx, sy) among the distinct closest points if it ties with the best distance."""
    if d2 > best * (1.0 + TIE):
        return count
    for q in range(count):
        if abs(pts[q, 0] - sx) + abs(pts[q, 1] - sy) <= 1e-12 * (abs(sx) + abs(sy) + 1.0):
            return count
    if count < pts.shape[0]:
        pts[count, 0], pts[count, 1] = sx, sy
        count += 1
    return count


@numba.njit(cache=True)
def _tie_point(px, py, best, pts, count):
    """The closest point for a tie: at the distance found, along the mean of the directions to
    the tied points. Where those cancel (midway between two opposite faces) the first is kept."""
    d = np.sqrt(best)
    if count < 2 or d == 0.0:
        return pts[0, 0], pts[0, 1]
    nx, ny = 0.0, 0.0
    for q in range(count):
        nx += (pts[q, 0] - px) / d
        ny += (pts[q, 1] - py) / d
    norm = np.sqrt(nx * nx + ny * ny)
    if norm < 1e-6:
        return pts[0, 0], pts[0, 1]
    return px + d * nx / norm, py + d * ny / norm


@numba.njit(cache=True)
def _brute_one(px, py, seg):
    """Closest point over all segments. A point equally close to two faces (a tank's corner
    diagonal, the medial axis of a disk's polygon) looks along the mean of the directions to
    them, so the answer does not depend on the segments' order and a mirror-symmetric geometry
    keeps mirror-symmetric normals and ghosts."""
    best, bj = np.inf, -1
    for j in range(seg.shape[0]):
        sx, sy, d2 = _to_segment(px, py, seg, j)
        if d2 < best:
            best, bj = d2, j
    pts, count = np.empty((8, 2)), 0
    for j in range(seg.shape[0]):
        sx, sy, d2 = _to_segment(px, py, seg, j)
        count = _tied(sx, sy, best, d2, pts, count)
    bx, by = _tie_point(px, py, best, pts, count)
    return bx, by, best, bj


@numba.njit(cache=True)
def closest_points_brute(x, seg):
    """O(K S) closest surface point s, inward unit normal n and distance d_w per query point."""
    k = x.shape[0]
    s = np.empty((k, 2))
    n = np.empty((k, 2))
    dw = np.empty(k)
    for i in range(k):
        sx, sy, d2, j = _brute_one(x[i, 0], x[i, 1], seg)
        _finish(i, x[i, 0], x[i, 1], sx, sy, d2, j, seg, s, n, dw)
    return s, n, dw


@numba.njit(cache=True)
def _bin_range(seg, j, ox, oy, h, nbx, nby):
    """Bins (x0..x1, y0..y1) covered by the bounding box of segment j."""
    x0 = int((min(seg[j, 0, 0], seg[j, 1, 0]) - ox) / h)
    x1 = min(int((max(seg[j, 0, 0], seg[j, 1, 0]) - ox) / h), nbx - 1)
    y0 = int((min(seg[j, 0, 1], seg[j, 1, 1]) - oy) / h)
    y1 = min(int((max(seg[j, 0, 1], seg[j, 1, 1]) - oy) / h), nby - 1)
    return x0, x1, y0, y1


@numba.njit(cache=True)
def _bin_segments(seg, ox, oy, h, nbx, nby):
    """CSR lists (start, items) of the segments whose bounding box touches each bin."""
    start = np.zeros(nbx * nby + 1, dtype=np.int64)
    for j in range(seg.shape[0]):
        x0, x1, y0, y1 = _bin_range(seg, j, ox, oy, h, nbx, nby)
        for bx in range(x0, x1 + 1):
            for by in range(y0, y1 + 1):
                start[bx * nby + by + 1] += 1
    for b in range(nbx * nby):
        start[b + 1] += start[b]
    items = np.empty(start[-1], dtype=np.int64)
    fill = start[:-1].copy()
    for j in range(seg.shape[0]):
        x0, x1, y0, y1 = _bin_range(seg, j, ox, oy, h, nbx, nby)
        for bx in range(x0, x1 + 1):
            for by in range(y0, y1 + 1):
                b = bx * nby + by
                items[fill[b]] = j
                fill[b] += 1
    return start, items


@numba.njit(cache=True, parallel=True)
def _closest_binned(x, seg, ox, oy, h, nbx, nby, start, items, beyond):
    k = x.shape[0]
    s = np.empty((k, 2))
    n = np.empty((k, 2))
    dw = np.empty(k)
    for i in numba.prange(k):
        px, py = x[i, 0], x[i, 1]
        cx = int(np.floor((px - ox) / h))
        cy = int(np.floor((py - oy) / h))
        best, bj = np.inf, -1
        gx0, gx1 = max(cx - 1, 0), min(cx + 1, nbx - 1)
        gy0, gy1 = max(cy - 1, 0), min(cy + 1, nby - 1)
        for gx in range(gx0, gx1 + 1):
            for gy in range(gy0, gy1 + 1):
                b = gx * nby + gy
                for p in range(start[b], start[b + 1]):
                    j = items[p]
                    sx, sy, d2 = _to_segment(px, py, seg, j)
                    if d2 < best or (d2 == best and j < bj):
                        best, bj = d2, j
        # A segment within h of the point touches one of the 3x3 bins, so a hit within h is
        # the global minimum; otherwise nothing is that close and only brute force is sure.
        far = bj < 0 or best > h * h
        if far and not beyond:
            s[i, 0] = s[i, 1] = n[i, 0] = n[i, 1] = np.nan
            dw[i] = np.inf
            continue
        if far:
            bx, by, best, bj = _brute_one(px, py, seg)
        else:
            # ties as in _brute_one, over distinct points (a segment may sit in several bins)
            pts, count = np.empty((8, 2)), 0
            for gx in range(gx0, gx1 + 1):
                for gy in range(gy0, gy1 + 1):
                    b = gx * nby + gy
                    for p in range(start[b], start[b + 1]):
                        sx, sy, d2 = _to_segment(px, py, seg, items[p])
                        count = _tied(sx, sy, best, d2, pts, count)
            bx, by = _tie_point(px, py, best, pts, count)
        _finish(i, px, py, bx, by, best, bj, seg, s, n, dw)
    return s, n, dw


def closest_points(x, seg, search_radius=0.0, beyond=True):
    """Closest surface point s (K,2), inward unit normal n (K,2), distance d_w (K,).

    n = (x - s)/d_w points from the fluid into the wall for points inside the wall. With
    search_radius > 0 (e.g. r_e) the segments are binned on a grid of that size and only nearby
    bins are searched; points farther than that from every segment fall back to brute force, so
    every point gets the exact answer either way. beyond=False leaves those points out instead
    (d_w = inf, s and n NaN): for a caller that needs only the points within the radius.
    """
    x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1, 2)
    seg = np.ascontiguousarray(seg, dtype=np.float64).reshape(-1, 2, 2)
    if len(seg) == 0:
        raise ValueError("closest_points: no surface segments")
    if search_radius <= 0.0 or len(x) == 0:
        return closest_points_brute(x, seg)
    lo = seg.reshape(-1, 2).min(axis=0)
    hi = seg.reshape(-1, 2).max(axis=0)
    h = float(search_radius)
    while (int((hi[0] - lo[0]) / h) + 1) * (int((hi[1] - lo[1]) / h) + 1) > _MAX_BINS:
        h *= 2.0
    nbx = int((hi[0] - lo[0]) / h) + 1
    nby = int((hi[1] - lo[1]) / h) + 1
    start, items = _bin_segments(seg, lo[0], lo[1], h, nbx, nby)
    return _closest_binned(x, seg, lo[0], lo[1], h, nbx, nby, start, items, beyond)


def inside(x, seg):
    """True for points inside the region bounded by the closed segments (even-odd ray rule).

    The boundary of a mesh is a set of closed loops (a tank has two), so a point inside the
    cells crosses an odd number of segments on its way to x = +infinity. Only segments whose y
    range holds the point's y can cross its ray: the segments are listed by bands of y, and a
    point tests those of its band.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    seg = np.ascontiguousarray(seg, dtype=np.float64)
    if len(seg) == 0 or len(x) == 0:
        return np.zeros(len(x), dtype=np.bool_)
    y = seg[:, :, 1]
    lo, hi = float(y.min()), float(y.max())
    bands = max(1, min(len(seg), 4096))
    height = max(hi - lo, 1e-300) / bands
    start, items = _band_segments(y, lo, height, bands)
    return _inside_banded(x, seg, lo, height, bands, start, items)


@numba.njit(cache=True)
def _band_segments(y, lo, height, bands):
    """Segments listed by the bands of y they span (CSR: start per band, items)."""
    counts = np.zeros(bands + 1, dtype=np.int64)
    for k in range(len(y)):
        b0 = min(int((min(y[k, 0], y[k, 1]) - lo) / height), bands - 1)
        b1 = min(int((max(y[k, 0], y[k, 1]) - lo) / height), bands - 1)
        for b in range(b0, b1 + 1):
            counts[b + 1] += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    items = np.empty(start[-1], dtype=np.int64)
    for k in range(len(y)):
        b0 = min(int((min(y[k, 0], y[k, 1]) - lo) / height), bands - 1)
        b1 = min(int((max(y[k, 0], y[k, 1]) - lo) / height), bands - 1)
        for b in range(b0, b1 + 1):
            items[fill[b]] = k
            fill[b] += 1
    return start, items


@numba.njit(cache=True, parallel=True)
def _inside_banded(x, seg, lo, height, bands, start, items):
    out = np.zeros(len(x), dtype=np.bool_)
    for i in numba.prange(len(x)):
        px, py = x[i, 0], x[i, 1]
        if not (py >= lo and py <= lo + bands * height):
            continue  # no segment reaches this y
        b = min(int((py - lo) / height), bands - 1)
        c = False
        for q in range(start[b], start[b + 1]):
            k = items[q]
            ax, ay = seg[k, 0, 0], seg[k, 0, 1]
            bx, by = seg[k, 1, 0], seg[k, 1, 1]
            if (ay > py) != (by > py):
                xc = ax + (py - ay) * (bx - ax) / (by - ay)
                if xc > px:
                    c = not c
        out[i] = c
    return out
