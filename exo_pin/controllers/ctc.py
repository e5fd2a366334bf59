"""Computed torque control, the paper's eq (44), with joint-friction compensation.

.. math::  \\tau = M(q)\\,[\\ddot q_d + K_v(\\dot q_d - \\dot q) + K_p(q_d - q)] + V(q, \\dot q) + G(q) + \\hat\\tau_f(\\dot q)

evaluated as one RNEA call, ``rnea(q, v, a_cmd)`` with ``a_cmd`` in brackets, plus the model's
friction at the measured velocity. The paper gives no gains; the defaults Kp = 400 s^-2,
Kv = 40 s^-1 place both error poles at -20 rad/s (critically damped, 0.2 s settling), fast
next to the motions (at most a few Hz) and slow next to a 1 kHz control rate. The friction
term is the errata page's remedy: eq (44) alone leaves the distal joints' friction
(0.1-0.3 N m against under 1 N m/rad of effective stiffness on joint 7) uncompensated, with
errors of tens of degrees; ``compensate_friction=False`` gives eq (44) as printed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..dynamics import mass_matrix
from ..friction import StribeckFriction
from ..model import Robot
from .base import Controller, Reference, Vector

__all__ = ["ComputedTorque", "DEFAULT_KP", "DEFAULT_KV"]

DEFAULT_KP = 400.0
"""Position gain, 1/s^2 (acceleration units, as eq 44): error natural frequency 20 rad/s."""
DEFAULT_KV = 40.0
"""Velocity gain, 1/s: damping ratio 1 with :data:`DEFAULT_KP`."""


class ComputedTorque(Controller):
    """Eq (44) on a model (``robot``), optionally compensating the model's joint friction.

    Args:
        robot: the controller's model of the plant (the plant may differ: mismatch).
        kp, kv: gains in acceleration units, scalars or one per joint.
        compensate_friction: add the model's friction at the measured velocity.
    """

    name = "ctc"

    def __init__(self, robot: Robot, kp: float | Vector = DEFAULT_KP, kv: float | Vector = DEFAULT_KV,
                 compensate_friction: bool = True) -> None:
        super().__init__()
        self.model = robot.model
        self.data = robot.model.createData()
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (robot.nv,)).copy()
        self.kv = np.broadcast_to(np.asarray(kv, dtype=float), (robot.nv,)).copy()
        if np.any(self.kp <= 0) or np.any(self.kv <= 0):
            raise ValueError("kp, kv: gains must be positive")
        self.friction: StribeckFriction | None = robot.friction if compensate_friction else None

    def command(self, q: Vector, v: Vector, ref: Reference) -> Vector:
        """The commanded acceleration a_cmd of eq (44)."""
        return ref.qdd + self.kv * (ref.qd - v) + self.kp * (ref.q - q)

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        tau = pin.rnea(self.model, self.data, q, v, self.command(q, v, ref)).copy()
        if self.friction is not None:
            tau += self.friction.torque(v)
        return tau

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        M = mass_matrix(self.model, self.data, q)
        dv = -M * self.kv
        if self.friction is not None:
            dv += np.diag(self.friction.dtorque_dv(v))
        return -M * self.kp, dv


class ModelReferenceCTC(ComputedTorque):
    """Model-reference computed torque (``mrctc``, after the paper's ref [13]).

    Eq (44) tracking the output of a reference model instead of the raw reference: a critically
    damped second-order model of bandwidth ``model_bandwidth`` (rad/s) driven by the desired
    motion. The model's error e_m = q_d - q_m obeys e_m'' + 2 w e_m' + w^2 e_m = 0 from the
    robot's first measured state, so a robot that starts off the trajectory rejoins it along the
    model's response rather than the (much faster) CTC error dynamics; started on the
    trajectory, the model is the trajectory and mrctc equals ctc, as Tables 6-7 suggest. The
    model is integrated exactly (matrix exponential) in :meth:`advance`.
    """

    name = "mrctc"

    def __init__(self, robot: Robot, kp: float | Vector = DEFAULT_KP, kv: float | Vector = DEFAULT_KV,
                 compensate_friction: bool = True, model_bandwidth: float = 20.0) -> None:
        super().__init__(robot, kp, kv, compensate_friction)
        if not model_bandwidth > 0:
            raise ValueError("model_bandwidth: must be positive")
        self.w = float(model_bandwidth)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.e_m: Vector | None = None  # (e_m, de_m) stacked, or None before the first tick
        self._dt = None

    def model_reference(self, q: Vector, v: Vector, ref: Reference) -> Reference:
        """The reference model's output (q_m, qd_m, qdd_m)."""
        e, de = (ref.q - q, ref.qd - v) if self.e_m is None else self.e_m
        dde = -2.0 * self.w * de - self.w ** 2 * e
        return Reference(ref.q - e, ref.qd - de, ref.qdd - dde)

    def command(self, q: Vector, v: Vector, ref: Reference) -> Vector:
        return super().command(q, v, self.model_reference(q, v, ref))

    def advance(self, dt: float, t: float, q: Vector, v: Vector, ref: Reference) -> None:
        if self.e_m is None:
            self.e_m = (ref.q - q, ref.qd - v)
        if self._dt != dt:
            from scipy.linalg import expm

            self._phi = expm(np.array([[0.0, 1.0], [-self.w ** 2, -2.0 * self.w]]) * dt)
            self._dt = dt
        e, de = self.e_m
        p = self._phi
        self.e_m = (p[0, 0] * e + p[0, 1] * de, p[1, 0] * e + p[1, 1] * de)
