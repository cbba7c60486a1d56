"""Closest surface points, inward normals and ghost points against exact geometry and brute force."""

import numpy as np
import pytest

from igcbsph.walls.meshes import box, disk, tank
from igcbsph.walls.quadrature import integration_points
from igcbsph.walls.surface import (
    closest_points,
    closest_points_brute,
    ghost_points,
    inside,
    segments,
)


def closest_numpy(x, seg):
    """Slow twin: all K x S closest points s (K,S,2) and distances (K,S) at once."""
    a, d = seg[None, :, 0], seg[None, :, 1] - seg[None, :, 0]
    t = np.clip(np.sum((x[:, None] - a) * d, axis=-1) / np.sum(d * d, axis=-1), 0, 1)
    s = a + t[..., None] * d
    return s, np.hypot(*(x[:, None] - s).transpose(2, 0, 1))


def assert_matches_numpy(x, seg, s, dw):
    s_all, d_all = closest_numpy(x, seg)
    best = d_all.min(axis=1)
    assert np.allclose(dw, best, rtol=0, atol=1e-14)
    # On a symmetry line several segments tie: s lies at that distance along the mean direction
    # to their distinct closest points, or is one of them where the directions cancel.
    for i in range(len(x)):
        tied = s_all[i][d_all[i] <= best[i] * (1 + 1e-9) + 1e-15]
        tied = np.unique(np.round(tied, 12), axis=0)
        if len(tied) == 1 or best[i] == 0.0:
            assert np.hypot(*(tied - s[i]).T).min() < 1e-12
            continue
        m = np.sum((tied - x[i]) / best[i], axis=0)
        if np.hypot(*m) < 1e-6:
            assert np.hypot(*(tied - s[i]).T).min() < 1e-12
        else:
            assert np.allclose(s[i], x[i] + best[i] * m / np.hypot(*m), rtol=0, atol=1e-12)


def test_flat_wall_ghost_is_the_mirror_image():
    wall = box((0.0, -0.3), (1.0, 0.3), 0.05)  # fluid above y = 0
    seg = segments(wall)
    x = np.array([[0.5, -0.01], [0.3, -0.07], [0.71, -0.12]])
    s, n, dw = closest_points(x, seg, 0.05)
    assert np.allclose(s, np.c_[x[:, 0], np.zeros(3)], atol=1e-15)
    assert np.allclose(n, [[0, -1]] * 3, atol=1e-15)
    assert np.allclose(dw, -x[:, 1], atol=1e-15)
    assert np.allclose(ghost_points(x, s), np.c_[x[:, 0], -x[:, 1]], atol=1e-15)


def test_point_on_the_surface_takes_the_edge_normal():
    wall = box((0.0, -0.3), (1.0, 0.3), 0.05)
    x = np.array([[0.55, 0.0], [1.0, -0.1]])  # on the top face, on the right face
    for fast in (0.05, 0.0):
        s, n, dw = closest_points(x, segments(wall), fast)
        assert np.allclose(dw, 0, atol=1e-15) and np.allclose(s, x, atol=1e-15)
        assert np.allclose(n, [[0, -1], [-1, 0]], atol=1e-15)  # into the wall


def test_tank_corner_ghost_is_the_point_reflection():
    # Inner corner of a tank at (0, 0): the wall is an L, the fluid in x > 0, y > 0.
    wall = tank((0.0, 0.0), (1.0, 0.5), 0.1, 0.02)
    seg = segments(wall)  # the outer faces too: they lie farther than the inner corner
    x = np.array([[-0.013, -0.021], [-0.04, -0.005]])  # diagonal quadrant below-left
    s, n, dw = closest_points(x, seg, 0.1)
    assert np.allclose(s, 0, atol=1e-15)
    assert np.allclose(ghost_points(x, s), -x, atol=1e-15)
    assert np.allclose(dw, np.hypot(*x.T), rtol=1e-15)
    # beside the corner, in the side wall: a mirror across x = 0
    x = np.array([[-0.013, 0.03]])
    s, n, dw = closest_points(x, seg, 0.1)
    assert np.allclose(ghost_points(x, s), [[0.013, 0.03]], atol=1e-15)
    assert np.allclose(n, [[-1, 0]], atol=1e-15)


def random_queries(rng, mesh, spread):
    ip = integration_points(mesh.points, mesh.cells, mesh.cell_type, 4).x
    lo, hi = mesh.points.min(0), mesh.points.max(0)
    box_pts = lo - spread + rng.random((400, 2)) * (hi - lo + 2 * spread)
    far = hi + 10 * spread + rng.random((20, 2))  # beyond the search radius: brute fallback
    return np.concatenate([ip, box_pts, far])


@pytest.mark.parametrize(
    "mesh,radius",
    [(disk((0.3, 0.2), 0.1, 0.01), 0.033), (tank((0, 0), (1, 0.6), 0.033, 0.01), 0.033)],
)
def test_fast_path_equals_brute_force(mesh, radius):
    rng = np.random.default_rng(7)
    seg = segments(mesh)
    x = random_queries(rng, mesh, 0.2)
    fast = closest_points(x, seg, radius)
    slow = closest_points_brute(x, seg)
    for f, s in zip(fast, slow):
        assert np.array_equal(f, s)
    assert_matches_numpy(x, seg, fast[0], fast[2])
    # a tiny radius forces many bins and the fallback for most points: same answer
    for f, s in zip(closest_points(x, seg, radius / 50), slow):
        assert np.array_equal(f, s)
    # without the fallback: the same answer within the radius, none beyond it
    s_in, n_in, d_in = closest_points(x, seg, radius, beyond=False)
    within = slow[2] <= radius
    assert within.any() and (~within).any()
    for f, s in zip((s_in, n_in, d_in), slow):
        assert np.array_equal(f[within], s[within])
    assert np.all(np.isinf(d_in[~within])) and np.all(np.isnan(s_in[~within])) and np.all(np.isnan(n_in[~within]))


