"""SPH operators (9)-(13): accuracy on lattices, pairwise antisymmetry, and the slow twins.

Accuracy. On a square lattice every pair sum of the form sum_j m_j f_ij x_ij x_ij^T / rho_i is
-mu I with mu = 1 + (lattice discretisation error), and the divergence of a linear field, the
Laplacian of a quadratic and the symmetric pressure gradient of a linear field all reduce to
exactly mu times the analytic value. mu - 1 was measured (l0 = 0.1, r_e = 3.3 l0): quintic
6.02e-4, Wendland C2 9.29e-3, cubic 1.09e-2. The tolerances below are those with a margin.

On a jittered lattice (+-0.05 l0) these operators are not consistent: the Laplacian (10), (11)
and the symmetric gradient (9) carry a zeroth-order error term sum_j m_j f_ij x_ij (grad a.x_ij)
that does not cancel without lattice symmetry (measured O(1) relative errors: 1.2 for the
quintic Laplacian of a quadratic), so only the difference form (12) of the divergence is checked
there (measured 4.1e-2 relative at +-0.05 l0, quintic).
"""

import numpy as np
import pytest

from igcbsph.fluid import operators as op
from igcbsph.fluid.kernels import KERNEL_IDS, dwdr, smoothing_length, w
from igcbsph.fluid.neighbours import Box, find_pairs
from igcbsph.pressure.assembly import fluid_matrix

L0 = 0.1
RHO0 = 1000.0
R_E = 3.3 * L0
QUINTIC = KERNEL_IDS["quintic"]

# measured |mu - 1| per kernel (see the module docstring), with margin
LATTICE_TOL = {"quintic": 1e-3, "wendland2": 1.5e-2, "cubic": 1.5e-2}


def square_lattice(n, l0=L0, jitter=0.0, seed=0):
    g = (np.arange(n) + 0.5) * l0
    X, Y = np.meshgrid(g, g)
    x = np.column_stack([X.ravel(), Y.ravel()])
    if jitter:
        x = x + jitter * l0 * (2.0 * np.random.default_rng(seed).random(x.shape) - 1.0)
    return x


class Field:
    """Particles with pairs, masses and summation density (13), for one kernel."""

    def __init__(self, x, kind=QUINTIC, box=None, m=None):
        self.x = x
        self.kind = kind
        self.h = smoothing_length(kind, R_E)
        self.pairs = find_pairs(x, x, R_E, self.h, kind, box or Box.open(), exclude_self=True)
        self.m = np.full(len(x), RHO0 * L0 * L0) if m is None else m
        self.w0 = float(w(0.0, self.h, kind))
        q = self.pairs
        self.rho = op.density(q.start, q.j, q.w, self.m, self.w0)

    def interior(self, margin):
        lo, hi = self.x.min(axis=0), self.x.max(axis=0)
        return np.all((self.x > lo + margin) & (self.x < hi - margin), axis=1)

    def div(self, u):
        q = self.pairs
        return op.divergence(q.start, q.j, q.sep, q.f, self.m, self.rho, u)

    def lap_scalar(self, a):
        """(10) as the Poisson system takes it: its fluid matrix is -rho_i lap (pressure.assembly)."""
        A, _ = fluid_matrix(self.pairs, self.m, np.ones(len(self.x), dtype=np.bool_))
        return -(A @ a) / self.rho

    def lap_vector(self, u, rho_pair=RHO0):
        q = self.pairs
        return op.laplacian_vector(q.start, q.j, q.f, self.m, rho_pair, u)

    def pressure_acc(self, p):
        q = self.pairs
        return op.pressure_acceleration(q.start, q.j, q.sep, q.f, self.m, self.rho, p)

    def grad_vector(self, u):
        q = self.pairs
        return op.gradient_vector(q.start, q.j, q.sep, q.f, self.m, self.rho, u)

    def lattice_mu(self, i):
        """mu with sum_j m_j f_ij x_ij x_ij^T / rho_i = -mu I at particle i (checks isotropy)."""
        q = self.pairs
        s = slice(q.start[i], q.start[i + 1])
        M = -np.einsum("p,p,pa,pb->ab", self.m[q.j[s]], q.f[s], q.x_ij[s], q.x_ij[s]) / self.rho[i]
        assert M[0, 1] == pytest.approx(0.0, abs=1e-12)
        assert M[0, 0] == pytest.approx(M[1, 1], rel=1e-12)
        return M[0, 0]


