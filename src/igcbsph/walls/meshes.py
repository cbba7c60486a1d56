"""Wall and body meshes of counter-clockwise quads and triangles: built-in generators, gmsh reading and cell checks."""

import math
import os
from dataclasses import dataclass

import numpy as np

from ..errors import CaseError


@dataclass
class Mesh:
    """Cells of one type over a node table; cells are counter-clockwise after check_cells."""

    points: np.ndarray  # (P,2) float64
    cells: np.ndarray  # (C,nv) int64
    cell_type: str  # "quad" or "triangle"
    name: str
    source: str  # file name or generator call, for messages


def _where(mesh):
    # Generator sources look like "disk(...)"; anything else came from a file.
    if mesh.source.endswith(")"):
        return f"mesh {mesh.source} ({mesh.name})"
    return f"mesh file {mesh.source}" + (f" group {mesh.name}" if mesh.name else "")


# ---------------------------------------------------------------- cell checks


def signed_areas(points, cells):
    """Shoelace signed area of every cell (positive when counter-clockwise)."""
    p = points[cells]
    q = np.roll(p, -1, axis=1)
    return 0.5 * np.sum(p[..., 0] * q[..., 1] - q[..., 0] * p[..., 1], axis=1)


def corner_jacobians(points, cells):
    """Cross product of the two edges leaving each corner, (C,nv): the Jacobian sign there."""
    p = points[cells]
    nxt = np.roll(p, -1, axis=1) - p
    prv = np.roll(p, 1, axis=1) - p
    return nxt[..., 0] * prv[..., 1] - nxt[..., 1] * prv[..., 0]


def check_cells(mesh):
    """Refuse degenerate or inverted cells; return the mesh, reordered if all cells were clockwise."""
    cells, points = mesh.cells, mesh.points
    if len(cells) == 0:
        raise CaseError(f"{_where(mesh)}: no cells")
    srt = np.sort(cells, axis=1)
    repeated = np.nonzero(np.any(srt[:, 1:] == srt[:, :-1], axis=1))[0]
    if len(repeated):
        raise CaseError(f"{_where(mesh)}: cell {repeated[0]} is degenerate (repeated node)")
    area = signed_areas(points, cells)
    typical = np.median(np.abs(area))
    jac = corner_jacobians(points, cells)
    # A straight angle (zero cross product) counts as neither sign: the cell is still valid.
    pos = np.any(jac > 1e-12 * typical, axis=1)
    neg = np.any(jac < -1e-12 * typical, axis=1)
    # A bow-tie or a reflex corner has Jacobians of both signs: inverted whatever the order.
    mixed = np.nonzero(pos & neg)[0]
    if len(mixed):
        raise CaseError(f"{_where(mesh)}: cell {mixed[0]} is inverted (negative Jacobian)")
    tiny = np.nonzero(np.abs(area) <= 1e-12 * typical)[0]
    if typical == 0.0 or len(tiny):
        k = tiny[0] if len(tiny) else 0
        raise CaseError(f"{_where(mesh)}: cell {k} is degenerate (zero area)")
    ccw, cw = ~neg, ~pos
    if np.all(cw):
        # gmsh files may list every cell clockwise: that is a convention, not an error.
        cells = np.ascontiguousarray(cells[:, ::-1])
        return Mesh(points, cells, mesh.cell_type, mesh.name, mesh.source)
    if not np.all(ccw):
        # The minority orientation is the offending one; ties blame the clockwise cells.
        bad = cw if cw.sum() <= ccw.sum() else ccw
        k = np.nonzero(bad)[0][0]
        raise CaseError(f"{_where(mesh)}: cell {k} is inverted (negative Jacobian)")
    return mesh


def boundary_edges(mesh):
    """Node pairs (E,2) of edges owned by one cell only, oriented with that cell on the left."""
    c = mesh.cells
    edges = np.stack([c, np.roll(c, -1, axis=1)], axis=-1).reshape(-1, 2)
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return np.ascontiguousarray(edges[counts[inverse.reshape(-1)] == 1])


# ---------------------------------------------------------------- generators


def _grid_cells(index):
    """Counter-clockwise quads of a node grid index[i, j] whose i and j axes turn left."""
    a = index[:-1, :-1]
    b = index[1:, :-1]
    c = index[1:, 1:]
    d = index[:-1, 1:]
    return np.stack([a, b, c, d], axis=-1)