def test_normals_are_unit_and_point_into_the_wall():
    c = np.array([0.3, 0.2])
    body = disk(c, 0.1, 0.01)  # fluid outside, wall inside: n points toward the centre
    ip = integration_points(body.points, body.cells, "quad", 1).x
    s, n, dw = closest_points(ip, segments(body), 0.033)
    assert np.allclose(np.hypot(*n.T), 1, atol=1e-14)
    assert np.allclose(n * dw[:, None], ip - s, atol=1e-15)
    assert np.all(np.sum(n * (s - c), axis=1) < 0)
    assert np.all(dw > 0) and np.all(dw < 0.1)
    assert np.allclose(ghost_points(ip, s), s - n * dw[:, None], atol=1e-15)
    # for points inside, the ghost lies outside the disk, at the same distance
    assert np.allclose(np.hypot(*(ghost_points(ip, s) - s).T), dw, atol=1e-15)
    assert np.all(np.hypot(*(ghost_points(ip, s) - c).T) > 0.1 - 0.1 * (1 - np.cos(np.pi / 32)))


def test_no_segments_is_an_error():
    with pytest.raises(ValueError):
        closest_points(np.zeros((1, 2)), np.zeros((0, 2, 2)), 0.1)


@pytest.mark.parametrize("fast", [0.1, 0.0])
def test_a_point_equally_close_to_two_faces_looks_between_them_whatever_their_order(fast):
    """On a tank's corner diagonal and on a disk's polygon diagonal two faces tie. The answer
    must not depend on which segment comes first (a mirror-symmetric case would otherwise get
    a different ghost on each side): n bisects the two faces and d is the distance to them."""
    wall = tank((0.0, 0.0), (1.0, 0.5), 0.1, 0.02)
    seg = segments(wall)
    x = np.array([[-0.03, 0.2], [1.03, 0.2]])  # mid-thickness of both side walls: opposite faces
    on_corner = np.array([[-0.05, -0.05], [1.05, -0.05]])  # 0.05 from two faces, 0.071 from the corner
    body = disk((0.4, 0.55), 0.05, 0.01)
    c = np.array([0.4, 0.55])
    ip = integration_points(body.points, body.cells, "quad", 1).x
    rel = ip - c
    diagonal = ip[np.abs(np.abs(rel[:, 0]) - np.abs(rel[:, 1])) < 1e-12]
    assert len(diagonal) >= 4
    for pts, segs in ((on_corner, seg), (diagonal, segments(body))):
        forward = closest_points(pts, segs, fast)
        backward = closest_points(pts, segs[::-1].copy(), fast)
        for f, b in zip(forward, backward):
            assert np.allclose(f, b, rtol=0, atol=1e-14)
    s, n, dw = closest_points(on_corner, seg, fast)
    assert np.allclose(dw, 0.05, atol=1e-14)
    assert np.allclose(np.abs(n), np.sqrt(0.5), atol=1e-14)
    s, n, dw = closest_points(diagonal, segments(body), fast)
    assert np.allclose(np.abs(n[:, 0]), np.abs(n[:, 1]), atol=1e-13)  # along the diagonal
    # midway between two opposite faces the directions cancel: one face is taken, at its distance
    s, n, dw = closest_points(x, seg, fast)
    assert np.allclose(dw, 0.03, atol=1e-14) and np.allclose(np.abs(n[:, 0]), 1, atol=1e-14)


def inside_numpy(x, seg):
    """The even-odd ray rule over every segment, in numpy: the twin of the banded search."""
    (ax, ay), (bx, by) = seg[:, 0].T, seg[:, 1].T
    px, py = x[:, :1], x[:, 1:]
    crosses = (ay > py) != (by > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = ax + (py - ay) * (bx - ax) / (by - ay)
    return (np.sum(crosses & (xc > px), axis=1) % 2).astype(bool)


@pytest.mark.parametrize("mesh", [tank((0.0, 0.0), (0.8, 0.8), 0.04, 0.02, closed_top=True), disk((0.4, 0.55), 0.05, 0.01),
                                  box((0.1, 0.2), (0.3, 0.05), 0.01)])
def test_inside_matches_the_ray_rule_over_every_segment(mesh):
    """Points inside a mesh by the banded search against the same rule over all segments: random
    points over and around the mesh, and points on the segments' end heights (the bands' edges)."""
    seg = segments(mesh)
    rng = np.random.default_rng(3)
    lo, hi = seg.reshape(-1, 2).min(axis=0), seg.reshape(-1, 2).max(axis=0)
    x = lo - 0.1 + (hi - lo + 0.2) * rng.random((4000, 2))
    ends = seg.reshape(-1, 2)
    x = np.vstack([x, np.column_stack([lo[0] + (hi[0] - lo[0]) * rng.random(len(ends)), ends[:, 1]])])
    found = inside(x, seg)
    np.testing.assert_array_equal(found, inside_numpy(x, seg))
    assert 0 < found.sum() < len(x)
