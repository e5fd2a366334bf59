"""Computed torque control, the paper's eq (44), with joint-friction compensation.

.. math::  \\tau = M(q)\\,[\\ddot q_d + K_v(\\dot q_d - \\dot q) + K_p(q_d - q)] + V(q, \\dot q) + G(q) + \\hat\\tau_f(\\dot q)

evaluated as one RNEA call, ``rnea(q, v, a_cmd)`` with ``a_cmd`` in brackets, plus the model's
friction at the measured velocity. The paper gives no gains; the defaults Kp = 400 s^-2,
Kv = 40 s^-1 place both error poles at -20 rad/s (critically damped, 0.2 s settling), fast
next to the motions (at most a few Hz) and slow next to a 1 kHz control rate. The friction
term is the remedy (docs/paper-notes.md): eq (44) alone leaves the distal joints' friction
(0.1-0.3 N m against under 1 N m/rad of effective stiffness on joint 7) uncompensated, with
errors of tens of degrees; ``compensate_friction=False`` gives eq (44) as printed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import ExoPinError
from ..leg.friction import StribeckFriction
from ..leg.model import Robot
from ..util.numba_cache import entry_point
from . import kernels
from .base import Controller, Reference, Vector, readable, tick_vectors

__all__ = ["ComputedTorque", "ModelReferenceCTC", "DEFAULT_KP", "DEFAULT_KV"]

DEFAULT_KP = 400.0
"""Position gain, 1/s^2 (acceleration units, as eq 44): error natural frequency 20 rad/s."""
DEFAULT_KV = 40.0
"""Velocity gain, 1/s: damping ratio 1 with :data:`DEFAULT_KP`."""


class ComputedTorque(Controller):
    """Eq (44) on a model (``robot``), optionally compensating the model's joint friction.

    Parameters
    ----------
    robot : Robot
        The controller's model of the plant (the plant may differ: mismatch).
    kp, kv : float or array_like, shape (nv,), optional
        Gains in acceleration units, 1/s^2 and 1/s, scalars or one per joint.
    compensate_friction : bool, optional
        Add the model's friction at the measured velocity.

    Raises
    ------
    ExoPinError
        A gain that is not positive.
    """

    name = "ctc"
    adds_load = True

    def __init__(self, robot: Robot, kp: float | Vector = DEFAULT_KP, kv: float | Vector = DEFAULT_KV,
                 compensate_friction: bool = True) -> None:
        super().__init__()
        self.model = robot.model
        self.data = robot.model.createData()
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (robot.nv,)).copy()
        self.kv = np.broadcast_to(np.asarray(kv, dtype=float), (robot.nv,)).copy()
        if np.any(self.kp <= 0) or np.any(self.kv <= 0):
            raise ExoPinError("kp, kv: gains must be positive")
        self.friction: StribeckFriction | None = robot.friction if compensate_friction else None
        self._setup_tick()

    def command(self, q: Vector, v: Vector, ref: Reference) -> Vector:
        """The commanded acceleration a_cmd of eq (44).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Measured positions, rad.
        v : ndarray, shape (nv,)
            Measured velocities, rad/s.
        ref : Reference
            The desired motion.

        Returns
        -------
        ndarray, shape (nv,)
            rad/s^2.
        """
        return ref.qdd + self.kv * (ref.qd - v) + self.kp * (ref.q - q)

    def _setup_tick(self) -> None:
        """The compiled tick's buffers and entry points (:mod:`exo_pin.controllers.kernels`)."""
        n = self.kp.size
        self._shape = (n,)
        self._fric = self.friction.packed if self.friction is not None else np.zeros((4, 0))
        self._P = np.vstack([self.kp, self.kv, *([self._fric] if self.friction is not None else [])])
        self._af = np.zeros((2, n))
        self._a, self._f = self._af  # views: a_cmd, the friction at the measured velocity
        z = np.zeros(n)
        self._cmd = entry_point(kernels.ctc_command, z, z, z, z, z, self._P, self._af)
        self._add = entry_point(kernels.add_to, z, z)
        self._jac = entry_point(kernels.ctc_jacobian, np.zeros((n, n)), self.kp, self.kv, self._fric, z,
                                np.zeros((2, n, n)))

    def _bracket(self, q: Vector, v: Vector, ref: Reference) -> bool:
        """a_cmd (eq 44's bracket) into ``self._a`` and the friction at ``v`` into ``self._f``; False
        (nothing computed) for arrays the kernel does not take as they are."""
        return readable(q, v, ref) and self._cmd(q, v, ref.q, ref.qd, ref.qdd, self._P, self._af)

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        """Eq (44) with friction: the bracket and the friction in one compiled call, then Pinocchio's RNEA.

        Parameters
        ----------
        t : float
            Time, s (unused).
        q : ndarray, shape (nv,)
            Measured positions, rad.
        v : ndarray, shape (nv,)
            Measured velocities, rad/s.
        ref : Reference
            The desired motion.

        Returns
        -------
        ndarray, shape (nv,)
            The torques, N m (a new array).
        """
        if not self._bracket(q, v, ref):
            q, v, ref = tick_vectors(self._shape, q, v, ref)
            self._bracket(q, v, ref)
        tau = pin.rnea(self.model, self.data, q, v, self._a)  # a new array, not data.tau
        if self.friction is not None:
            self._add(tau, self._f)
        return tau

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        out = np.empty((2, *self._shape, *self._shape))
        if not (readable(q, v, ref) and self._jac(pin.crba(self.model, self.data, q), self.kp, self.kv, self._fric, v,
                                                  out)):
            q, v, ref = tick_vectors(self._shape, q, v, ref)
            self._jac(pin.crba(self.model, self.data, q), self.kp, self.kv, self._fric, v, out)
        return out[0], out[1]


