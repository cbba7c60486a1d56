"""Slow twins: each fast wall-side (and remaining fluid) SPH kernel against a plain Python loop over brute-force pairs, written from its docstring."""

import math

import numpy as np
import pytest

from igcbsph.fluid import operators as op
from igcbsph.fluid import shifting
from igcbsph.fluid.kernels import KERNEL_IDS, dwdr, smoothing_length, w
from igcbsph.fluid.neighbours import Box, find_pairs
from igcbsph.walls import conditions, ghosts
from igcbsph.walls import operators as wop

L0 = 0.01
RHO0 = 1000.0
R_E = 3.3 * L0
RTOL = 1e-12  # fast against slow, relative to the largest |slow| of the array compared
WIDTH, DEPTH = 10, 6  # fluid columns and rows; WIDTH l0 is the periodic box's length (3 cells of r_e)
CENTRE, RADIUS = np.array([5.0, 3.5]) * L0, 1.5 * L0  # the circular body
LID = 12.0 * L0  # a lid far above the water: its ghosts have no fluid in reach
_G = 1.0 / math.sqrt(3.0)


def close(fast, slow, rtol=RTOL):
    fast, slow = np.asarray(fast), np.asarray(slow)
    assert fast.shape == slow.shape
    scale = np.abs(slow).max()
    assert scale > 0.0
    err = np.abs(fast - slow).max()
    assert err <= rtol * scale, f"max |fast - slow| = {err:.3e} > {rtol:.0e} * {scale:.3e}"


# -- the scene: fluid on a jittered lattice over a floor, round a disk, under a lid ----------
def walls(periodic):
    """Integration points (x, area), surface points s, normals n into the fluid and ghosts 2s - x."""
    cols = np.arange(WIDTH) if periodic else np.arange(-5, WIDTH + 5)
    x, a, s, n = [], [], [], []
    # the floor: three rows of l0 x l0 quad cells under y = 0, 2 x 2 Gauss points each
    for cx in cols:
        for cy in (-0.5, -1.5, -2.5):
            for gx, gy in ((-_G, -_G), (_G, -_G), (_G, _G), (-_G, _G)):
                p = (np.array([cx + 0.5, cy]) + 0.5 * np.array([gx, gy])) * L0
                x.append(p), a.append(0.25 * L0 * L0), s.append([p[0], 0.0]), n.append([0.0, 1.0])
    # the disk: annular sectors, one point each at mid radius and mid angle (area rho dr dtheta)
    dr = RADIUS / 3
    for ring, count in enumerate((6, 12, 18)):
        rho = (ring + 0.5) * dr
        for t in range(count):
            th = (t + 0.5 + 0.3 * ring) * 2.0 * np.pi / count
            e = np.array([np.cos(th), np.sin(th)])
            x.append(CENTRE + rho * e), a.append(rho * dr * 2.0 * np.pi / count)
            s.append(CENTRE + RADIUS * e), n.append(e)
    # the lid: one row of l0 cells over y = LID, one point each
    for cx in cols:
        p = np.array([(cx + 0.5) * L0, LID + 0.5 * L0])
        x.append(p), a.append(L0 * L0), s.append([p[0], LID]), n.append([0.0, -1.0])
    x, a, s, n = (np.array(v, dtype=np.float64) for v in (x, a, s, n))
    return x, a, s, n, 2.0 * s - x


