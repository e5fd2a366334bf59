"""Joint-space PD feedback with a feedforward: ``pd``, ``pd_gravity`` and the paper's ``hybrid``.

All three apply the same feedback, the hybrid's PD of Figs 12-13 in torque units,

.. math::

    \\tau = \\tau_{ff} + K_p (q_d - q) + K_v (\\dot q_d - \\dot q),
    \\quad K_p = 3000\\ \\mathrm{N\\,m/rad},\\ K_v = 250\\ \\mathrm{N\\,m\\,s/rad}

and differ only in the feedforward: none (``pd``), the model's gravity at the measured posture
(``pd_gravity``), or the network's prediction from the reference and the subject (``hybrid``).
The two baselines are not in the paper; they show how much of the tracking the stiff PD does
on its own (docs/paper-notes.md, control and stability).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ExoPinError
from ..leg.model import Robot
from ..paper import HYBRID_KP, HYBRID_KV
from ..util.numba_cache import entry_point
from . import kernels
from .base import Controller, Reference, Vector, readable, tick_vectors

__all__ = ["PD", "PDGravity", "Hybrid", "PAPER_KP", "PAPER_KV"]

PAPER_KP = HYBRID_KP
"""The hybrid's proportional gain, N m/rad, uniform over the joints (paper, section 3; :mod:`exo_pin.paper`)."""
PAPER_KV = HYBRID_KV
"""The hybrid's derivative gain (the paper's K_d), N m s/rad (:mod:`exo_pin.paper`)."""


def _per_joint(value: float | Vector, n: int, name: str) -> Vector:
    out = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(out)) or np.any(out <= 0):
        raise ExoPinError(f"{name}: gains must be positive and finite")
    return out