class ModelReferenceCTC(ComputedTorque):
    """Model-reference computed torque (``mrctc``, after the paper's ref [13]).

    Eq (44) tracking the output of a reference model instead of the raw reference: a critically
    damped second-order model of bandwidth ``model_bandwidth`` (rad/s) driven by the desired
    motion. The model's error e_m = q_d - q_m obeys e_m'' + 2 w e_m' + w^2 e_m = 0 from the
    robot's first measured state, so a robot that starts off the trajectory rejoins it along the
    model's response rather than the (much faster) CTC error dynamics; started on the
    trajectory, the model is the trajectory and mrctc equals ctc, as Tables 6-7 suggest. The
    model is integrated exactly (matrix exponential) in :meth:`advance`.

    Parameters
    ----------
    robot : Robot
        The controller's model of the plant.
    kp, kv : float or array_like, shape (nv,), optional
        Eq (44)'s gains in acceleration units, 1/s^2 and 1/s.
    compensate_friction : bool, optional
        Add the model's friction at the measured velocity.
    model_bandwidth : float, optional
        The reference model's bandwidth w, rad/s.

    Raises
    ------
    ExoPinError
        A gain or bandwidth that is not positive.
    """

    name = "mrctc"

    def __init__(self, robot: Robot, kp: float | Vector = DEFAULT_KP, kv: float | Vector = DEFAULT_KV,
                 compensate_friction: bool = True, model_bandwidth: float = 20.0) -> None:
        super().__init__(robot, kp, kv, compensate_friction)
        if not model_bandwidth > 0:
            raise ExoPinError("model_bandwidth: must be positive")
        self.w = float(model_bandwidth)
        self.reset()

    def reset(self) -> None:
        super().reset()
        n = self.kp.size
        self._em = np.zeros((2, n))  # the model's error (e_m, de_m), rows
        self._started = np.zeros(1, dtype=np.bool_)  # False before the first tick: e_m from the measurement
        self._dt = None

    @property
    def e_m(self) -> tuple[Vector, Vector] | None:
        """The reference model's error (e_m, de_m) = (q_d - q_m, qd_d - qd_m), or None before the first tick."""
        return (self._em[0].copy(), self._em[1].copy()) if self._started[0] else None

    def _setup_tick(self) -> None:
        super()._setup_tick()
        z = np.zeros(self.kp.size)
        self._mr_cmd = entry_point(kernels.mr_command, z, z, z, z, z, np.zeros((2, z.size)), np.zeros(1, np.bool_),
                                   1.0, self._P, self._af)

    def model_reference(self, q: Vector, v: Vector, ref: Reference) -> Reference:
        """The reference model's output (q_m, qd_m, qdd_m).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Measured positions, rad (the model's start before the first tick).
        v : ndarray, shape (nv,)
            Measured velocities, rad/s.
        ref : Reference
            The desired motion.

        Returns
        -------
        Reference
        """
        e, de = (ref.q - q, ref.qd - v) if self.e_m is None else self.e_m
        dde = -2.0 * self.w * de - self.w ** 2 * e
        return Reference(ref.q - e, ref.qd - de, ref.qdd - dde)

    def command(self, q: Vector, v: Vector, ref: Reference) -> Vector:
        return super().command(q, v, self.model_reference(q, v, ref))

    def _bracket(self, q: Vector, v: Vector, ref: Reference) -> bool:
        return readable(q, v, ref) and self._mr_cmd(q, v, ref.q, ref.qd, ref.qdd, self._em, self._started, self.w, self._P,
                                                    self._af)

    def advance(self, dt: float, t: float, q: Vector, v: Vector, ref: Reference) -> None:
        if not self._started[0]:
            np.subtract(ref.q, q, out=self._em[0])
            np.subtract(ref.qd, v, out=self._em[1])
            self._started[0] = True
        if self._dt != dt:
            from scipy.linalg import expm

            self._phi = expm(np.array([[0.0, 1.0], [-self.w ** 2, -2.0 * self.w]]) * dt)
            self._dt = dt
        kernels.propagate_2x2(self._phi, self._em)
