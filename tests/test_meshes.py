"""Mesh generators, cell checks, boundary edges and gmsh reading against exact geometry."""

import math

import numpy as np
import pytest

from igcbsph.errors import CaseError
from igcbsph.walls.meshes import (
    Mesh,
    annulus,
    boundary_edges,
    box,
    check_cells,
    corner_jacobians,
    disk,
    read_gmsh,
    signed_areas,
    tank,
)


def area(mesh):
    return signed_areas(mesh.points, mesh.cells).sum()


def assert_clean(mesh):
    """Counter-clockwise at every corner, no duplicated or unused node, passes check_cells."""
    assert mesh.points.dtype == np.float64 and mesh.cells.dtype == np.int64
    assert np.all(corner_jacobians(mesh.points, mesh.cells) > 0)
    assert len(np.unique(np.round(mesh.points, 12), axis=0)) == len(mesh.points)
    assert np.array_equal(np.unique(mesh.cells), np.arange(len(mesh.points)))
    assert check_cells(mesh) is mesh


def boundary_edges_slow(mesh):
    """Slow twin: count undirected edges in a dict."""
    seen = {}
    for c in mesh.cells:
        for a, b in zip(c, np.roll(c, -1)):
            seen.setdefault(frozenset((a, b)), []).append((a, b))
    return sorted(v[0] for v in seen.values() if len(v) == 1)


def edge_lengths(mesh, edges):
    d = mesh.points[edges[:, 1]] - mesh.points[edges[:, 0]]
    return np.hypot(d[:, 0], d[:, 1])


# ---------------------------------------------------------------- generators


def test_box_area_and_four_sides():
    m = box((0.3, -0.2), (1.0, 0.45), 0.1)
    assert_clean(m)
    assert abs(area(m) - 0.45) < 1e-12
    e = boundary_edges(m)
    assert sorted(map(tuple, e)) == boundary_edges_slow(m)
    assert abs(edge_lengths(m, e).sum() - 2 * 1.45) < 1e-12
    p, q = m.points[e[:, 0]], m.points[e[:, 1]]
    on = lambda axis, v: np.isclose(p[:, axis], v, atol=1e-14) & np.isclose(q[:, axis], v, atol=1e-14)
    sides = [on(0, 0.3), on(0, 1.3), on(1, -0.2), on(1, 0.25)]
    assert np.all(np.sum(sides, axis=0) == 1)  # every edge on exactly one side
    lengths = [edge_lengths(m, e[s]).sum() for s in sides]
    assert np.allclose(lengths, [0.45, 0.45, 1.0, 1.0], atol=1e-12)


def test_boundary_edges_have_their_cell_on_the_left():
    for m in (box((0, 0), (1, 1), 0.25), disk((0, 0), 1.0, 0.3), tank((0, 0), (1, 0.5), 0.2, 0.1)):
        e = boundary_edges(m)
        assert sorted(map(tuple, e)) == boundary_edges_slow(m)
        centroid = m.points[m.cells].mean(axis=1)
        for a, b in e:
            owner = [k for k, c in enumerate(m.cells) if a in c and b in c][0]
            d, r = m.points[b] - m.points[a], centroid[owner] - m.points[a]
            assert d[0] * r[1] - d[1] * r[0] > 0


@pytest.mark.parametrize("closed_top", [False, True])
def test_tank_area_thickness_and_inner_faces(closed_top):
    x0, y0, w, h, cell = 0.1, -0.05, 1.0, 0.4, 0.01
    m = tank((x0, y0), (w, h), 0.033, cell, closed_top=closed_top)
    assert_clean(m)
    t = 0.04  # 0.033 rounded up to whole cells
    lo, hi = m.points.min(axis=0), m.points.max(axis=0)
    top = y0 + h + (t if closed_top else 0.0)
    assert np.allclose([lo[0], lo[1], hi[0], hi[1]], [x0 - t, y0 - t, x0 + w + t, top], atol=1e-14)
    outer = (w + 2 * t) * (top - (y0 - t))
    assert abs(area(m) - (outer - w * h)) < 1e-12
    # Inner faces: boundary nodes not on the outer rectangle lie exactly on the given lines.
    e = boundary_edges(m)
    p = m.points[np.unique(e)]
    outer_node = (np.isclose(p[:, 0], lo[0]) | np.isclose(p[:, 0], hi[0])
                  | np.isclose(p[:, 1], lo[1]) | np.isclose(p[:, 1], hi[1]))
    q = p[~outer_node]
    lines = (q[:, 0] == x0) | (q[:, 0] == x0 + w) | (q[:, 1] == y0)
    if closed_top:
        lines |= q[:, 1] == y0 + h
    assert len(q) > 0 and np.all(lines)
    assert np.any(m.points[:, 0] == x0) and np.any(m.points[:, 1] == y0)
    inner_len = 2 * (w + h) if closed_top else w + 2 * h
    inside = ~(np.isin(e, np.unique(e)[outer_node]).all(axis=1))
    assert abs(edge_lengths(m, e[inside]).sum() - inner_len) < 1e-9