class Scene:
    def __init__(self, kernel, periodic, seed):
        rng = np.random.default_rng(seed)
        self.kind = KERNEL_IDS[kernel]
        self.h = smoothing_length(self.kind, R_E)
        self.L = WIDTH * L0
        self.periodic = periodic
        self.box = Box(np.zeros(2), np.array([self.L, 1.0]), np.array([periodic, False]))
        ix, iy = np.meshgrid(np.arange(WIDTH), np.arange(DEPTH))
        x = (np.column_stack([ix.ravel(), iy.ravel()]) + 0.5) * L0
        x = x[np.hypot(*(x - CENTRE).T) > RADIUS + 0.5 * L0]
        x = x + 0.2 * L0 * (2.0 * rng.random(x.shape) - 1.0)
        self.x = x
        n = self.n = len(x)
        self.m = RHO0 * L0**2 * (1.0 + 0.1 * (2.0 * rng.random(n) - 1.0))
        self.rho = RHO0 * (1.0 + 0.05 * (2.0 * rng.random(n) - 1.0))
        self.u = rng.normal(size=(n, 2))
        self.p = 1.0e3 * rng.random(n)
        self.xk, self.area, self.s, self.normal, self.xg = walls(periodic)
        K = self.K = len(self.xk)
        self.uk = rng.normal(size=(K, 2))
        self.pk = 1.0e3 * rng.random(K)
        # the fast chain: cell-list pairs with the cached kernel
        self.fpairs = find_pairs(x, x, R_E, self.h, self.kind, self.box, exclude_self=True)
        self.wpairs = find_pairs(x, self.xk, R_E, self.h, self.kind, self.box)
        self.gpairs = find_pairs(self.xg, x, R_E, self.h, self.kind, self.box)
        # the slow chain: brute-force pairs
        self.fb = self.brute(x, x, exclude_self=True)
        self.wb = self.brute(x, self.xk)
        self.gb = self.brute(self.xg, x)
        assert sum(map(len, self.wb[:n])) > 0 and any(len(r) == 0 for r in self.gb)

    def brute(self, xq, xs, exclude_self=False):
        """Row i: every (j, x_ij, W_ij, W'(r_ij)/r_ij) with r_ij < r_e, nearest periodic image."""
        rows = []
        for i in range(len(xq)):
            row = []
            for j in range(len(xs)):
                if exclude_self and i == j:
                    continue
                dx, dy = xq[i, 0] - xs[j, 0], xq[i, 1] - xs[j, 1]
                if self.periodic:
                    dx -= self.L * round(dx / self.L)
                r = math.hypot(dx, dy)
                if r < R_E:
                    row.append((j, np.array([dx, dy]), w(r, self.h, self.kind), dwdr(r, self.h, self.kind) / r))
            rows.append(row)
        return rows


@pytest.fixture(scope="module", params=[(k, per) for k in KERNEL_IDS for per in (False, True)],
                ids=lambda p: f"{p[0]}-{'periodic' if p[1] else 'open'}")
def sc(request):
    kernel, periodic = request.param
    return Scene(kernel, periodic, seed=len(kernel) + 10 * periodic)


def test_pairs_match_brute_force(sc):
    """find_pairs vs brute force: the same (i, j) sets, and x_ij, W, f to 1e-12 relative."""
    for fast, slow in ((sc.fpairs, sc.fb), (sc.wpairs, sc.wb), (sc.gpairs, sc.gb)):
        assert np.array_equal(fast.count, [len(r) for r in slow])
        for i, row in enumerate(slow):
            seg = slice(fast.start[i], fast.start[i + 1])
            order = np.argsort(fast.j[seg])
            assert np.array_equal(fast.j[seg][order], [p[0] for p in row])
            if row:
                close(fast.x_ij[seg][order], np.array([p[1] for p in row]))
                close(fast.w[seg][order], np.array([p[2] for p in row]))
                close(fast.f[seg][order], np.array([p[3] for p in row]))


# -- 1. the wall parts of the sums (18)-(22) and their reactions (42)-(43) ------------------
def test_volume_sum_twin(sc):
    """walls.operators.volume_sum (18) against sum_k w_k W_ik by a double loop, 1e-12 relative."""
    slow = np.zeros(sc.n)
    for i, row in enumerate(sc.wb):
        for k, _, W, _ in row:
            slow[i] += sc.area[k] * W
    q = sc.wpairs
    close(wop.volume_sum(q.start, q.j, q.w, sc.area), slow)


