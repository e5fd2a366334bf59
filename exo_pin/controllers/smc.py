"""Sliding-mode control with a boundary layer sized from the model-error bound (``smc``;
Slotine & Li, *Applied Nonlinear Control*, 1991, ch. 7; the paper's ref [14]).

Sliding variable s = de + Lambda e (e = q_d - q). The control is computed torque on the
reference acceleration a_r = qdd_d + Lambda de plus a switching term,

.. math::  \\tau = \\hat M(q)\\,[a_r + \\eta(t)\\,\\mathrm{sat}(s/\\phi(t))] + \\hat h(q, \\dot q) + \\hat\\tau_f(\\dot q)

**Switching gain from the model error at the motion's accelerations.** If the plant's inertial
parameters are the model's times (1 + delta), |delta| <= ``model_error``, then
ds/dt = [delta (a_r + M^-1 h) - eta sat(s/phi)] / (1 + delta) (h = V + G), so the sliding
condition holds when eta exceeds delta times the rigid-body acceleration the motion asks for:

    eta_j(t) = eta_0 + model_error * max_{t' <= t} |qdd_d + M^-1 h(q_d, qd_d)|_j

evaluated on the reference (one ABA call a tick), its peak held: after one stride eta is the
motion's bound, constant. (The instantaneous value thinned the layer to eta_0 / omega wherever
a joint's own demand crossed zero while the coupled error did not, and s left it: torque
wiggles at 2-8 times the ideal torque's turning rate.) **Boundary layer by the balance
condition**: phi_j(t) = eta_j(t) / omega_j, so inside the layer the loop is linear with the
error polynomial (p + Lambda)(p + omega) and the guaranteed precision is |e| <= phi / Lambda.
The layer's bandwidth omega must stay below what the sampling can carry (Slotine & Li 7.3:
about a fifth of the sampling rate): ``bandwidth`` is clipped to ``control_rate_hz / 5``. A
fixed 0.5 rad/s layer with the hybrid's fast poles (up to 22,000 1/s on the foot) chattered
on walking under sampled control (2-24 deg on the hip rotation, knee rotation and ankle at 1 kHz).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import ExoPinError
from ..leg.friction import StribeckFriction
from ..leg.model import Robot
from ..util.arguments import real
from ..util.numba_cache import entry_point
from . import baseline_kernels as kernels
from .base import Controller, Reference, Vector, readable

__all__ = ["SlidingMode"]


class SlidingMode(Controller):
    """Boundary-layer sliding mode on the model ``robot``.

    Parameters
    ----------
    robot : Robot
        The controller's model of the plant.
    lam : float or array_like, shape (nv,), optional
        Lambda, 1/s (one per joint or scalar): the sliding surface's pole.
    bandwidth : float or array_like, shape (nv,), optional
        omega, 1/s: the boundary layer's linear-zone pole (per joint or scalar), clipped to
        ``control_rate_hz / 5``.
    model_error : float, optional
        delta, the relative error of the model's inertial parameters the switching gain covers
        (default 0.5: the robustness study's +-20 % mass reaches the light distal joints
        amplified by the inertial coupling through M^-1; with 0.2, s left the layer on the ankle
        on gait:1 under +20 % mass (4 deg); from 0.5 on, the error is the layer's linear
        precision and stops falling: 1.16 deg at 0.5 and at 1.0).
    eta0 : float or array_like, shape (nv,), optional
        The switching gain's floor, rad/s^2 (default 1).
    control_rate_hz : float, optional
        The rate the controller runs at, Hz (default 1000).
    compensate_friction : bool, optional
        Add the model's friction at the measured velocity.

    Raises
    ------
    ExoPinError
        A gain, bandwidth or rate that is not positive and finite, or a negative model error.
    """

    name = "smc"
    adds_load = True

    def __init__(self, robot: Robot, lam: float | Vector = 20.0, bandwidth: float | Vector = 200.0,
                 model_error: float = 0.5, eta0: float | Vector = 1.0, control_rate_hz: float = 1000.0,
                 compensate_friction: bool = True) -> None:
        super().__init__()
        n = robot.nv
        self.model, self.data = robot.model, robot.model.createData()
        control_rate_hz = real("control_rate_hz", control_rate_hz, 0.0, lo_open=True)
        if not (np.isfinite(model_error) and model_error >= 0):
            raise ExoPinError(f"model_error: must be >= 0 and finite, got {model_error!r}")
        self.lam, omega, self.eta0 = (np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()
                                      for x in (lam, bandwidth, eta0))
        for name, x in (("lam", self.lam), ("bandwidth", omega), ("eta0", self.eta0)):
            if not np.all(np.isfinite(x)) or np.any(x <= 0):
                raise ExoPinError(f"{name}: must be positive and finite")
        self.omega = np.minimum(omega, control_rate_hz / 5.0)
        self.model_error = float(model_error)
        self.friction: StribeckFriction | None = robot.friction if compensate_friction else None
        self._load = np.zeros(n)  # minus the stance load's known terms (carry_load): zero on a hanging leg
        self._shape = (n,)
        # The kernels' one array (kernels.smc_command): rows Lambda, omega, eta_0, delta, a, the
        # friction at v, the held peak, the friction's parameters. The gains are read here, once.
        rows = [self.lam, self.omega, self.eta0, np.full(n, self.model_error), np.zeros((3, n))]
        self._K = np.vstack(rows + ([self.friction.packed] if self.friction is not None else []))
        self.lam, self.omega, self.eta0 = self._K[0], self._K[1], self._K[2]
        for x in (self.lam, self.omega, self.eta0):
            x.flags.writeable = False  # views of the kernels' constants
        self._a, self._peak_row = self._K[4], self._K[6]
        self._f = self._K[5] if self.friction is not None else None
        z, K = self._load, self._K
        self._cmd = entry_point(kernels.smc_command, z, z, z, z, z, z, K)
        self._peak = entry_point(kernels.smc_peak, z, z, K)
        self._jac = entry_point(kernels.smc_jacobian, z, z, z, z, z, z, np.zeros((n, n)), K, np.zeros((2, n, n)))
        self._add = entry_point(kernels.add_to, z, z)
        self.reset()

    @property
    def peak(self) -> Vector:
        """The largest |qdd_d + M^-1 h| seen so far, rad/s^2 (a copy; assigning sets it)."""
        return self._peak_row.copy()

    @peak.setter
    def peak(self, value: Vector) -> None:
        self._peak_row[:] = value

    def reset(self) -> None:
        super().reset()
        self._peak_row[:] = 0.0

    def carry_load(self, tau: Vector) -> None:
        """Under stance, the load's known terms of this tick join h in the demand (beyond the paper): the model error
        scales M^-1 (h + d) as it scales M^-1 h, so eta covers it (:meth:`demand`).

        Parameters
        ----------
        tau : ndarray, shape (nv,)
            The known terms, N m.
        """
        np.negative(tau, out=self._load)

    def demand(self, ref: Reference) -> Vector:
        """|qdd_d + M^-1 (h(q_d, qd_d) + d)|, rad/s^2: the rigid-body acceleration the reference asks for, with a
        stance load's known terms d (:meth:`carry_load`; zero without)."""
        return np.abs(ref.qdd - pin.aba(self.model, self.data, ref.q, ref.qd, self._load))

    def switching_gain(self, ref: Reference) -> Vector:
        """eta(t), rad/s^2: eta_0 + model_error times the peak demand so far (module docstring)."""
        return self.eta0 + self.model_error * np.maximum(self.peak, self.demand(ref))

    def advance(self, dt: float, t: float, q: Vector, v: Vector, ref: Reference) -> None:
        # the peak demand held, max(peak, |qdd_d + M^-1 h(q_d, qd_d)|): one ABA, one compiled call
        q, v, ref = kernels.tick_arrays(self._shape, q, v, ref)
        if not self._peak(ref[2], pin.aba(self.model, self.data, ref[0], ref[1], self._load), self._K):
            raise ExoPinError("smc: the compiled tick refused its vectors")  # tick_arrays checked them

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        """One ABA on the reference (the demand), the command and the friction in one compiled call
        (:func:`~exo_pin.controllers.baseline_kernels.smc_command`), then Pinocchio's RNEA.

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
        if not readable(q, v, ref):  # what the entry points may read (the lengths are checked below)
            q, v, ref = kernels.tick_arrays(self._shape, q, v, ref)
        rq, rqd, rqdd = ref
        model, data = self.model, self.data
        try:
            x = pin.aba(model, data, rq, rqd, self._load)  # a new array, not data.ddq
        except ValueError:  # another length: refused with the shapes
            x = None
        if x is None or not self._cmd(q, v, rq, rqd, rqdd, x, self._K):
            kernels.tick_arrays(self._shape, q, v, ref)  # raises: vectors of another length
            raise ExoPinError("smc: the compiled tick refused its vectors")
        tau = pin.rnea(model, data, q, v, self._a)  # a new array, not data.tau
        if self._f is not None:
            self._add(tau, self._f)
        return tau

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        # -M g Lambda and -M (Lambda + g) + F'(v), g = omega inside the layer (the slope of eta sat(s / phi))
        q, v, ref = kernels.tick_arrays(self._shape, q, v, ref)
        out = np.empty((2, *self._shape, *self._shape))
        x = pin.aba(self.model, self.data, ref[0], ref[1], self._load)
        M = pin.crba(self.model, self.data, q)  # the upper triangle
        if not self._jac(q, v, ref[0], ref[1], ref[2], x, M, self._K, out):
            raise ExoPinError("smc: the compiled tick refused its vectors")
        return out[0], out[1]
