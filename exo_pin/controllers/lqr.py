"""Linear-quadratic regulation about the reference (``lqr``; the paper's ref [50]).

Design (python-control ``lqr``) on the leg linearised at a posture q0 (default: standing,
q = 0): ``M0 dq'' + dG/dq(q0) dq = dtau``, state x = (q - q_d, qd - qd_d). The control is the
reference's quasi-static torque plus state feedback,

.. math::  \\tau = G(q_d) + \\hat\\tau_f(\\dot q_d) - K x

A linear design has no model of the inertial and Coriolis torques along the motion; the state
feedback carries them as tracking error (the paper's LQR row is its largest).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..dynamics import mass_matrix
from ..errors import ExoPinError
from ..friction import StribeckFriction
from ..model import Robot
from .base import Controller, Reference, Vector

__all__ = ["LQR", "linearization"]


def linearization(robot: Robot, q0: Vector | None = None) -> tuple[Vector, Vector]:
    """(A, B) of the leg linearised at rest at ``q0`` (state (q, qd), input tau).

    Parameters
    ----------
    robot : Robot
        The model.
    q0 : ndarray, shape (nv,), optional
        The linearisation posture, rad; default zero (standing).

    Returns
    -------
    A : ndarray, shape (2 nv, 2 nv)
    B : ndarray, shape (2 nv, nv)
    """
    n = robot.nv
    q0 = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float)
    data = robot.model.createData()
    M0 = mass_matrix(robot.model, data, q0)
    dG = pin.computeGeneralizedGravityDerivatives(robot.model, data, q0)
    Minv = np.linalg.inv(M0)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ dG, np.zeros((n, n))]])
    B = np.vstack([np.zeros((n, n)), Minv])
    return A, B


class LQR(Controller):
    """LQR state feedback designed on :func:`linearization` with weights ``Q``, ``R``.

    Parameters
    ----------
    robot : Robot
        The controller's model of the plant.
    Q : array_like, optional
        2n x 2n state weight, or a 2n vector of its diagonal; default diag(1e6, 1e2) per joint.
    R : array_like, optional
        n x n input weight or its diagonal; default identity.
    q0 : ndarray, shape (nv,), optional
        Linearisation posture, rad; default standing.
    compensate_friction : bool, optional
        Add the model's friction at the desired velocity to the feedforward.
    feedforward : {"inertial", "gravity"}, optional
        ``inertial`` (default: M0 qdd_d + G(q_d) + friction) or ``gravity`` (G(q_d) + friction only).

    Raises
    ------
    ExoPinError
        An unknown feedforward, or weights of the wrong shape.
    """

    name = "lqr"

    def __init__(self, robot: Robot, Q=None, R=None, q0: Vector | None = None,
                 compensate_friction: bool = True, feedforward: str = "inertial") -> None:
        import control

        super().__init__()
        n = robot.nv
        if feedforward not in ("inertial", "gravity"):
            raise ExoPinError(f"feedforward: expected inertial or gravity, got {feedforward!r}")
        Q = np.concatenate([np.full(n, 1e6), np.full(n, 1e2)]) if Q is None else np.asarray(Q, dtype=float)
        R = np.ones(n) if R is None else np.asarray(R, dtype=float)
        Q = np.diag(Q) if Q.ndim == 1 else Q
        R = np.diag(R) if R.ndim == 1 else R
        if Q.shape != (2 * n, 2 * n) or R.shape != (n, n):
            raise ExoPinError(f"Q, R: expected {2 * n}x{2 * n} and {n}x{n}, got {Q.shape} and {R.shape}")
        self.A, self.B = linearization(robot, q0)
        K, _, _ = control.lqr(self.A, self.B, Q, R)
        self.K = np.asarray(K)
        self.Kq, self.Kv = self.K[:, :n].copy(), self.K[:, n:].copy()
        self.model, self.data = robot.model, robot.model.createData()
        self.friction: StribeckFriction | None = robot.friction if compensate_friction else None
        q_lin = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float)
        self.M0 = mass_matrix(self.model, self.data, q_lin) if feedforward == "inertial" else None

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        ff = pin.computeGeneralizedGravity(self.model, self.data, ref.q).copy()
        if self.M0 is not None:
            ff += self.M0 @ ref.qdd
        if self.friction is not None:
            ff += self.friction.torque(ref.qd)
        fb = self.Kq @ (ref.q - q) + self.Kv @ (ref.qd - v)
        self.last_split = (ff, fb)
        return ff + fb

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        return -self.Kq, -self.Kv
