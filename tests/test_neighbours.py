"""The cell-linked-list search and the Verlet lists kept from it against their slow twin, a
brute-force all-pairs search in numpy."""

import numpy as np
import pytest

from igcbsph.fluid.kernels import KERNEL_IDS, dwdr, smoothing_length, w
from igcbsph.errors import RunFailure
from igcbsph.fluid.neighbours import Box, NeighbourList, find_pairs

KIND = KERNEL_IDS["quintic"]
R_E = 0.1
H = smoothing_length(KIND, R_E)


def box(lower, length, periodic):
    return Box(np.array(lower, float), np.array(length, float), np.array(periodic, dtype=np.bool_))


def brute_force(xq, xs, r_e, b, exclude_self=False):
    """{(i, j): x_ij} for every |x_ij| < r_e, x_ij the nearest periodic image."""
    d = xq[:, None, :] - xs[None, :, :]
    for a in range(2):
        if b.periodic[a]:
            d[..., a] -= b.length[a] * np.round(d[..., a] / b.length[a])
    r2 = (d**2).sum(-1)
    hit = r2 < r_e * r_e
    if exclude_self:
        n = min(len(xq), len(xs))
        hit[np.arange(n), np.arange(n)] = False
    i, j = np.nonzero(hit)
    return {(int(a), int(c)): d[a, c] for a, c in zip(i, j)}


def as_dict(pairs):
    i = np.repeat(np.arange(len(pairs.start) - 1), pairs.count)
    return {(int(a), int(c)): k for k, (a, c) in enumerate(zip(i, pairs.j))}


def assert_equal_to_brute_force(xq, xs, b, exclude_self=False, pairs=None):
    if pairs is None:
        pairs = find_pairs(xq, xs, R_E, H, KIND, b, exclude_self=exclude_self)
    ref = brute_force(xq, xs, R_E, b, exclude_self)
    got = as_dict(pairs)
    assert len(got) == len(pairs.j)  # no pair listed twice
    assert set(got) == set(ref)
    assert len(ref) > 0
    assert np.all(np.diff(pairs.start) >= 0) and pairs.start[0] == 0 and pairs.start[-1] == len(pairs.j)
    for key, k in got.items():
        x_ij = ref[key]
        r = np.hypot(*x_ij)
        np.testing.assert_allclose(pairs.x_ij[k], x_ij, rtol=0, atol=1e-14)
        assert pairs.r[k] == pytest.approx(r, rel=1e-14, abs=1e-15)
        assert pairs.w[k] == pytest.approx(w(r, H, KIND), rel=1e-12)
        f = dwdr(r, H, KIND) / r if r > 0 else 0.0
        assert pairs.f[k] == pytest.approx(f, rel=1e-12)
    return pairs


def random_points(rng, n, lower, size):
    return np.asarray(lower) + rng.random((n, 2)) * np.asarray(size)


def test_open_box():
    rng = np.random.default_rng(1)
    x = random_points(rng, 300, (-0.3, 0.2), (0.7, 0.5))
    assert_equal_to_brute_force(x, x, Box.open(), exclude_self=True)


def test_open_box_keeps_self_pairs_unless_excluded():
    rng = np.random.default_rng(2)
    x = random_points(rng, 100, (0, 0), (0.4, 0.4))
    pairs = assert_equal_to_brute_force(x, x, Box.open(), exclude_self=False)
    got = as_dict(pairs)
    for i in range(len(x)):
        k = got[(i, i)]
        assert pairs.r[k] == 0.0 and pairs.f[k] == 0.0 and pairs.w[k] == w(0.0, H, KIND)


def test_periodic_in_x_only():
    rng = np.random.default_rng(3)
    b = box((0.0, 0.0), (0.55, 1.0), (True, False))
    x = random_points(rng, 300, (0.0, 0.0), (0.55, 0.4))
    pairs = assert_equal_to_brute_force(x, x, b, exclude_self=True)
    # some pairs must really cross the periodic edge
    i = np.repeat(np.arange(len(x)), pairs.count)
    direct = x[i] - x[pairs.j]
    assert np.any(np.abs(direct[:, 0] - pairs.x_ij[:, 0]) > 0.5)
    np.testing.assert_array_equal(direct[:, 1], pairs.x_ij[:, 1])


