"""Regressor-based adaptive control (``adaptive``; Slotine & Li 1987, the paper's ref [12]).

The rigid-body dynamics are linear in the links' inertial parameters: ``rnea(q, v, a) =
Y(q, v, a) theta + armature * a``, with Y from Pinocchio's ``computeJointTorqueRegressor`` and
theta the 10 dynamic parameters of each link (mass, first moments, rotational inertia). With
e = q_d - q, the reference velocity qd_r = qd_d + Lambda e and acceleration qdd_r = qdd_d +
Lambda de, and s = de + Lambda e,

.. math::

    \\tau = Y(q, \\dot q, \\ddot q_r)\\,\\hat\\theta + J_m \\ddot q_r + \\hat\\tau_f(\\dot q) + K_D s,
    \\qquad \\dot{\\hat\\theta} = \\Gamma\\, Y^T s

Departure from Slotine-Li: their regressor is Y(q, qd, qd_r, qdd_r), with the Coriolis matrix
applied to qd_r; Pinocchio's regressor evaluates C(q, qd) qd instead, which differs by
C(q, qd) s, a term that vanishes on the sliding surface. The motors' armature J_m and the
friction model are taken as known. theta_hat starts at the model's parameters.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..dynamics import mass_matrix
from ..errors import ExoPinError
from ..friction import StribeckFriction
from ..model import Robot
from ..paper import HYBRID_KP, HYBRID_KV
from .base import Controller, Reference, Vector

__all__ = ["Adaptive", "link_parameters"]


def link_parameters(model: pin.Model) -> Vector:
    """The stacked dynamic parameters (10 per link) of ``model``, in the regressor's order."""
    return np.concatenate([model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)])


class Adaptive(Controller):
    """Adaptive computed torque on the model ``robot`` (its parameters are the initial estimate).

    Args:
        lam: Lambda, 1/s, the sliding surface's pole.
        kd: K_D, N m s/rad, the feedback on s.
        gamma: adaptation rate: Gamma = gamma * diag(|theta_0| + 1e-3), so each parameter adapts in
            proportion to its own size (parameters span 1e-4 kg m^2 to 10 kg). With the default 10,
            under a +20 % mass error on the simultaneous movement at 100 deg/s, the maximum error over
            the last third falls from 0.108 deg (gamma = 0) to 0.007 deg (1: 0.029; 100: 0.0014).
    """

    name = "adaptive"

    def __init__(self, robot: Robot, lam: float | Vector = HYBRID_KP / HYBRID_KV, kd: float | Vector = HYBRID_KV,
                 gamma: float = 10.0, compensate_friction: bool = True) -> None:
        super().__init__()
        n = robot.nv
        self.model, self.data = robot.model, robot.model.createData()
        self.lam = np.broadcast_to(np.asarray(lam, dtype=float), (n,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (n,)).copy()
        if np.any(self.lam <= 0) or np.any(self.kd <= 0) or not gamma >= 0:
            raise ExoPinError("lam, kd: must be positive; gamma: must be >= 0")
        self.theta0 = link_parameters(self.model)
        self.gamma = float(gamma) * (np.abs(self.theta0) + 1e-3)
        self.armature = np.array(self.model.armature, dtype=float)
        self.friction: StribeckFriction | None = robot.friction if compensate_friction else None
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.theta = self.theta0.copy()

    def _terms(self, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector, Vector]:
        e, de = ref.q - q, ref.qd - v
        a_r = ref.qdd + self.lam * de
        s = de + self.lam * e
        Y = pin.computeJointTorqueRegressor(self.model, self.data, q, v, a_r)
        return Y, a_r, s

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        Y, a_r, s = self._terms(q, v, ref)
        ff = Y @ self.theta + self.armature * a_r
        if self.friction is not None:
            ff += self.friction.torque(v)
        fb = self.kd * s
        self.last_split = (ff, fb)
        return ff + fb

    def advance(self, dt: float, t: float, q: Vector, v: Vector, ref: Reference) -> None:
        Y, _, s = self._terms(q, v, ref)
        self.theta = self.theta + dt * self.gamma * (Y.T @ s)

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        # The stiff part: K_D s and the model's M(q) Lambda on de (through qdd_r).
        M = mass_matrix(self.model, self.data, q)
        kq = -np.diag(self.kd * self.lam)
        kv = -np.diag(self.kd) - M * self.lam
        if self.friction is not None:
            kv += np.diag(self.friction.dtorque_dv(v))
        return kq, kv