def test_wall_divergence_twin(sc):
    """walls.operators.divergence (22) against sum_k w_k (u_k - u_i) . x_ik f_ik, 1e-12 relative."""
    slow = np.zeros(sc.n)
    for i, row in enumerate(sc.wb):
        for k, xik, _, F in row:
            slow[i] += sc.area[k] * np.dot(sc.uk[k] - sc.u[i], xik * F)
    q = sc.wpairs
    close(wop.divergence(q.start, q.j, q.sep, q.f, sc.area, sc.uk, sc.u), slow)


def slow_wall_force(sc, part):
    """Per particle acceleration and per point reaction -sum_i m_i a_ik of (21) or (19)."""
    nu = 1.3e-3
    acc = np.zeros((sc.n, 2))
    reaction = np.zeros((sc.K, 2))
    for i, row in enumerate(sc.wb):
        for k, xik, _, F in row:
            if part == "viscous":
                a = 2.0 * nu * sc.area[k] * (sc.u[i] - sc.uk[k]) * F
            else:
                a = -(1.0 / sc.rho[i]) * sc.area[k] * (sc.pk[k] + sc.p[i]) * xik * F
            acc[i] += a
            reaction[k] -= sc.m[i] * a
    return nu, acc, reaction


def fast_wall_force(sc, part, nu, before):
    q = sc.wpairs
    reaction = before.copy()
    if part == "viscous":
        acc = wop.viscous(q.start, q.j, q.f, sc.area, sc.uk, sc.u, sc.m, nu, reaction)
    else:
        acc = wop.pressure(q.start, q.j, q.sep, q.f, sc.area, sc.pk, sc.p, sc.rho, sc.m, reaction)
    return acc, reaction - before


@pytest.mark.parametrize("part", ["viscous", "pressure"])
def test_wall_force_twin(sc, part):
    """viscous (21)/(41) and pressure (19)/(20): accelerations and reactions added to a non-zero array vs a double loop, 1e-12 relative."""
    nu, acc, reaction = slow_wall_force(sc, part)
    # reaction is added to: start from values of the reactions' size
    before = np.abs(reaction).max() * np.random.default_rng(1).normal(size=(sc.K, 2))
    fast_acc, added = fast_wall_force(sc, part, nu, before)
    close(fast_acc, acc)
    close(added, reaction)
    reached = {k for row in sc.wb for k, _, _, _ in row}
    far = np.array([k not in reached for k in range(sc.K)])
    assert far.any() and np.all(added[far] == 0.0)


@pytest.mark.parametrize("part", ["viscous", "pressure"])
def test_wall_reactions_balance(sc, part):
    """(42)-(43): sum_k reaction_k = -sum_i m_i a_i of the wall part, to 1e-12 of sum |m_i a_i|."""
    nu = 1.3e-3
    fast_acc, added = fast_wall_force(sc, part, nu, np.zeros((sc.K, 2)))
    force = sc.m[:, None] * fast_acc
    assert np.abs(added.sum(axis=0) + force.sum(axis=0)).max() <= 1e-12 * np.abs(force).sum()


# -- 2. the ghosts' interpolation (23)-(24) --------------------------------------------------
def vol(sc):
    return sc.m / sc.rho


def test_shepard_rows_sum_to_one(sc):
    """Shepard rows with fluid in reach sum to 1 (1e-14 absolute); rows without fluid stay empty."""
    G, linear = ghosts.interpolation(sc.gpairs, sc.n, vol(sc), np.zeros(sc.K), ghosts.SHEPARD, 0.0)
    reach = np.array([len(r) > 0 for r in sc.gb])
    assert reach.any() and (~reach).any() and not linear.any()
    rows = np.asarray(G.sum(axis=1)).ravel()
    np.testing.assert_allclose(rows[reach], 1.0, rtol=0, atol=1e-14)
    assert np.all(np.diff(G.indptr)[~reach] == 0)