def test_tank_thickness_exact_multiple_is_not_rounded_up():
    m = tank((0, 0), (0.5, 0.3), 0.03, 0.01)
    assert np.allclose(m.points.min(axis=0), [-0.03, -0.03], atol=1e-14)


def test_disk_nodes_on_circle_and_polygon_area():
    c, r = np.array([0.4, -1.2]), 0.25
    for cell in (0.08, 0.03, 0.011):
        m = disk(c, r, cell)
        assert_clean(m)
        e = boundary_edges(m)
        rim = np.unique(e)
        assert np.all(np.abs(np.hypot(*(m.points[rim] - c).T) - r) < 1e-12)
        n = len(rim)  # regular polygon with nodes on the circle
        assert abs(area(m) - 0.5 * n * r * r * math.sin(2 * math.pi / n)) < 1e-12
        # cells about `cell` in size
        a = signed_areas(m.points, m.cells)
        assert a.min() > 0.2 * cell**2 and a.max() < 1.5 * cell**2


@pytest.mark.parametrize("r_over_cell", [5.0, 6.4, 8.9, 10.0])
def test_disk_rings_are_one_cell_thick_on_the_axes(r_over_cell):
    """Out from the inner square the rings step by exactly `cell` along the x axis, so that
    the rim cells continue a fluid lattice of that spacing (at r = 5 cells they used to be 1.25
    cells thick). These radii give an even count per quarter, so nodes lie on the axis."""
    c, cell = np.array([0.3, 0.1]), 0.02
    m = disk(c, r_over_cell * cell, cell)
    d = m.points - c
    on_axis = np.sort(d[(np.abs(d[:, 1]) < 1e-12) & (d[:, 0] > 0), 0])
    r = r_over_cell * cell
    assert abs(on_axis[-1] - r) < 1e-12
    # the two outermost rings, the cells the fluid next to the rim sees
    assert np.allclose(np.diff(on_axis[-3:]), cell, atol=1e-12, rtol=0), np.diff(on_axis) / cell


def test_disk_area_converges_at_second_order():
    r = 1.0
    errors = []
    for n in (8, 16, 32, 64):  # cell = pi R / (2n): n cells per quarter of the circle
        m = disk((0, 0), r, math.pi * r / (2 * n))
        errors.append(math.pi * r * r - area(m))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(np.array(errors) > 0)
    assert np.all(np.abs(ratios - 4) < 0.1), ratios


def test_annulus_area_and_rims():
    c, ri, ro = np.array([1.0, 2.0]), 0.3, 0.5
    m = annulus(c, ri, ro, 0.05)
    assert_clean(m)
    e = boundary_edges(m)
    dist = np.hypot(*(m.points[np.unique(e)] - c).T)
    assert np.all(np.isclose(dist, ri, atol=1e-12) | np.isclose(dist, ro, atol=1e-12))
    n = np.sum(np.isclose(dist, ro))
    exact = 0.5 * n * (ro**2 - ri**2) * math.sin(2 * math.pi / n)
    assert abs(area(m) - exact) < 1e-12


# ---------------------------------------------------------------- check_cells


def square_pair():
    pts = np.array([[0, 0], [1, 0], [2, 0], [0, 1], [1, 1], [2, 1]], float)
    return pts, np.array([[0, 1, 4, 3], [1, 2, 5, 4]])