A, B, C, D = 1.3, -0.7, 0.4, 2.1  # u = (a x + b y, c x + d y)


def linear_u(x):
    return np.column_stack([A * x[:, 0] + B * x[:, 1], C * x[:, 0] + D * x[:, 1]])


# -- accuracy on a regular lattice ------------------------------------------------------------
@pytest.fixture(scope="module", params=list(KERNEL_IDS))
def lattice_field(request):
    f = Field(square_lattice(20), KERNEL_IDS[request.param])
    f.name = request.param
    f.inner = f.interior(R_E + 0.2 * L0)  # full kernel support
    # the symmetric gradient (9) also reads rho_j of the neighbours: their supports must be full too
    f.deep = f.interior(2.0 * R_E + 0.2 * L0)
    assert f.deep.sum() >= 25
    f.mu = f.lattice_mu(int(np.flatnonzero(f.inner)[0]))
    return f


def test_lattice_moment_is_close_to_identity(lattice_field):
    f = lattice_field
    assert abs(f.mu - 1.0) < LATTICE_TOL[f.name]


def test_divergence_of_linear_field(lattice_field):
    f = lattice_field
    div = f.div(linear_u(f.x))[f.inner]
    np.testing.assert_allclose(div, f.mu * (A + D), rtol=1e-11)
    np.testing.assert_allclose(div, A + D, rtol=LATTICE_TOL[f.name])


def test_laplacian_of_quadratic(lattice_field):
    f = lattice_field
    p = f.x[:, 0] ** 2 + 2.0 * f.x[:, 1] ** 2
    lap = f.lap_scalar(p)[f.inner]
    np.testing.assert_allclose(lap, 6.0 * f.mu, rtol=1e-9)
    np.testing.assert_allclose(lap, 6.0, rtol=LATTICE_TOL[f.name])


def test_laplacians_of_linear_fields_vanish(lattice_field):
    f = lattice_field
    u = linear_u(f.x)
    scale = np.abs(u).max() / L0**2  # size of one term of the sum
    assert np.abs(f.lap_vector(u)[f.inner]).max() < 1e-12 * scale
    assert np.abs(f.lap_scalar(u[:, 0])[f.inner]).max() < 1e-12 * scale
    # a constant vanishes exactly everywhere, also at the edges
    assert np.abs(f.lap_vector(np.ones_like(u))).max() == 0.0
    assert np.abs(f.div(np.ones_like(u) * 3.0)).max() == 0.0


def test_pressure_acceleration_of_linear_pressure(lattice_field):
    f = lattice_field
    G = np.array([3.0e3, -5.0e3])
    acc = f.pressure_acc(f.x @ G + 2.0e4)[f.deep]
    rho = f.rho[f.deep, None]
    np.testing.assert_allclose(acc, -f.mu * G / rho, rtol=1e-9)
    np.testing.assert_allclose(acc, -G / rho, rtol=LATTICE_TOL[f.name])


def test_gradient_of_linear_field(lattice_field):
    f = lattice_field
    g = f.grad_vector(linear_u(f.x))[f.inner]
    np.testing.assert_allclose(g, np.broadcast_to(f.mu * np.array([[A, B], [C, D]]), g.shape), rtol=1e-9, atol=1e-12)