def test_shepard_weights_twin(sc):
    """Shepard G_kj = V_j W_kj / sum_j V_j W_kj against the direct sum, 1e-12 relative."""
    V = vol(sc)
    slow = np.zeros((sc.K, sc.n))
    for k, row in enumerate(sc.gb):
        total = sum(V[j] * W for j, _, W, _ in row)
        for j, _, W, _ in row:
            slow[k, j] = V[j] * W / total
    G, _ = ghosts.interpolation(sc.gpairs, sc.n, V, np.zeros(sc.K), ghosts.SHEPARD, 0.0)
    close(G.toarray(), slow)


def well_posed(sc):
    """Ghosts whose support holds at least 6 fluid particles (a linear fit is determined)."""
    return np.array([len(r) >= 6 for r in sc.gb])


def test_mls_reproduces_linear_field(sc):
    """Pure MLS gives a + b.x at the ghost and at s = x_g + at to 1e-11 of max |phi|; a constant to 1e-11 times the row's sum |G_kj|."""
    a, b = 1.7, np.array([0.9, -2.3]) / L0
    phi = a + sc.x @ b  # not periodic: rows reaching across the periodic seam are left out
    seam = np.array([any(abs(sc.xg[k, 0] - sc.x[j, 0] - xij[0]) > 0.5 * sc.L for j, xij, _, _ in r)
                     for k, r in enumerate(sc.gb)])
    good = well_posed(sc) & ~seam
    assert good.sum() >= 20
    V = vol(sc)
    for at in (None, sc.s - sc.xg):
        G, linear = ghosts.interpolation(sc.gpairs, sc.n, V, np.zeros(sc.K), ghosts.MLS, 0.0, at=at)
        assert linear[good].all()
        target = sc.xg if at is None else sc.s
        close((G @ phi)[good], a + target[good] @ b, rtol=1e-11)
        # empty rows stay empty under MLS too
        assert np.all(np.diff(G.indptr)[[len(r) == 0 for r in sc.gb]] == 0)
    # a constant is exact on every row with fluid, Shepard or linear, to round-off that grows
    # with the row's sum of |weights| (up to ~100 on the few-particle rows at the floor's ends)
    G, _ = ghosts.interpolation(sc.gpairs, sc.n, V, np.zeros(sc.K), ghosts.MLS, 0.0, at=sc.s - sc.xg)
    reach = np.diff(G.indptr) > 0
    gain = np.asarray(abs(G).sum(axis=1)).ravel()
    assert np.all(np.abs(G @ np.ones(sc.n) - 1.0)[reach] <= 1e-11 * gain[reach])


def slow_rows(sc, mode, beta, kernel_sum, at, gain, spread):
    """G from the docstring of ghosts._weights, the fit by solving its moment matrix directly."""
    V = vol(sc)
    G = np.zeros((sc.K, sc.n))
    lams = np.zeros(sc.K)
    for k, row in enumerate(sc.gb):
        if not row:
            continue
        total = sum(V[j] * W for j, _, W, _ in row)
        shepard = {j: V[j] * W / total for j, _, W, _ in row}
        lam = 0.0
        if mode == ghosts.MLS or (mode == ghosts.HYBRID and kernel_sum[k] >= beta):
            M = np.zeros((3, 3))
            for j, xij, W, _ in row:
                P = np.array([1.0, -xij[0], -xij[1]])  # [1, x_j - x_g]
                M += V[j] * W * np.outer(P, P)
            # the kernel's test of a well-posed fit (not in the docstring): det M > 1e-6 M00 M11 M22
            if np.linalg.det(M) > 1e-6 * M[0, 0] * M[1, 1] * M[2, 2]:
                c = np.linalg.solve(M, np.array([1.0, at[k, 0], at[k, 1]]))
                mls = {j: V[j] * W * (c[0] - c[1] * xij[0] - c[2] * xij[1]) for j, xij, W, _ in row}
                g = sum(abs(v) for v in mls.values())
                lam = 1.0 if g <= gain[0] else min(max((gain[1] - g) / (gain[1] - gain[0]), 0.0), 1.0)
                if spread[1] > 0.0:
                    nk = sc.normal[k]
                    dn = np.array([-np.dot(nk, xij) for _, xij, _, _ in row])
                    vw = np.array([V[j] * W for j, _, W, _ in row])
                    mean = np.sum(vw * dn) / np.sum(vw)
                    std = math.sqrt(max(np.sum(vw * (dn - mean) ** 2) / np.sum(vw), 0.0))
                    lam = min(lam, min(max((std - spread[0]) / (spread[1] - spread[0]), 0.0), 1.0))
        for j, _, _, _ in row:
            G[k, j] = (lam * mls[j] if lam > 0.0 else 0.0) + (1.0 - lam) * shepard[j]
        lams[k] = lam
    return G, lams


