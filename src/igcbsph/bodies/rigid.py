"""Rigid bodies made of cells, moved by the fluid's reactions (paper sec. 4)."""

from dataclasses import dataclass

import numpy as np

from ..walls.motion import RigidState
from ..walls.quadrature import centroid, integration_points


@dataclass
class MassProperties:
    area: float
    centroid: np.ndarray
    inertia: float  # about the centroid, per unit depth [kg m^2 / m]


def mass_properties(mesh, n_ip, density) -> MassProperties:
    """(33)-(35) A = sum w_cm, x_G = sum x_cm w_cm / A, I = rho_r sum |x_cm - x_G|^2 w_cm."""
    ip = integration_points(mesh.points, mesh.cells, mesh.cell_type, n_ip)
    area = float(ip.w.sum())
    xg = centroid(ip)  # (34) with the 1/A the paper omits
    inertia = float(density * np.sum(np.sum((ip.x - xg) ** 2, axis=1) * ip.w))
    return MassProperties(area, xg, inertia)


@dataclass
class Body:
    """A rigid body: its part of the boundary, its mass properties, and the degrees of freedom
    the case leaves free. Its rigid state (displacement c of the centroid, angle, velocities,
    accelerations) is its part's, one object: state is the Part's RigidState."""

    name: str
    part: int  # index of its Part in the Boundary
    density: float
    props: MassProperties
    free: np.ndarray  # (3,) bool: x, y, theta left free by the case
    symplectic: bool
    state: RigidState  # the same object as its Part's state
    prescribed: bool = False  # moved by its [body.motion], not by the fluid
    release: float = 0.0  # held fixed before this time while the fluid settles around it [s]

    def __post_init__(self):
        self.active = self.free.copy()  # the degrees of freedom free now (none before release)

    def hold(self, t):
        """Free the case's degrees of freedom from the release time on; before it none."""
        self.active = self.free & (t >= self.release * (1 - 1e-12))

    @property
    def mass(self):
        return self.density * self.props.area

    @property
    def x(self):
        """The centroid's position."""
        return self.props.centroid + self.state.c

    @property
    def theta(self):
        return self.state.theta

    @property
    def v(self):
        return self.state.v

    @property
    def omega(self):
        return self.state.omega

    def advance(self, force, moment, g, dt):
        """(31)-(32) by Euler's method: rho_r A dv/dt = F + rho_r A g, I dw/dt = M.

        Explicit Euler (the paper's) moves with the old velocity; the symplectic variant with
        the new one. Held degrees of freedom keep zero velocity and acceleration.
        """
        s = self.state
        a = (np.asarray(force) + self.mass * np.asarray(g)) / self.mass
        alpha = moment / self.props.inertia
        a = np.where(self.active[:2], a, 0.0)
        alpha = alpha if self.active[2] else 0.0
        v_new = s.v + dt * a
        omega_new = s.omega + dt * alpha
        v_move, omega_move = (v_new, omega_new) if self.symplectic else (s.v, s.omega)
        s.c = s.c + dt * v_move
        s.theta = s.theta + dt * omega_move
        s.v, s.omega, s.a, s.alpha = v_new, omega_new, a, alpha