def test_periodic_lattice_has_no_edges():
    n = 24
    L = n * L0
    box = Box(np.zeros(2), np.array([L, L]), np.array([True, True]))
    f = Field(square_lattice(n), QUINTIC, box)
    np.testing.assert_allclose(f.rho, f.rho[0], rtol=1e-13)  # every particle sees a full lattice
    k = 2.0 * np.pi / L
    p = np.sin(k * f.x[:, 0])
    lap = f.lap_scalar(p)
    # on a symmetric lattice (10) of sin(k x) is exactly sin(k x) 2/rho sum_j m_j f_ij (1 - cos(k x_ij))
    q = f.pairs
    s = slice(q.start[0], q.start[1])
    factor = 2.0 / f.rho[0] * np.sum(f.m[q.j[s]] * q.f[s] * (1.0 - np.cos(k * q.x_ij[s, 0])))
    assert np.abs(lap - factor * p).max() < 1e-12 * np.abs(lap).max()
    # and that is -k^2 to O((k l0)^2): measured 1.05e-2 k^2 at k l0 = 0.26
    assert np.abs(lap + k**2 * p).max() < 0.02 * k**2


# -- jittered lattice: only the difference-form divergence is consistent ----------------------
def test_divergence_on_jittered_lattice():
    f = Field(square_lattice(16, jitter=0.05), QUINTIC)
    inner = f.interior(R_E + 0.3 * L0)
    div = f.div(linear_u(f.x))[inner]
    # measured max relative error 4.1e-2 (quintic, +-0.05 l0)
    np.testing.assert_allclose(div, A + D, rtol=0.08)
    assert np.abs(f.div(np.full_like(f.x, 7.0))).max() == 0.0


# -- pairwise antisymmetry on a free-standing blob --------------------------------------------
@pytest.fixture(scope="module")
def blob():
    x = square_lattice(22, jitter=0.2, seed=3)
    c = x.mean(axis=0)
    x = x[np.hypot(*(x - c).T) < 0.9]  # a round drop with a free surface all round
    rng = np.random.default_rng(11)
    m = RHO0 * L0**2 * (1.0 + 0.1 * (2.0 * rng.random(len(x)) - 1.0))
    f = Field(x, QUINTIC, m=m)
    assert f.rho.min() < 0.7 * RHO0  # really has a free surface
    f.p = 1.0e4 * rng.random(len(x))
    f.u = rng.normal(size=(len(x), 2))
    return f


def test_pressure_forces_sum_to_zero(blob):
    F = blob.m[:, None] * blob.pressure_acc(blob.p)
    assert np.abs(F.sum(axis=0)).max() < 1e-12 * np.abs(F).sum()


def test_viscous_forces_sum_to_zero(blob):
    nu = 1.0e-3
    F = blob.m[:, None] * nu * blob.lap_vector(blob.u)
    assert np.abs(F.sum(axis=0)).max() < 1e-12 * np.abs(F).sum()


def torque(x, F):
    return x[:, 0] * F[:, 1] - x[:, 1] * F[:, 0]


def test_pressure_forces_conserve_angular_momentum(blob):
    # each pair force is along x_ij (a central force), so the torques cancel pair by pair
    F = blob.m[:, None] * blob.pressure_acc(blob.p)
    t = torque(blob.x, F)
    assert abs(t.sum()) < 1e-12 * np.abs(t).sum()


def test_viscous_forces_are_not_central(blob):
    """(11) gives pair forces along u_i - u_j, not along x_ij: angular momentum is NOT conserved.

    The method promises only linear momentum. A rigid rotation u = Omega x (no stress in a real
    fluid) gets a net viscous torque of -2 nu Omega sum_ij m_i m_j/rho0 |f_ij| |x_ij|^2 / 2 (pairs
    counted once): this records the property rather than asserting a conservation it lacks.
    """
    nu, omega = 1.0e-3, 2.0
    u = omega * np.column_stack([-blob.x[:, 1], blob.x[:, 0]])
    F = blob.m[:, None] * nu * blob.lap_vector(u)
    assert np.abs(F.sum(axis=0)).max() < 1e-12 * np.abs(F).sum()  # linear momentum still holds
    q = blob.pairs
    i = np.repeat(np.arange(len(blob.x)), q.count)
    expected = nu * omega * np.sum(blob.m[i] * blob.m[q.j] * 2.0 / RHO0 * q.f * np.sum(q.x_ij**2, axis=1)) / 2.0
    assert expected < 0.0
    assert torque(blob.x, F).sum() == pytest.approx(expected, rel=1e-10)