@pytest.mark.parametrize("case", ["mls", "mls-guarded", "hybrid"])
def test_mls_weights_twin(sc, case):
    """MLS/hybrid rows (fit at s, gain blend, spread guard) vs a 3x3 moment solve per ghost: 1e-9 of max |G_kj|; linear flags equal."""
    V = vol(sc)
    kernel_sum = np.array([sum(V[j] * W for j, _, W, _ in r) for r in sc.gb])
    at = sc.s - sc.xg
    beta, gain, spread = 0.0, (np.inf, np.inf), (0.0, 0.0)
    if case == "mls-guarded":
        gain, spread = (1.8, 3.0), (0.4 * L0, 0.6 * L0)
    if case == "hybrid":
        beta = float(np.median(kernel_sum[kernel_sum > 0]))
    mode = ghosts.HYBRID if case == "hybrid" else ghosts.MLS
    slow, lam = slow_rows(sc, mode, beta, kernel_sum, at, gain, spread)
    G, linear = ghosts.interpolation(sc.gpairs, sc.n, V, kernel_sum, mode, beta, at=at, gain=gain,
                                     normal=sc.normal, spread=spread)
    close(G.toarray(), slow, rtol=1e-9)
    np.testing.assert_array_equal(linear, lam > 0.0)
    reach = kernel_sum > 0
    assert (lam[reach] == 1.0).any()
    if case != "mls":
        assert (lam[reach] == 0.0).any()  # Shepard rows too
    if case == "mls-guarded":
        assert ((lam > 0.0) & (lam < 1.0)).any()  # the blend is exercised


# -- 3. the mirror (27)-(30) -----------------------------------------------------------------
@pytest.fixture(scope="module")
def mirror_case():
    rng = np.random.default_rng(3)
    K = 40
    th = rng.random(K) * 2.0 * np.pi
    n = np.column_stack([np.cos(th), np.sin(th)])
    u_g, v = rng.normal(size=(K, 2)), rng.normal(size=(K, 2))
    no_slip = rng.random(K) < 0.5
    assert no_slip.any() and (~no_slip).any()
    return u_g, v, n, no_slip, conditions.mirror(u_g, v, n, no_slip)


def test_mirror_twin(mirror_case):
    """mirror vs u_k = v + M (u_g - v) per point, M = I - 2 n n^T (slip) or R = -I (no slip): 1e-14 of max |u_k|."""
    u_g, v, n, no_slip, fast = mirror_case
    slow = np.empty_like(u_g)
    for k in range(len(u_g)):
        T = -np.eye(2) if no_slip[k] else np.eye(2) - 2.0 * np.outer(n[k], n[k])
        slow[k] = v[k] + T @ (u_g[k] - v[k])
    close(fast, slow, rtol=1e-14)