def test_periodic_in_x_and_y_near_all_edges():
    rng = np.random.default_rng(4)
    b = box((-0.2, 0.1), (0.5, 0.4), (True, True))
    x = random_points(rng, 250, b.lower, b.length)
    # points hugging all four edges and the corners
    e = 1e-3
    edge = np.array(
        [[-0.2 + e, 0.3], [0.3 - e, 0.3], [0.05, 0.1 + e], [0.05, 0.5 - e],
         [-0.2 + e, 0.1 + e], [0.3 - e, 0.5 - e], [-0.2 + e, 0.5 - e], [0.3 - e, 0.1 + e]]
    )
    x = np.vstack([x, edge])
    pairs = assert_equal_to_brute_force(x, x, b, exclude_self=True)
    got = as_dict(pairs)
    n = len(x) - len(edge)
    # the four corner points are all within 2 e sqrt(2) of each other through the corners
    for a in range(n + 4, n + 8):
        for c in range(n + 4, n + 8):
            if a != c:
                assert (a, c) in got
                assert pairs.r[got[(a, c)]] < 3 * e


def test_query_points_differ_from_sources():
    rng = np.random.default_rng(5)
    xs = random_points(rng, 300, (0, 0), (0.6, 0.6))
    xq = random_points(rng, 120, (-0.05, -0.05), (0.7, 0.7))  # some queries outside the sources' hull
    assert_equal_to_brute_force(xq, xs, Box.open())
    b = box((0, 0), (0.6, 0.6), (True, True))
    assert_equal_to_brute_force(xq % 0.6, xs, b)


def test_exclude_self():
    rng = np.random.default_rng(6)
    x = random_points(rng, 200, (0, 0), (0.5, 0.5))
    with_self = find_pairs(x, x, R_E, H, KIND, Box.open())
    without = find_pairs(x, x, R_E, H, KIND, Box.open(), exclude_self=True)
    i_with = np.repeat(np.arange(len(x)), with_self.count)
    i_without = np.repeat(np.arange(len(x)), without.count)
    np.testing.assert_array_equal(with_self.count, without.count + 1)
    assert not np.any(i_without == without.j)
    assert np.sum(i_with == with_self.j) == len(x)


def test_empty_query():
    rng = np.random.default_rng(7)
    xs = random_points(rng, 50, (0, 0), (0.5, 0.5))
    pairs = find_pairs(np.empty((0, 2)), xs, R_E, H, KIND, Box.open())
    np.testing.assert_array_equal(pairs.start, [0])
    assert len(pairs.j) == len(pairs.r) == len(pairs.w) == len(pairs.f) == 0
    assert pairs.x_ij.shape == (0, 2)


def test_no_sources():
    xq = np.array([[0.1, 0.2], [0.3, 0.4]])
    pairs = find_pairs(xq, np.empty((0, 2)), R_E, H, KIND, Box.open())
    np.testing.assert_array_equal(pairs.start, [0, 0, 0])


@pytest.mark.parametrize("periodic", [(False, False), (True, False), (True, True)])
def test_pairs_are_symmetric(periodic):
    rng = np.random.default_rng(8)
    b = box((0, 0), (0.5, 0.5), periodic)
    x = random_points(rng, 250, (0, 0), (0.5, 0.5))
    pairs = find_pairs(x, x, R_E, H, KIND, b, exclude_self=True)
    got = as_dict(pairs)
    for (i, j), k in got.items():
        kt = got[(j, i)]
        np.testing.assert_array_equal(pairs.x_ij[kt], -pairs.x_ij[k])
        assert pairs.r[kt] == pairs.r[k] and pairs.w[kt] == pairs.w[k] and pairs.f[kt] == pairs.f[k]


