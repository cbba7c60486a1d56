"""Rigid motion of a wall or body: placement, and velocity and acceleration of its points."""

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class RigidState:
    """Displacement c of the reference point, rotation theta about it, and their rates.

    A point X of the reference configuration is at ref0 + c + R(theta) (X - ref0).
    """

    c: np.ndarray  # (2,)
    theta: float
    v: np.ndarray  # (2,) velocity of the reference point
    omega: float
    a: np.ndarray  # (2,) acceleration of the reference point
    alpha: float  # angular acceleration

    @staticmethod
    def rest():
        return RigidState(np.zeros(2), 0.0, np.zeros(2), 0.0, np.zeros(2), 0.0)

    def assign(self, other: "RigidState"):
        """Take other's values in place (a body and its part share this object)."""
        self.c, self.theta, self.v, self.omega, self.a, self.alpha = other.c, other.theta, other.v, other.omega, other.a, other.alpha


def prescribed(motion, t) -> RigidState:
    """The case file's motion at time t: constant velocity, sinusoids and constant rotation."""
    v0 = np.array(motion.velocity, dtype=np.float64)
    amp = np.array(motion.amplitude, dtype=np.float64)
    wt = 2.0 * math.pi * motion.frequency
    ph = motion.phase
    c = v0 * t + amp * (math.sin(wt * t + ph) - math.sin(ph))
    v = v0 + amp * wt * math.cos(wt * t + ph)
    a = -amp * wt * wt * math.sin(wt * t + ph)
    wr = 2.0 * math.pi * motion.angle_frequency
    theta = motion.omega * t + motion.angle_amplitude * math.sin(wr * t)
    omega = motion.omega + motion.angle_amplitude * wr * math.cos(wr * t)
    alpha = -motion.angle_amplitude * wr * wr * math.sin(wr * t)
    return RigidState(c, theta, v, omega, a, alpha)


def moves(motion) -> bool:
    """Whether a case file's motion displaces or turns its part (a surface velocity does not)."""
    return bool(any(motion.velocity) or any(motion.amplitude) or motion.omega or motion.angle_amplitude)


def rotation(theta):
    ct, st = math.cos(theta), math.sin(theta)
    return np.array([[ct, -st], [st, ct]])


def place(X, ref0, state: RigidState):
    """Current positions of reference points X (n,2)."""
    return ref0 + state.c + (X - ref0) @ rotation(state.theta).T


def tangential(vs, n):
    """The part of a surface velocity vs (2,) along surfaces of unit normals n (m, 2)."""
    return vs - (n @ vs)[:, None] * n


def point_kinematics(x, ref0, state: RigidState):
    """Velocity and acceleration (n,2) of rigid points at current positions x (n,2)."""
    r = x - (ref0 + state.c)
    perp = np.column_stack([-r[:, 1], r[:, 0]])  # e_z x r
    v = state.v + state.omega * perp
    a = state.a + state.alpha * perp - state.omega**2 * r
    return v, a
