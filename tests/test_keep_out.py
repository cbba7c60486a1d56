"""Keep-out (walls.keep_out): particles a step took into a wall or body, or within the gap of its
surface, are put back at the gap with their approach removed, and the walls take the impulse."""

import numpy as np

from helpers import example_model
from igcbsph.fluid.neighbours import find_pairs
from igcbsph.walls.keep_out import keep_out
from igcbsph.walls.surface import closest_points_brute, inside


def test_particles_inside_or_within_the_gap_are_put_back_at_it_and_the_walls_take_the_impulse():
    cfg, model = example_model("cylinder_drop.toml", "fluid.spacing=0.01")
    c, B = model.c, model.boundary
    tank, cylinder = (B.part_segments(p) for p in B.parts)
    centre, R, gap = np.array([0.4013, 0.55]), 0.05, c.wall_gap  # off the polygon's vertices
    x = np.array([
        centre + (0.003, 0.001),  # by the body's centre: inside, farther than r_e from its surface
        centre - (0.0, R - 0.005),  # 5 mm inside the body's bottom
        centre - (0.0, R + 0.4 * gap),  # in the gap under the body
        centre - (0.0, R + 0.01),  # 10 mm under it: clear
        (0.1, 0.4 * gap),  # in the gap over the tank's floor
        (0.1, 0.02),  # clear of the floor
    ])
    u = np.array([(0.0, 0.3)] * 4 + [(0.0, -0.3)] * 2)
    m = np.full(len(x), 0.1)
    assert 0.0 < gap < c.r_e and np.min(np.hypot(*(x[0] - cylinder[:, 0]).T)) > c.r_e
    wpairs = find_pairs(x, B.x, c.r_e, c.h, c.kernel, c.box)
    assert np.all(np.diff(wpairs.start) > 0)  # every one is within r_e of an integration point
    reaction = np.zeros((B.size, 2))
    x1, u1, dt = x.copy(), u.copy(), cfg.time.dt

    assert keep_out(B, x1, u1, m, wpairs, c.r_e, gap, dt, reaction) == 4

    moved = np.array([True, True, True, False, True, False])
    assert np.array_equal(x1[~moved], x[~moved]) and np.array_equal(u1[~moved], u[~moved])
    for k, seg in ((0, cylinder), (1, cylinder), (2, cylinder), (4, tank)):
        s, _, d = closest_points_brute(x1[k:k + 1], seg)
        assert abs(d[0] - gap) < 1e-12 and not inside(x1[k:k + 1], seg)[0], k
        # the walls stand still: the velocity into the wall is gone, the rest kept
        n_out = (x1[k] - s[0]) / d[0]
        assert abs(u1[k] @ n_out - max(u[k] @ n_out, 0.0)) < 1e-12, k
        assert np.allclose(u1[k] - (u1[k] @ n_out) * n_out, u[k] - (u[k] @ n_out) * n_out, rtol=0, atol=1e-12), k
    assert u[2] @ (x1[2] - x[2]) < 0.0 and u[4] @ (x1[4] - x[4]) < 0.0  # these two were approaching
    # the walls take the opposite of the fluid's momentum change
    assert np.allclose(reaction.sum(axis=0), -(m[:, None] * (u1 - u)).sum(axis=0) / dt, rtol=0, atol=1e-12)
