"""Linear-quadratic regulation about the reference (``lqr``; the paper's ref [50]).

Design (python-control ``lqr``) on the leg linearised at a posture q0 (default: standing,
q = 0): ``M0 dq'' + dG/dq(q0) dq = dtau``, state x = (q - q_d, qd - qd_d). The control is the
reference's quasi-static torque plus state feedback,

.. math::  \\tau = G(q_d) + \\hat\\tau_f(\\dot q_d) - K x

A linear design has no model of the inertial and Coriolis torques along the motion; the state
feedback carries them as tracking error (the paper's LQR row is its largest).

For the digital loop (``rate_hz``, beyond the paper) the design is python-control's ``dlqr`` on the
linearisation sampled with a zero-order hold (``c2d``), its state extended by the ``delay_ticks``
feedback torques still in flight: u_k = -K_x x_k - K_u [u_{k-d} .. u_{k-1}], the predictor a
one-tick delay needs (the torques in flight are the controller's own, so it knows them).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import ExoPinError
from ..leg.dynamics import mass_matrix
from ..leg.friction import StribeckFriction
from ..leg.model import Robot
from ..util.arguments import real
from ..util.numba_cache import entry_point
from . import baseline_kernels as kernels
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
    rate_hz : float, optional
        Design for a loop sampled at this rate (``dlqr``, module docstring); default None: continuous.
    delay_ticks : int, optional
        Ticks between computing a torque and applying it, in the sampled design.

    Raises
    ------
    ExoPinError
        An unknown feedforward, or weights of the wrong shape.
    """

    name = "lqr"
    adds_load = True

    def __init__(self, robot: Robot, Q=None, R=None, q0: Vector | None = None,
                 compensate_friction: bool = True, feedforward: str = "inertial", rate_hz: float | None = None,
                 delay_ticks: int = 0) -> None:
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
        if rate_hz is not None:
            rate_hz = real("rate_hz", rate_hz, 0.0, lo_open=True)
        self.delay_ticks = int(delay_ticks) if rate_hz is not None else 0
        if rate_hz is None:
            K, _, _ = control.lqr(self.A, self.B, Q, R)
        else:
            K = _delayed_dlqr(self.A, self.B, Q, R, 1.0 / float(rate_hz), self.delay_ticks)
        self.K = np.asarray(K)
        d = self.delay_ticks
        self.model, self.data = robot.model, robot.model.createData()
        self.friction: StribeckFriction | None = robot.friction if compensate_friction else None
        q_lin = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float)
        self.M0 = mass_matrix(self.model, self.data, q_lin) if feedforward == "inertial" else None
        # The compiled tick's gains, one (2 + d [+ 1], n, n) stack: Kq, Kv, the Ku (oldest torque
        # in flight first), M0 for the inertial feedforward; read here, once.
        gains = [self.K[:, i * n:(i + 1) * n] for i in range(2 + d)] + ([self.M0] if self.M0 is not None else [])
        self._gains = np.ascontiguousarray(np.stack(gains))
        self._gains.setflags(write=False)
        self.Kq, self.Kv, self.Ku = self._gains[0], self._gains[1], self._gains[2:2 + d]
        self._jacobian = -self._gains[:2]
        self._fric = self.friction.packed if self.friction is not None else np.zeros((4, 0))
        self._shape = (n,)
        self._in_flight = np.zeros((d + 1, n))  # the feedback torques in flight, oldest first; the kernel's scratch
        z = np.zeros(n)
        self._tick = entry_point(kernels.lqr_tick, z, z, z, z, z, z, self._gains, self._in_flight, self._fric,
                                 np.zeros((3, n)))
        self._advance = entry_point(kernels.lqr_advance, z, z, z, z, self._gains, self._in_flight)
        self.reset()

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        """G(q_d) from Pinocchio, then the feedforward's rest and the feedback in one compiled call
        (:func:`~exo_pin.controllers.baseline_kernels.lqr_tick`).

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
            The torques, N m (a new array; :attr:`last_split` holds its feedforward and feedback).
        """
        q, v, ref = kernels.tick_arrays(self._shape, q, v, ref)
        out = np.empty((3, self._shape[0]))
        g = pin.computeGeneralizedGravity(self.model, self.data, ref[0])  # a new array, not data.g
        if not self._tick(q, v, ref[0], ref[1], ref[2], g, self._gains, self._in_flight, self._fric, out):
            raise ExoPinError("lqr: the compiled tick refused its vectors")  # tick_arrays checked them
        self.last_split = (out[0], out[1])
        return out[2]

    def reset(self) -> None:
        super().reset()
        self._in_flight[:] = 0.0

    def advance(self, dt: float, t: float, q: Vector, v: Vector, ref: Reference) -> None:
        if self.delay_ticks:
            q, v, ref = kernels.tick_arrays(self._shape, q, v, ref)
            self._advance(q, v, ref[0], ref[1], self._gains, self._in_flight)

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        jac = self._jacobian.copy()
        return jac[0], jac[1]


def _delayed_dlqr(A: Vector, B: Vector, Q: Vector, R: Vector, T: float, d: int) -> Vector:
    """``dlqr`` gain [K_x, K_u] of the ZOH-sampled (A, B) whose input acts d samples late.

    The state is (x_k, u_{k-d}, ..., u_{k-1}); the torques in flight are not weighted.
    """
    import control

    n, m = B.shape
    sys = control.c2d(control.ss(A, B, np.eye(n), np.zeros((n, m))), T, method="zoh")
    Ad, Bd = np.asarray(sys.A), np.asarray(sys.B)
    if d == 0:
        return np.asarray(control.dlqr(Ad, Bd, Q, R)[0])
    N = n + d * m
    Az, Bz = np.zeros((N, N)), np.zeros((N, m))
    Az[:n, :n], Az[:n, n:n + m] = Ad, Bd  # x_{k+1} = Ad x_k + Bd u_{k-d}
    for i in range(d - 1):  # the queue moves up one place
        Az[n + i * m:n + (i + 1) * m, n + (i + 1) * m:n + (i + 2) * m] = np.eye(m)
    Bz[n + (d - 1) * m:, :] = np.eye(m)  # u_k joins at the end
    Qz = np.zeros((N, N))
    Qz[:n, :n] = Q
    return np.asarray(control.dlqr(Az, Bz, Qz, R)[0])
