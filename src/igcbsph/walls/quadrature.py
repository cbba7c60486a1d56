"""Gauss rules on reference quad4 and tri3 cells, mapped to the real-space integration points (x_cm, w_cm = H_m |J_cm|) of a mesh."""

from dataclasses import dataclass

import numpy as np

_G = 1.0 / np.sqrt(3.0)

# Reference rules: (points xi (n,2), weights H (n,)). quad4 on [-1,1]^2, tri3 on (0,0),(1,0),(0,1).
_RULES = {
    ("quad", 1): (np.array([[0.0, 0.0]]), np.array([4.0])),
    ("quad", 4): (
        np.array([[-_G, -_G], [_G, -_G], [_G, _G], [-_G, _G]]),
        np.ones(4),
    ),
    ("triangle", 1): (np.array([[1.0 / 3.0, 1.0 / 3.0]]), np.array([0.5])),
    ("triangle", 3): (
        np.array([[1.0 / 6.0, 1.0 / 6.0], [2.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 2.0 / 3.0]]),
        np.full(3, 1.0 / 6.0),
    ),
}

# meshio spells the cells "quad"/"triangle", FE texts "quad4"/"tri3": accept both.
_ALIASES = {"quad": "quad", "quad4": "quad", "triangle": "triangle", "tri3": "triangle", "tri": "triangle"}


@dataclass
class IntegrationPoints:
    """Integration points of a mesh: position, represented area and owning cell."""

    x: np.ndarray  # (K,2) float64 real-space position x_cm
    w: np.ndarray  # (K,) float64 weight H_m |J_cm|, the area the point represents
    cell: np.ndarray  # (K,) int64 index of the owning cell


def rule(cell_type, n_points):
    """Reference points xi (n,2) and weights H (n,) of the n_points Gauss rule on cell_type."""
    key = (_ALIASES.get(cell_type), int(n_points))
    if key not in _RULES:
        raise ValueError(
            f"no {n_points}-point rule for cell type {cell_type!r} "
            "(quad: 1 or 4, triangle: 1 or 3)"
        )
    xi, h = _RULES[key]
    return xi.copy(), h.copy()


def shape_functions(cell_type, xi):
    """Shape functions N (n,nv) and their derivatives dN/dxi (n,nv,2) at reference points xi."""
    kind = _ALIASES.get(cell_type)
    s, t = xi[:, 0], xi[:, 1]
    if kind == "quad":
        # Bilinear, nodes counter-clockwise at (-1,-1), (1,-1), (1,1), (-1,1).
        sa = np.array([-1.0, 1.0, 1.0, -1.0])
        ta = np.array([-1.0, -1.0, 1.0, 1.0])
        n = 0.25 * (1 + s[:, None] * sa) * (1 + t[:, None] * ta)
        dn = np.stack(
            [0.25 * sa * (1 + t[:, None] * ta), 0.25 * ta * (1 + s[:, None] * sa)], axis=-1
        )
        return n, dn
    if kind == "triangle":
        n = np.stack([1 - s - t, s, t], axis=1)
        dn = np.broadcast_to(np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]]), (len(s), 3, 2))
        return n, dn.copy()
    raise ValueError(f"unknown cell type {cell_type!r}")


def integration_points(points, cells, cell_type, n_points):
    """Real positions and weights of the Gauss points of every cell, cell-major order."""
    xi, h = rule(cell_type, n_points)
    n, dn = shape_functions(cell_type, xi)
    nodes = np.asarray(points, dtype=np.float64)[np.asarray(cells, dtype=np.int64)]  # (C,nv,2)
    x = np.einsum("mv,cvd->cmd", n, nodes)
    jac = np.einsum("mvk,cvd->cmdk", dn, nodes)  # J[d,k] = dx_d/dxi_k
    det = jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]
    w = np.abs(det) * h[None, :]
    ncell = nodes.shape[0]
    cell = np.repeat(np.arange(ncell, dtype=np.int64), len(h))
    return IntegrationPoints(x=x.reshape(-1, 2), w=w.reshape(-1), cell=cell)


def centroid(ip: IntegrationPoints):
    """(34) the area-weighted centroid sum x_cm w_cm / sum w_cm of a mesh's integration points."""
    return (ip.x * ip.w[:, None]).sum(axis=0) / ip.w.sum()