def _used_nodes(points, cells):
    """The nodes the cells use, and the cells renumbered onto them."""
    used = np.unique(cells)
    renum = np.full(len(points), -1, dtype=np.int64)
    renum[used] = np.arange(len(used))
    return points[used], renum[cells]


def _compact(points, cells, keep):
    """Keep the marked grid cells and the nodes they use, renumbered."""
    return _used_nodes(points, cells[keep].reshape(-1, 4))


def _divisions(length, cell):
    return max(1, int(round(length / cell)))


def box(lower, size, cell, name="box"):
    """A solid rectangle [x0, x0+W] x [y0, y0+H] of about cell-sized quads."""
    x0, y0 = map(float, lower)
    w, h = map(float, size)
    xs = np.linspace(x0, x0 + w, _divisions(w, cell) + 1)
    ys = np.linspace(y0, y0 + h, _divisions(h, cell) + 1)
    return _rect_grid(xs, ys, None, name, f"box({lower}, {size}, {cell})")


def _rect_grid(xs, ys, hole, name, source):
    nx, ny = len(xs), len(ys)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    points = np.stack([gx.ravel(), gy.ravel()], axis=1)
    index = np.arange(nx * ny, dtype=np.int64).reshape(nx, ny)
    cells = _grid_cells(index)
    keep = np.ones((nx - 1, ny - 1), dtype=bool)
    if hole is not None:
        keep[hole] = False
    points, cells = _compact(points, cells, keep)
    return Mesh(points, cells, "quad", name, source)


def tank(inner_lower, inner_size, thickness, cell, closed_top=False, name="tank"):
    """The wall around a rectangular fluid region, `thickness` rounded up to whole cells."""
    x0, y0 = map(float, inner_lower)
    w, h = map(float, inner_size)
    # The tolerance keeps thickness = 3 cells from rounding up to 4 through round-off.
    nt = max(1, int(math.ceil(thickness / cell - 1e-9)))
    layers = cell * np.arange(nt, 0, -1)
    nx, ny = _divisions(w, cell), _divisions(h, cell)
    # linspace sets both ends exactly, so the inner faces lie on x0, x0+W, y0, y0+H.
    xs = np.concatenate([x0 - layers, np.linspace(x0, x0 + w, nx + 1), x0 + w + layers[::-1]])
    ys = np.concatenate([y0 - layers, np.linspace(y0, y0 + h, ny + 1)])
    if closed_top:
        ys = np.concatenate([ys, y0 + h + layers[::-1]])
    hole = (slice(nt, nt + nx), slice(nt, nt + ny))
    src = f"tank({inner_lower}, {inner_size}, {thickness}, {cell}, closed_top={closed_top})"
    return _rect_grid(xs, ys, hole, name, src)


def disk(center, radius, cell, name="disk"):
    """O-grid disk: an inner square block, then rings blended out to nodes on the circle."""
    cx, cy = map(float, center)
    r = float(radius)
    # 4n cells around so that the outer arcs are about `cell` long.
    n = max(2, int(round(math.pi * r / (2.0 * cell))))
    # m rings out from an inner square of half-side a = r - m cell (about r/2, which keeps the
    # corner cells well shaped): on the axes the rings are then exactly `cell` thick, so that the
    # cells at the rim continue the fluid's lattice. With rings 1.25 cells thick (r = 5 cells,
    # a = r/2) a held neutral cylinder felt 0.4 % less than its weight at l0 = 0.01,
    # with this rule within 0.1 %.
    m = max(1, int(round(0.5 * r / cell)))
    a = r - m * cell
    if not 0.3 * r <= a <= 0.7 * r:  # a disk of a few cells: the even split
        a = 0.5 * r
    s = np.linspace(-a, a, n + 1)
    gx, gy = np.meshgrid(s, s, indexing="ij")
    inner = np.stack([gx.ravel(), gy.ravel()], axis=1)
    index = np.arange((n + 1) ** 2, dtype=np.int64).reshape(n + 1, n + 1)
    cells = [_grid_cells(index).reshape(-1, 4)]
    # Square boundary counter-clockwise from (-a,-a); node k maps to angle -3pi/4 + k pi/(2n).
    ring0 = np.concatenate(
        [index[:-1, 0], index[-1, :-1], index[:0:-1, -1], index[0, :0:-1]]
    )
    theta = -0.75 * math.pi + np.arange(4 * n) * (0.5 * math.pi / n)
    circle = r * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    q = inner[ring0]
    rings = [ring0]
    pts = [inner]
    nxt = len(inner)
    for j in range(1, m + 1):
        f = j / m
        pts.append(circle if j == m else (1 - f) * q + f * circle)
        rings.append(np.arange(nxt, nxt + 4 * n, dtype=np.int64))
        nxt += 4 * n
    # Ring index goes outward, k counter-clockwise: outward x tangential > 0.
    index = np.stack(rings, axis=0)
    index = np.concatenate([index, index[:, :1]], axis=1)  # close the ring
    cells.append(_grid_cells(index).reshape(-1, 4))
    points = np.concatenate(pts) + np.array([cx, cy])
    return Mesh(points, np.concatenate(cells), "quad", name, f"disk({center}, {radius}, {cell})")


