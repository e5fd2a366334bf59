"""Sliding-mode control with a boundary layer (``smc``; Slotine & Li, *Applied Nonlinear
Control*, 1991, ch. 7; the paper's ref [14]).

Sliding variable s = de + Lambda e (e = q_d - q). The control is computed torque on the
reference acceleration a_r = qdd_d + Lambda de plus a switching term,

.. math::  \\tau = M(q)\\,[a_r + \\eta\\,\\mathrm{sat}(s/\\phi)] + V(q, \\dot q) + G(q) + \\hat\\tau_f(\\dot q)

Inside the boundary layer |s| < phi it is a linear loop with error polynomial
(p + Lambda)(p + eta/phi); outside it the term saturates at eta (rad/s^2), which bounds the
control effort a large error can command and makes s decay at a rate eta at least.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..dynamics import mass_matrix
from ..errors import ExoPinError
from ..friction import StribeckFriction
from ..model import Robot
from .base import Controller, Reference, Vector

__all__ = ["SlidingMode"]


class SlidingMode(Controller):
    """Boundary-layer sliding mode on the model ``robot``.

    Args:
        lam: Lambda, 1/s (one per joint or scalar): the sliding surface's pole.
        eta: switching gain, rad/s^2.
        phi: boundary-layer thickness on s, rad/s.
    """

    name = "smc"

    def __init__(self, robot: Robot, lam: float | Vector = 20.0, eta: float | Vector = 2.0,
                 phi: float | Vector = 0.1, compensate_friction: bool = True) -> None:
        super().__init__()
        n = robot.nv
        self.model, self.data = robot.model, robot.model.createData()
        self.lam, self.eta, self.phi = (np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy() for x in (lam, eta, phi))
        for name, x in (("lam", self.lam), ("eta", self.eta), ("phi", self.phi)):
            if not np.all(np.isfinite(x)) or np.any(x <= 0):
                raise ExoPinError(f"{name}: must be positive and finite")
        self.friction: StribeckFriction | None = robot.friction if compensate_friction else None

    def _terms(self, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        e, de = ref.q - q, ref.qd - v
        s = de + self.lam * e
        return ref.qdd + self.lam * de + self.eta * np.clip(s / self.phi, -1.0, 1.0), s

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        a, _ = self._terms(q, v, ref)
        tau = pin.rnea(self.model, self.data, q, v, a).copy()
        if self.friction is not None:
            tau += self.friction.torque(v)
        return tau

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        _, s = self._terms(q, v, ref)
        g = np.where(np.abs(s) < self.phi, self.eta / self.phi, 0.0)  # slope of eta sat(s/phi)
        M = mass_matrix(self.model, self.data, q)
        kq = -M * (g * self.lam)
        kv = -M * (self.lam + g)
        if self.friction is not None:
            kv += np.diag(self.friction.dtorque_dv(v))
        return kq, kv