# -- slow twins: direct double loops over all particles ---------------------------------------
@pytest.fixture(scope="module")
def twin():
    rng = np.random.default_rng(5)
    x = square_lattice(15, jitter=0.3, seed=7)  # 225 particles, edges included
    m = RHO0 * L0**2 * (1.0 + 0.2 * rng.random(len(x)))
    f = Field(x, QUINTIC, m=m)
    n = len(x)
    wv = np.vectorize(lambda r: w(r, f.h, QUINTIC))
    dv = np.vectorize(lambda r: dwdr(r, f.h, QUINTIC))
    f.nbr, f.xij, f.W, f.F = [], [], [], []
    for i in range(n):
        xij = x[i] - x
        r = np.hypot(xij[:, 0], xij[:, 1])
        j = np.flatnonzero((r < R_E) & (np.arange(n) != i))
        f.nbr.append(j)
        f.xij.append(xij[j])
        f.W.append(wv(r[j]))
        f.F.append(dv(r[j]) / r[j])
    f.a = rng.normal(size=n)
    f.p = 1.0e3 * rng.random(n)
    f.u = rng.normal(size=(n, 2))
    return f


def close(fast, slow):
    assert fast.shape == slow.shape
    assert np.abs(fast - slow).max() <= 1e-12 * np.abs(slow).max()


def test_density_twin(twin):
    t = twin
    slow = np.array([t.m[i] * t.w0 + np.sum(t.m[j] * W) for i, (j, W) in enumerate(zip(t.nbr, t.W))])
    close(t.rho, slow)


def test_divergence_twin(twin):
    t = twin
    slow = np.array(
        [np.sum(t.m[j] * F * np.sum((t.u[j] - t.u[i]) * xij, axis=1)) / t.rho[i]
         for i, (j, xij, F) in enumerate(zip(t.nbr, t.xij, t.F))]
    )
    close(t.div(t.u), slow)


def test_laplacian_scalar_twin(twin):
    t = twin
    slow = np.array(
        [2.0 / t.rho[i] * np.sum(t.m[j] * (t.a[i] - t.a[j]) * F) for i, (j, F) in enumerate(zip(t.nbr, t.F))]
    )
    close(t.lap_scalar(t.a), slow)


def test_laplacian_vector_twin(twin):
    t = twin
    rho_pair = 998.0
    slow = np.array(
        [2.0 * np.sum((t.m[j] / rho_pair * F)[:, None] * (t.u[i] - t.u[j]), axis=0)
         for i, (j, F) in enumerate(zip(t.nbr, t.F))]
    )
    close(t.lap_vector(t.u, rho_pair), slow)


def test_pressure_acceleration_twin(twin):
    t = twin
    slow = np.array(
        [-np.sum((t.m[j] * (t.p[j] / t.rho[j] ** 2 + t.p[i] / t.rho[i] ** 2) * F)[:, None] * xij, axis=0)
         for i, (j, xij, F) in enumerate(zip(t.nbr, t.xij, t.F))]
    )
    close(t.pressure_acc(t.p), slow)


def test_gradient_vector_twin(twin):
    t = twin
    slow = np.array(
        [np.einsum("p,pa,pb->ab", t.m[j] * F / t.rho[i], t.u[j] - t.u[i], xij)
         for i, (j, xij, F) in enumerate(zip(t.nbr, t.xij, t.F))]
    )
    close(t.grad_vector(t.u), slow)


def test_any_neighbour_twin(twin):
    t = twin
    flag = np.zeros(len(t.x), dtype=np.bool_)
    flag[[3, 100, 224]] = True
    slow = np.array([flag[i] or flag[j].any() for i, j in enumerate(t.nbr)])
    q = t.pairs
    np.testing.assert_array_equal(op.any_neighbour(q.start, q.j, flag), slow)