def annulus(center, r_inner, r_outer, cell, name="annulus"):
    """Quads in rings between r_inner and r_outer, nodes on the circles r_j."""
    cx, cy = map(float, center)
    ri, ro = float(r_inner), float(r_outer)
    nt = max(8, int(round(math.pi * (ri + ro) / cell)))
    m = max(1, int(round((ro - ri) / cell)))
    radii = np.linspace(ri, ro, m + 1)
    theta = np.arange(nt) * (2.0 * math.pi / nt)
    px = cx + radii[:, None] * np.cos(theta)[None, :]
    py = cy + radii[:, None] * np.sin(theta)[None, :]
    points = np.stack([px.ravel(), py.ravel()], axis=1)
    index = np.arange((m + 1) * nt, dtype=np.int64).reshape(m + 1, nt)
    index = np.concatenate([index, index[:, :1]], axis=1)
    cells = _grid_cells(index).reshape(-1, 4)
    src = f"annulus({center}, {r_inner}, {r_outer}, {cell})"
    return Mesh(points, cells, "quad", name, src)


# ---------------------------------------------------------------- gmsh

_IGNORED = ("vertex", "line")


def _one_line(text):
    return " ".join(str(text).split()) or "unknown error"


def read_gmsh(path, groups=None):
    """One checked Mesh per 2D physical group (and cell type) of a gmsh 2.2/4.1 ASCII file."""
    path = str(path)
    if not os.path.isfile(path):
        raise CaseError(f"mesh file {path}: not found")
    import meshio  # imported here: only cases with mesh files need it

    try:
        raw = meshio.read(path, file_format="gmsh")
    except Exception as exc:  # meshio raises many types; all mean the same to the user
        raise CaseError(f"mesh file {path}: cannot be read: {_one_line(exc)}") from None
    names = {int(v[0]): k for k, v in raw.field_data.items() if len(v) > 1 and int(v[1]) == 2}
    tags = raw.cell_data.get("gmsh:physical")
    blocks = []  # (cell type, cells, physical group name)
    for b, block in enumerate(raw.cells):
        if block.type.startswith(_IGNORED):
            continue
        tag = np.zeros(len(block.data), dtype=np.int64) if tags is None else tags[b]
        for t in np.unique(tag):
            blocks.append((block.type, block.data[tag == t], names.get(int(t), str(int(t)))))
    wanted = sorted({g for _, _, g in blocks}) if groups is None else list(groups)
    present = {g for _, _, g in blocks}
    for g in wanted:
        if g not in present:
            have = ", ".join(sorted(present)) or "none"
            raise CaseError(f"mesh file {path}: group {g} not found (2D groups: {have})")
    points = np.asarray(raw.points[:, :2], dtype=np.float64)
    meshes = []
    for t, _, g in blocks:
        if g in wanted and t not in ("quad", "triangle"):
            raise CaseError(
                f"mesh file {path}: group {g} has {t} cells; only quad (quad4) "
                "and triangle (tri3) are supported"
            )
    for g in wanted:
        for kind in ("quad", "triangle"):
            sel = [c for t, c, gg in blocks if gg == g and t == kind]
            if sel:
                meshes.append(_group_mesh(points, np.concatenate(sel), kind, g, path))
    return meshes


def _group_mesh(points, cells, kind, group, path):
    nodes, cells = _used_nodes(points, np.asarray(cells, dtype=np.int64))
    mesh = Mesh(nodes.copy(), cells, kind, group, path)
    return check_cells(mesh)