def one_line_error(mesh, *words):
    with pytest.raises(CaseError) as err:
        check_cells(mesh)
    msg = str(err.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg
    return msg


def test_all_clockwise_is_reordered():
    pts, cells = square_pair()
    m = check_cells(Mesh(pts, cells[:, ::-1].copy(), "quad", "w", "walls.msh"))
    assert np.all(corner_jacobians(m.points, m.cells) > 0)
    assert abs(area(m) - 2.0) < 1e-14


def test_mixed_orientation_names_the_clockwise_cell():
    pts, cells = square_pair()
    cells[1] = cells[1, ::-1]
    one_line_error(Mesh(pts, cells, "quad", "w", "walls.msh"), "walls.msh", "cell 1", "inverted")


def test_bow_tie_and_reflex_quads_are_inverted():
    pts, cells = square_pair()
    bow = cells.copy()
    bow[0] = [0, 1, 3, 4]  # crossed edges
    one_line_error(Mesh(pts, bow, "quad", "w", "walls.msh"), "cell 0", "negative Jacobian")
    dart = np.array([[0, 0], [2, 0], [0.5, 0.5], [0, 2]], float)  # reflex corner at node 2
    one_line_error(Mesh(dart, np.array([[0, 1, 2, 3]]), "quad", "w", "a.msh"), "cell 0", "inverted")


def test_degenerate_cells():
    pts, cells = square_pair()
    rep = cells.copy()
    rep[1] = [1, 2, 2, 4]
    one_line_error(Mesh(pts, rep, "quad", "w", "walls.msh"), "cell 1", "degenerate")
    flat = np.array([[0, 0], [1, 0], [2, 0], [0, 1]], float)
    tri = Mesh(flat, np.array([[0, 1, 3], [0, 1, 2]]), "triangle", "w", "t.msh")
    one_line_error(tri, "cell 1", "degenerate")


# ---------------------------------------------------------------- gmsh

HEADER = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n"
NAMES = '$PhysicalNames\n3\n1 3 "inlet"\n2 1 "wall"\n2 2 "body"\n$EndPhysicalNames\n'
NODES = (
    "$Nodes\n9\n1 0 0 0\n2 1 0 0\n3 2 0 0\n4 0 1 0\n5 1 1 0\n6 2 1 0\n"
    "7 5 5 0\n8 6 5 0\n9 5 6 0\n$EndNodes\n"
)


def write_msh(tmp_path, elements, name="walls.msh"):
    body = f"$Elements\n{len(elements)}\n" + "".join(
        f"{k + 1} {e}\n" for k, e in enumerate(elements)
    ) + "$EndElements\n"
    path = tmp_path / name
    path.write_text(HEADER + NAMES + NODES + body)
    return path


GOOD = [
    "3 2 1 1 1 2 5 4",  # quad4 in "wall"
    "3 2 1 1 2 3 6 5",
    "2 2 2 2 7 8 9",  # tri3 in "body"
    "1 2 3 3 1 2",  # line in "inlet": ignored
    "15 2 1 1 1",  # point: ignored
]


def test_read_gmsh_quads_and_triangles(tmp_path):
    path = write_msh(tmp_path, GOOD)
    meshes = read_gmsh(path)
    assert [(m.name, m.cell_type, len(m.cells)) for m in meshes] == [
        ("body", "triangle", 1),
        ("wall", "quad", 2),
    ]
    body, wall = meshes
    assert len(wall.points) == 6 and len(body.points) == 3  # unused nodes dropped
    assert abs(area(wall) - 2.0) < 1e-14 and abs(area(body) - 0.5) < 1e-14
    assert str(path) in wall.source
    only = read_gmsh(path, ["wall"])
    assert [m.name for m in only] == ["wall"]


def test_read_gmsh_41(tmp_path):
    text = (
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n"
        '$PhysicalNames\n1\n2 1 "wall"\n$EndPhysicalNames\n'
        "$Entities\n0 0 1 0\n1 0 0 0 2 1 0 1 1 0\n$EndEntities\n"
        "$Nodes\n1 6 1 6\n2 1 0 6\n1\n2\n3\n4\n5\n6\n"
        "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n$EndNodes\n"
        "$Elements\n1 2 1 2\n2 1 3 2\n1 1 2 3 4\n2 2 5 6 3\n$EndElements\n"
    )
    path = tmp_path / "v41.msh"
    path.write_text(text)
    (wall,) = read_gmsh(path)
    assert wall.name == "wall" and wall.cell_type == "quad" and abs(area(wall) - 2.0) < 1e-14


def read_error(path, groups=None, *words):
    with pytest.raises(CaseError) as err:
        read_gmsh(path, groups)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg, msg
    for w in words:
        assert w in msg, msg


def test_read_gmsh_refuses_quad8(tmp_path):
    quad8 = "16 2 1 1 1 3 6 4 2 6 5 4"  # second-order quad (node reuse is irrelevant here)
    read_error(write_msh(tmp_path, GOOD + [quad8]), None, "quad8", "wall")


def test_read_gmsh_refuses_inverted_quad(tmp_path):
    flipped = list(GOOD)
    flipped[1] = "3 2 1 1 2 5 6 3"  # second wall cell clockwise, the first counter-clockwise
    read_error(write_msh(tmp_path, flipped), ["wall"], "cell 1", "inverted")


def test_read_gmsh_all_clockwise_is_accepted(tmp_path):
    cw = ["3 2 1 1 1 4 5 2", "3 2 1 1 2 5 6 3", "2 2 2 2 7 9 8"]
    for m in read_gmsh(write_msh(tmp_path, cw)):
        assert np.all(corner_jacobians(m.points, m.cells) > 0)
        assert area(m) > 0


def test_read_gmsh_missing_group_file_and_garbage(tmp_path):
    path = write_msh(tmp_path, GOOD)
    read_error(path, ["lid"], "lid", "not found")
    read_error(tmp_path / "nope.msh", None, "not found")
    bad = tmp_path / "bad.msh"
    bad.write_text("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0\n")
    read_error(bad, None, "cannot be read")