def test_periodic_axis_with_two_cells():
    rng = np.random.default_rng(9)
    b = box((0, 0), (2.5 * R_E, 2.5 * R_E), (True, True))  # floor(2.5) = 2 cells per axis
    x = random_points(rng, 80, b.lower, b.length)
    assert_equal_to_brute_force(x, x, b, exclude_self=True)


def test_periodic_axis_with_one_cell_and_three_cells():
    rng = np.random.default_rng(10)
    for n_cells in (1.5, 3.2):  # 1 cell (span 0 is right) and 3 cells (span 1)
        b = box((0, 0), (n_cells * R_E, 5 * R_E), (True, False))
        x = random_points(rng, 80, b.lower, b.length)
        assert_equal_to_brute_force(x, x, b, exclude_self=True)


def test_far_outlier_keeps_the_grid_small_and_the_search_exact():
    """One point a million spacings away must not allocate a million^2 cells."""
    rng = np.random.default_rng(11)
    b = box((0, 0), (1.0, 1.0), (False, False))
    x = random_points(rng, 300, b.lower, b.length)
    x[0] = (1.0e6, -1.0e6)
    assert_equal_to_brute_force(x, x, b, exclude_self=True)


def test_a_non_finite_position_is_a_run_failure_naming_the_point():
    x = np.random.default_rng(3).random((50, 2))
    x[17, 1] = np.nan
    box = Box(np.zeros(2), np.ones(2), np.zeros(2, dtype=np.bool_))
    with pytest.raises(RunFailure, match="source point 17"):
        find_pairs(x[:5], x, 0.2, 0.07, 0, box)
    with pytest.raises(RunFailure, match="query point 17"):
        find_pairs(x, x[:5], 0.2, 0.07, 0, box)


def test_a_huge_finite_position_is_a_run_failure_not_an_overflow():
    """A point at 1e300 m is finite, but its cell count would overflow the grid (it used to end in
    a raw 'negative dimensions' error from numpy)."""
    x = np.random.default_rng(3).random((50, 2))
    x[17] = (1.0e300, 0.5)
    box = Box(np.zeros(2), np.ones(2), np.zeros(2, dtype=np.bool_))
    with pytest.raises(RunFailure, match="source point 17 .* diverged"):
        find_pairs(x[:5], x, 0.2, 0.07, 0, box)


# -- Verlet lists -------------------------------------------------------------------------------
def jiggle(rng, x, step, b):
    """x moved by a random step of at most `step` in each coordinate, wrapped into b's periodic axes."""
    y = x + rng.uniform(-step, step, x.shape)
    b.wrap(y)
    return y


@pytest.mark.parametrize("periodic", [(False, False), (True, False), (True, True)])
def test_verlet_list_is_exact_while_kept_and_searches_again_past_its_skin(periodic):
    """Moves that add up to less than the skin keep the candidates (one search) and the pairs equal
    a fresh brute force, through periodic wraps; a larger move searches again, and stays exact."""
    rng = np.random.default_rng(12)
    b = box((0, 0), (0.6, 0.5), periodic)
    x = random_points(rng, 300, (0, 0), (0.6, 0.5))
    nlist = NeighbourList(R_E, H, KIND, b, exclude_self=True)
    skin = NeighbourList.SKIN * R_E
    assert_equal_to_brute_force(x, x, b, True, nlist.pairs(x, x))
    x0 = x.copy()
    for _ in range(4):  # each coordinate moves at most 0.02 skin a step: |move| < 0.12 skin in all
        x = jiggle(rng, x, 0.02 * skin / np.sqrt(2), b)
        assert_equal_to_brute_force(x, x, b, True, nlist.pairs(x, x))
    assert nlist.builds == 1
    x = x0.copy()
    x[7] += (0.6 * skin, 0.0)  # twice its move exceeds the skin: the two points of a pair may both move so
    b.wrap(x)
    assert_equal_to_brute_force(x, x, b, True, nlist.pairs(x, x))
    assert nlist.builds == 2


