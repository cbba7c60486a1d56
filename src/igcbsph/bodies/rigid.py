"""Rigid bodies made of cells, moved by the fluid's reactions (paper sec. 4)."""

from dataclasses import dataclass

import numpy as np

from ..walls.motion import RigidState
from ..walls.quadrature import integration_points


@dataclass
class MassProperties:
    area: float
    centroid: np.ndarray
    inertia: float  # about the centroid, per unit depth [kg m^2 / m]


def mass_properties(mesh, n_ip, density) -> MassProperties:
    """(33)-(35) A = sum w_cm, x_G = sum x_cm w_cm / A, I = rho_r sum |x_cm - x_G|^2 w_cm."""
    ip = integration_points(mesh.points, mesh.cells, mesh.cell_type, n_ip)
    area = float(ip.w.sum())
    xg = (ip.x * ip.w[:, None]).sum(axis=0) / area  # (34) with the 1/A the seed omits
    inertia = float(density * np.sum(np.sum((ip.x - xg) ** 2, axis=1) * ip.w))
    return MassProperties(area, xg, inertia)


@dataclass
class Body:
    """Dynamic state of a free body: centroid x, angle theta, velocities, last accelerations."""

    name: str
    part: int  # index of its Part in the Boundary
    density: float
    props: MassProperties
    free: np.ndarray  # (3,) bool: x, y, theta free to move
    symplectic: bool
    x: np.ndarray
    theta: float = 0.0
    v: np.ndarray = None
    omega: float = 0.0
    a: np.ndarray = None
    alpha: float = 0.0
    prescribed: bool = False  # moved by its [body.motion], not by the fluid
    release: float = 0.0  # held fixed before this time while the fluid settles around it [s]

    def __post_init__(self):
        self.v = np.zeros(2) if self.v is None else np.asarray(self.v, dtype=np.float64)
        self.a = np.zeros(2) if self.a is None else self.a
        self.dofs = self.free.copy()  # the degrees of freedom the case leaves free

    def hold(self, t):
        """Free the case's degrees of freedom from the release time on; before it none."""
        self.free = self.dofs & (t >= self.release * (1 - 1e-12))

    @property
    def mass(self):
        return self.density * self.props.area

    def rigid_state(self) -> RigidState:
        return RigidState(self.x - self.props.centroid, self.theta, self.v.copy(), self.omega, self.a.copy(), self.alpha)

    def advance(self, force, moment, g, dt):
        """(31)-(32) by Euler's method: rho_r A dv/dt = F + rho_r A g, I dw/dt = M.

        Explicit Euler (the paper's) moves with the old velocity; the symplectic variant with
        the new one. Held degrees of freedom keep zero velocity and acceleration.
        """
        a = (np.asarray(force) + self.mass * np.asarray(g)) / self.mass
        alpha = moment / self.props.inertia
        a = np.where(self.free[:2], a, 0.0)
        alpha = alpha if self.free[2] else 0.0
        v_new = self.v + dt * a
        omega_new = self.omega + dt * alpha
        v_move, omega_move = (v_new, omega_new) if self.symplectic else (self.v, self.omega)
        self.x = self.x + dt * v_move
        self.theta = self.theta + dt * omega_move
        self.v, self.omega, self.a, self.alpha = v_new, omega_new, a, alpha
