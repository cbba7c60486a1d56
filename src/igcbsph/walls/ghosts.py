"""Values at ghost points from the fluid around them (23)-(24): Shepard or linear MLS weights.

G is a sparse (K x N) matrix: phi_g = G phi over the fluid particles. A ghost whose support
holds no fluid particle has an empty row: p_g = 0 and u_g = v_wall there.
"""

import numba
import numpy as np

from ..fluid.indexing import U
from ..fluid.neighbours import separation

SHEPARD, MLS, HYBRID = 0, 1, 2
GHOST_IDS = {"shepard": SHEPARD, "mls": MLS, "hybrid": HYBRID}


@numba.njit(cache=True, parallel=True)
def _weights(start, j, sep, w, vol, kernel_sum, mode, beta, at, gain_lo, gain_hi, normal, spread_lo, spread_hi):
    """Row k: Shepard V_j W_gj / sum V W, or MLS V_j W_gj [1, o_k].M^-1 [1, x_j - x_g]: the linear
    fit about the ghost evaluated at the ghost plus o_k = at[k] (at: zeros for the ghost itself).
    An MLS row whose weights' magnitudes sum to g > gain_lo (it would amplify noise in the data
    g times) is blended toward the Shepard row, linearly in g, and is the Shepard row from gain_hi.
    So is a row whose support's spread along the wall normal (the weighted standard deviation of
    n . (x_j - x_g)) falls from spread_hi to spread_lo: a support thin across the wall (a film)
    leaves the fit's slope toward the ghost to its noise."""
    n = len(start) - 1
    data = np.zeros(len(j))
    linear = np.zeros(n, dtype=np.bool_)
    xq, xs, image, shifts = sep
    for k in numba.prange(n):
        a, b = start[k], start[k + 1]
        if b == a:
            continue
        lam = 0.0  # the MLS row's share: 1 MLS, 0 Shepard
        use_mls = mode == MLS or (mode == HYBRID and kernel_sum[k] >= beta)
        if use_mls:
            # moment matrix of P = [1, dx, dy], dx = x_j - x_g = -x_ij
            m00 = m01 = m02 = m11 = m12 = m22 = 0.0
            for p in range(a, b):
                vw = vol[j[p]] * w[p]
                ex, ey = separation(xq, xs, image, shifts, p, k, U(j[p]))
                dx, dy = -ex, -ey
                m00 += vw
                m01 += vw * dx
                m02 += vw * dy
                m11 += vw * dx * dx
                m12 += vw * dx * dy
                m22 += vw * dy * dy
            # adj(M) [1, o]: M symmetric; its first row alone is the value at the ghost
            a00 = m11 * m22 - m12 * m12
            a01 = m02 * m12 - m01 * m22
            a02 = m01 * m12 - m02 * m11
            a11 = m00 * m22 - m02 * m02
            a12 = m01 * m02 - m00 * m12
            a22 = m00 * m11 - m01 * m01
            ox, oy = at[k, 0], at[k, 1]
            c0 = a00 + a01 * ox + a02 * oy
            c1 = a01 + a11 * ox + a12 * oy
            c2 = a02 + a12 * ox + a22 * oy
            det = m00 * a00 + m01 * a01 + m02 * a02
            scale = m00 * m11 * m22
            if scale > 0.0 and det > 1e-6 * scale:
                gain = 0.0
                for p in range(a, b):
                    ex, ey = separation(xq, xs, image, shifts, p, k, U(j[p]))
                    data[p] = vol[j[p]] * w[p] * (c0 - c1 * ex - c2 * ey) / det
                    gain += abs(data[p])
                lam = 1.0 if gain <= gain_lo else max((gain_hi - gain) / (gain_hi - gain_lo), 0.0)
                if spread_hi > 0.0:
                    nx, ny = normal[k, 0], normal[k, 1]
                    mean_n = (nx * m01 + ny * m02) / m00
                    var_n = (nx * nx * m11 + 2.0 * nx * ny * m12 + ny * ny * m22) / m00 - mean_n * mean_n
                    spread = np.sqrt(max(var_n, 0.0))
                    if spread < spread_hi:
                        lam = min(lam, max((spread - spread_lo) / (spread_hi - spread_lo), 0.0))
                linear[k] = lam > 0.0
                if lam == 1.0:
                    continue
        total = 0.0
        for p in range(a, b):
            total += vol[j[p]] * w[p]
        if total > 0.0:
            for p in range(a, b):
                data[p] = lam * data[p] + (1.0 - lam) * vol[j[p]] * w[p] / total
    return data, linear


def interpolation(pairs, n_fluid, vol, kernel_sum, mode, beta, at=None, gain=(np.inf, np.inf), normal=None, spread=(0.0, 0.0)):
    """G (K x N, CSR) from the ghost-to-fluid pairs; vol = m/rho of the fluid particles.

    at (K x 2): evaluate each row's linear fit that far from its ghost (Shepard rows: at the
    ghost); None: at the ghost. gain: (lo, hi), where an MLS row's sum of |weights| starts to be
    blended toward Shepard and where it is Shepard. normal (K x 2), spread: (lo, hi), where an MLS
    row's spread along its normal (a length) makes it Shepard and from where it is untouched;
    (0, 0): no such guard.
    """
    K = len(pairs.start) - 1
    at = np.zeros((K, 2)) if at is None else np.ascontiguousarray(at, dtype=np.float64)
    normal = np.zeros((K, 2)) if normal is None else np.ascontiguousarray(normal, dtype=np.float64)
    lo, hi = float(spread[0]), float(spread[1])
    data, linear = _weights(pairs.start, pairs.j, pairs.sep, pairs.w, vol, kernel_sum, mode, beta, at, float(gain[0]), float(gain[1]) + 1e-12, normal, lo, max(hi, lo + 1e-12) if hi > 0 else 0.0)
    G = pairs.matrix(data, n_fluid)
    return G, linear