def test_verlet_list_between_two_sets_adds_both_moves():
    """Queries and sources apart (the walls' pairs): the query's and the source's largest moves add."""
    rng = np.random.default_rng(13)
    b = Box.open()
    xq = random_points(rng, 200, (0, 0), (0.5, 0.5))
    xs = random_points(rng, 150, (0, 0), (0.5, 0.5))
    nlist = NeighbourList(R_E, H, KIND, b)
    skin = NeighbourList.SKIN * R_E
    nlist.pairs(xq, xs)
    xq2, xs2 = xq + (0.45 * skin, 0.0), xs - (0.0, 0.45 * skin)  # 0.9 skin together: kept
    assert_equal_to_brute_force(xq2, xs2, b, False, nlist.pairs(xq2, xs2))
    assert nlist.builds == 1
    xs3 = xs - (0.0, 0.6 * skin)  # 1.05 skin: searched again
    assert_equal_to_brute_force(xq2, xs3, b, False, nlist.pairs(xq2, xs3))
    assert nlist.builds == 2
    more = random_points(rng, 160, (0, 0), (0.5, 0.5))  # another number of sources: searched again
    assert_equal_to_brute_force(xq2, more, b, False, nlist.pairs(xq2, more))
    assert nlist.builds == 3


def test_verlet_list_restored_from_its_state_gives_the_same_pairs_in_the_same_order():
    """What a restart needs: the candidates rebuilt from state() give the very arrays of the list
    that ran on, so the sums over them agree bit for bit."""
    rng = np.random.default_rng(14)
    b = box((0, 0), (0.6, 0.5), (True, False))
    x = random_points(rng, 300, (0, 0), (0.6, 0.5))
    ran = NeighbourList(R_E, H, KIND, b, exclude_self=True)
    ran.pairs(x, x)
    x = jiggle(rng, x, 0.1 * NeighbourList.SKIN * R_E, b)
    again = NeighbourList(R_E, H, KIND, b, exclude_self=True)
    again.restore(ran.state())
    p, q = ran.pairs(x, x), again.pairs(x, x)
    for name in ("start", "j", "x_ij", "w", "f"):
        np.testing.assert_array_equal(getattr(p, name), getattr(q, name))
    fresh = find_pairs(x, x, R_E, H, KIND, b, exclude_self=True)
    assert not np.array_equal(fresh.j, p.j)  # the order is the candidates', not a fresh search's
    assert ran.builds == 1 and again.builds == 1


def test_verlet_list_names_a_non_finite_point():
    x = np.random.default_rng(15).random((50, 2))
    nlist = NeighbourList(0.2, 0.07, 0, Box.open())
    nlist.pairs(x[:5], x)
    x[17, 1] = np.nan
    with pytest.raises(RunFailure, match="source point 17"):
        nlist.pairs(x[:5], x)


@pytest.mark.parametrize("name", sorted(KERNEL_IDS))
def test_the_pairs_kernel_values_are_the_kernels(name):
    """The pairs' cached W and W'/r, computed in a pass of their own from q = r / h, against the
    kernel's own W and dW/dr / r, for every kernel: to 1e-13 of the largest value, the
    particle itself (r = 0: W(0), W'/r taken as 0) included."""
    kind = KERNEL_IDS[name]
    h = smoothing_length(kind, R_E)
    x = random_points(np.random.default_rng(5), 300, (0.0, 0.0), (0.5, 0.5))
    pairs = find_pairs(x, x, R_E, h, kind, Box.open())
    r = pairs.r
    expected_w = np.array([w(float(q), h, kind) for q in r])
    expected_f = np.array([dwdr(float(q), h, kind) / q if q > 0 else 0.0 for q in r])
    assert (r == 0).any() and (r > 0.9 * R_E).any()
    assert np.abs(pairs.w - expected_w).max() <= 1e-13 * np.abs(expected_w).max()
    assert np.abs(pairs.f - expected_f).max() <= 1e-13 * np.abs(expected_f).max()