def test_mirror_properties(mirror_case):
    """Slip keeps t.(u - v) and flips n.(u - v), no slip flips both; (u_g + u_k)/2 = v where constrained: 1e-14 absolute."""
    u_g, v, n, no_slip, u_k = mirror_case

    def dot(a, b):
        return np.sum(a * b, axis=1)

    t = np.column_stack([-n[:, 1], n[:, 0]])
    rel_g, rel_k = u_g - v, u_k - v
    tol = {"rtol": 0, "atol": 1e-14}
    s, ns = ~no_slip, no_slip
    np.testing.assert_allclose(dot(rel_k, t)[s], dot(rel_g, t)[s], **tol)
    np.testing.assert_allclose(dot(rel_k, n)[s], -dot(rel_g, n)[s], **tol)
    np.testing.assert_allclose(rel_k[ns], -rel_g[ns], **tol)
    mean = 0.5 * (u_g + u_k)
    np.testing.assert_allclose(dot(mean, n)[s], dot(v, n)[s], **tol)
    np.testing.assert_allclose(mean[ns], v[ns], **tol)


# -- 4. shifting's concentration gradient ----------------------------------------------------
def test_concentration_gradient_twin(sc):
    """concentration_gradient, fluid and wall (m -> w_k, rho -> 1) pairs, vs a double loop of its formula: 1e-12 relative."""
    w_l0 = w(L0, sc.h, sc.kind)
    R, N = shifting.R_TENSILE, shifting.N_TENSILE
    for pairs, rows, m, rho in ((sc.fpairs, sc.fb, sc.m, sc.rho), (sc.wpairs, sc.wb, sc.area, np.ones(sc.K))):
        slow = np.zeros((sc.n, 2))
        for i, row in enumerate(rows):
            for j, xij, W, F in row:
                slow[i] += m[j] / rho[j] * (1.0 + R * (W / w_l0) ** N) * xij * F
        fast = shifting.concentration_gradient(pairs.start, pairs.j, pairs.sep, pairs.w, pairs.f, m, rho, w_l0)
        close(fast, slow)


# -- 5. the fluid operators tests/test_operators.py has no twin for --------------------------
def test_pressure_acceleration_difference_twin(sc):
    """pressure_acceleration_difference vs -1/rho_i sum_j (m_j/rho_j) (p_j - p_i) x_ij f_ij by a double loop: 1e-12 relative."""
    slow = np.zeros((sc.n, 2))
    for i, row in enumerate(sc.fb):
        for j, xij, _, F in row:
            slow[i] -= sc.m[j] / sc.rho[j] * (sc.p[j] - sc.p[i]) * xij * F / sc.rho[i]
    q = sc.fpairs
    close(op.pressure_acceleration_difference(q.start, q.j, q.sep, q.f, sc.m, sc.rho, sc.p), slow)


def test_coefficient_sum_twin(sc):
    """coefficient_sum, fluid (m_j) and wall (w_k) pairs, vs -sum_j m_j f_ij by a double loop: 1e-12 relative."""
    for pairs, rows, m in ((sc.fpairs, sc.fb, sc.m), (sc.wpairs, sc.wb, sc.area)):
        slow = np.zeros(sc.n)
        for i, row in enumerate(rows):
            for j, _, _, F in row:
                slow[i] -= m[j] * F
        close(op.coefficient_sum(pairs.start, pairs.j, pairs.f, m), slow)


def test_kernel_gradient_sum_twin(sc):
    """kernel_gradient_sum, fluid (V = m/rho) and wall (V = w_k) pairs, vs sum_j V_j x_ij f_ij by a double loop: 1e-12 relative."""
    for pairs, rows, V in ((sc.fpairs, sc.fb, vol(sc)), (sc.wpairs, sc.wb, sc.area)):
        slow = np.zeros((sc.n, 2))
        for i, row in enumerate(rows):
            for j, xij, _, F in row:
                slow[i] += V[j] * xij * F
        close(op.kernel_gradient_sum(pairs.start, pairs.j, pairs.sep, pairs.f, V), slow)