class PD(Controller):
    """PD alone: ``tau = Kp e + Kv de`` (torque units), no model.

    Parameters
    ----------
    robot : Robot
        The robot (its number of joints).
    kp, kv : float or array_like, shape (nv,), optional
        The gains, N m/rad and N m s/rad (default the paper's 3000 and 250).

    Raises
    ------
    ExoPinError
        A gain that is not positive and finite.
    """

    torque_pd = True

    name = "pd"

    def __init__(self, robot: Robot, kp: float | Vector = PAPER_KP, kv: float | Vector = PAPER_KV) -> None:
        super().__init__()
        self.robot = robot
        self.kp = _per_joint(kp, robot.nv, "kp")
        self.kv = _per_joint(kv, robot.nv, "kv")
        self._zero = np.zeros(robot.nv)
        self._shape = (robot.nv,)
        self._jacobian: tuple[Vector, Vector] | None = None
        z = self._zero
        self._pd = entry_point(kernels.pd_tick, z, z, z, z, z, self.kp, self.kv, z, np.zeros((3, robot.nv)))

    def feedforward(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        """The model- or network-based part of the torque (zero for plain PD).

        Parameters
        ----------
        t : float
            Time, s.
        q : ndarray, shape (nv,)
            Measured positions, rad.
        v : ndarray, shape (nv,)
            Measured velocities, rad/s.
        ref : Reference
            The desired motion at ``t``.

        Returns
        -------
        ndarray, shape (nv,)
            N m; the controller's own buffer for the hybrid (copy it to keep it).
        """
        return self._zero

    def feedforward_dq(self, q: Vector) -> Vector | None:
        """d tau_ff / dq, where the feedforward depends on the measured posture."""
        return None

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        """The feedforward, then the PD in one compiled call (:func:`~exo_pin.controllers.kernels.pd_tick`).

        Parameters
        ----------
        t : float
            Time, s.
        q : ndarray, shape (nv,)
            Measured positions, rad.
        v : ndarray, shape (nv,)
            Measured velocities, rad/s.
        ref : Reference
            The desired motion at ``t``.

        Returns
        -------
        ndarray, shape (nv,)
            The torques, N m (a new array; :attr:`last_split` holds its feedforward and feedback).
        """
        out = np.empty((3, self._shape[0]))
        if not (readable(q, v, ref)  # then False only for another length or a strided view
                and self._pd(q, v, ref.q, ref.qd, ref.qdd, self.kp, self.kv, self.feedforward(t, q, v, ref), out)):
            q, v, ref = tick_vectors(self._shape, q, v, ref)
            self._pd(q, v, ref.q, ref.qd, ref.qdd, self.kp, self.kv, self.feedforward(t, q, v, ref), out)
        self.last_split = (out[0], out[1])
        return out[2]

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        if self._jacobian is None:  # the PD's, constant (read-only: the simulator copies before it edits)
            self._jacobian = (-np.diag(self.kp), -np.diag(self.kv))
            for m in self._jacobian:
                m.setflags(write=False)
        kq, kv = self._jacobian
        dff = self.feedforward_dq(q)
        if dff is not None:
            kq = kq + dff
        return kq, kv


class PDGravity(PD):
    """PD plus the model's gravity torque at the measured posture, ``G(q)`` (eq 40's G).

    Parameters
    ----------
    robot : Robot
        The controller's model (gravity).
    kp, kv : float or array_like, shape (nv,), optional
        The PD's gains, N m/rad and N m s/rad (default the paper's 3000 and 250).

    Raises
    ------
    ExoPinError
        A gain that is not positive and finite.
    """

    name = "pd_gravity"

    def __init__(self, robot: Robot, kp: float | Vector = PAPER_KP, kv: float | Vector = PAPER_KV) -> None:
        super().__init__(robot, kp, kv)
        self.model, self.data = robot.model, robot.model.createData()

    def feedforward(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        return pin.computeGeneralizedGravity(self.model, self.data, q)  # a new array, not data.g

    def feedforward_dq(self, q: Vector) -> Vector:
        return pin.computeGeneralizedGravityDerivatives(self.model, self.data, q).copy()


class Hybrid(PD):
    """The paper's controller (Figs 12-13): network feedforward + PD feedback.

    The feedforward is the network's torque for the desired motion and the subject,
    ``net([q_d, qd_d, qdd_d, height_m, mass_kg])``: it depends on the reference only, so the
    loop's stability is the PD's (eqs 45-48). Network and PD run as the network's single-sample
    kernel, one compiled call per tick (:meth:`exo_pin.networks.base.InverseDynamicsModel.fused`).
    On a robot with an actuator set the drives' known terms are added to the network's torque in
    closed form, (J_a - J_paper) qdd_d + tau_reducer(qd_d) (:meth:`exo_pin.leg.actuators.ActuatorSet.known_terms`):
    the networks learned the paper's leg, and need no retraining for a drive train.

    Parameters
    ----------
    robot : Robot
        Must carry its ``subject`` (height and mass are network inputs).
    kp, kv : float or array, optional
        The PD's gains, N m/rad and N m s/rad (default the paper's 3000 and 250).
    net : InverseDynamicsModel
        The network, resolved: a controller never reads a name or a folder
        (:func:`exo_pin.networks.resolve` does, e.g. ``resolve("lagrangian")``, the default shipped one).
        Its weights are copied: later training does not reach the controller.

    Raises
    ------
    ExoPinError
        No network, a name instead of one, a robot without its subject, or a network of another layout.
    """

    name = "hybrid"
    adds_load = True
    takes_network = True

    def __init__(self, robot: Robot, kp: float | Vector = PAPER_KP, kv: float | Vector = PAPER_KV,
                 net=None) -> None:
        from ..features import layout_for, pack_into, subject_row

        super().__init__(robot, kp, kv)
        if robot.subject is None:
            raise ExoPinError("hybrid: the robot has no subject (height and mass are the network's inputs); "
                             "load it with exo_pin.load_subject")
        if net is None or isinstance(net, (str, Path)):
            raise ExoPinError(f"hybrid: net must be a network, got {net!r}; resolve a shipped network's name or a "
                              "checkpoint folder with exo_pin.networks.resolve (e.g. resolve('lagrangian'))",
                              option="net")
        layout = layout_for(net.n_inputs, net.n_outputs)
        if layout.nv != robot.nv:
            raise ExoPinError(f"hybrid: the network maps {net.n_inputs} inputs to {net.n_outputs} torques; "
                             f"this robot of {robot.nv} joints needs a layout of {robot.nv} torques")
        self.mlp = net.fused()  # the network's weights, copied: net is not kept
        self._pack_into = pack_into
        self._subject = subject_row(robot.subject)
        self._x = np.empty(layout.n_inputs)
        self._ff = np.empty(robot.nv)
        # the tick of this subject with these gains, one compiled call (TickKernel.bind; compiled, or
        # loaded from numba's cache, now, not in the first control tick); the gains are read here, once
        self._tick, out = self.mlp.bind(self._subject, self.kp, self.kv)
        self._split, self._tau = (out[0], out[1]), out[2]  # views of the rows the tick fills
        for x in (self.kp, self.kv):
            x.flags.writeable = False
        self._drives = robot.actuators
        self.last_split = None

    def feedforward(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        self._pack_into(self._x, ref.q, ref.qd, ref.qdd, self._subject)
        ff = self.mlp(self._x, self._ff)
        if self._drives is not None:
            ff += self._drives.known_terms(ref.qd, ref.qdd)
        return ff

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        """One tick of the network's kernel with the PD (:meth:`exo_pin.networks.base.TickKernel.bind`).

        Parameters
        ----------
        t : float
            Time, s (unused: the feedforward depends on the reference only).
        q : ndarray, shape (nv,)
            Measured positions, rad.
        v : ndarray, shape (nv,)
            Measured velocities, rad/s.
        ref : Reference
            The desired motion at ``t``.

        Returns
        -------
        ndarray, shape (nv,)
            The torques, N m (a copy; ``last_split`` holds the controller's buffers, overwritten by the next tick).
        """
        if not (readable(q, v, ref) and self._tick(ref.q, ref.qd, ref.qdd, q, v)):  # converted, or refused
            q, v, ref = tick_vectors(self._shape, q, v, ref)
            self._tick(ref.q, ref.qd, ref.qdd, q, v)
        if self._drives is not None:
            known = self._drives.known_terms(ref.qd, ref.qdd)
            ff = self._split[0]
            ff += known
            self._tau += known
        self.last_split = self._split
        return self._tau.copy()
