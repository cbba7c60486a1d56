"""Closest surface points, inward normals and ghost points against exact geometry and brute force."""

import numpy as np
import pytest

from igcbsph.meshes import box, disk, tank
from igcbsph.quadrature import integration_points
from igcbsph.surface import (
    closest_points,
    closest_points_brute,
    fluid_facing_segments,
    ghost_points,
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
    # On a symmetry line several segments tie: s must be the closest point of one of them.
    tie = d_all <= best[:, None] + 1e-12
    gap = np.where(tie, np.hypot(*(s_all - s[:, None]).transpose(2, 0, 1)), np.inf)
    assert np.all(gap.min(axis=1) < 1e-12)


def test_flat_wall_ghost_is_the_mirror_image():
    wall = box((0.0, -0.3), (1.0, 0.3), 0.05)  # fluid above y = 0
    seg = fluid_facing_segments(wall)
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
    fluid = np.array([[0.5, 0.25], [0.01, 0.01], [0.99, 0.49]])
    seg = fluid_facing_segments(wall, fluid, reach=0.1)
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


def test_fluid_facing_segments_keep_the_inner_faces_only():
    wall = tank((0.0, 0.0), (1.0, 0.5), 0.1, 0.05)
    g = np.mgrid[0.025:1:0.05, 0.025:0.5:0.05].reshape(2, -1).T  # fluid filling the tank
    seg = fluid_facing_segments(wall, g, reach=0.1)
    a, b = seg[:, 0], seg[:, 1]
    on = lambda axis, v: (a[:, axis] == v) & (b[:, axis] == v)
    assert np.all(on(0, 0.0) | on(0, 1.0) | on(1, 0.0))
    assert np.isclose(np.hypot(*(b - a).T).sum(), 1.0 + 2 * 0.5)  # no top: W + 2H
    assert len(segments(wall)) > len(seg)
    low = fluid_facing_segments(wall, g[g[:, 1] < 0.1], reach=0.1)  # shallow fluid
    assert np.all(np.maximum(low[:, 0, 1], low[:, 1, 1]) <= 0.2 + 1e-12)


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
