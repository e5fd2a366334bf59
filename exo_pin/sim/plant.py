"""The simulated system: the true robot, its mass mismatch, sensor noise, torque limits and drives.

:class:`Plant` is what :func:`exo_pin.sim.simulator.simulate` integrates; :func:`mismatched_model` scales
a model's mass properties for the robustness study (Tables 4-5).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..leg.friction import StribeckFriction
from ..leg.model import Robot
from ..stance.load import StanceLoad
from ..util.arguments import of_type, real

__all__ = ["Plant", "mismatched_model"]

Vector = NDArray[np.float64]


def mismatched_model(model: pin.Model, mass_scale: float = 1.0, inertia_scale: float | None = None) -> pin.Model:
    """A copy of ``model`` whose link masses (and rotational inertias) are scaled.

    Parameters
    ----------
    model : pin.Model
        The model to copy (left unchanged).
    mass_scale : float, optional
        Factor on every link's mass; positive.
    inertia_scale : float, optional
        Factor on every link's rotational inertia about its centre of mass; positive. Defaults
        to ``mass_scale`` (a uniformly denser limb).

    Returns
    -------
    pin.Model
        The scaled copy; centres of mass unchanged.

    Raises
    ------
    ExoPinError
        A scale that is not positive.
    """
    if mass_scale <= 0 or (inertia_scale is not None and inertia_scale <= 0):
        raise ExoPinError("mass_scale, inertia_scale: must be positive")
    inertia_scale = mass_scale if inertia_scale is None else inertia_scale
    out = pin.Model(model)
    for i in range(1, out.njoints):
        I = out.inertias[i]
        out.inertias[i] = pin.Inertia(I.mass * mass_scale, I.lever, I.inertia * inertia_scale)
    return out


@dataclass(eq=False)
class Plant:
    """The simulated system.

    Parameters
    ----------
    robot : Robot
        The true robot (its model, armature and, by default, friction).
    friction : StribeckFriction or None, optional
        Plant joint friction (eq 40); defaults to ``robot.friction``, None for none.
    mass_scale, inertia_scale : float, optional
        Plant mass properties relative to ``robot`` (mismatch, :func:`mismatched_model`);
        ``inertia_scale`` defaults to ``mass_scale``.
    torque_limit : float or array_like, shape (nv,), or bool, optional
        Per-joint saturation, N m (``True`` for the URDF's effort limits; None or ``False``: none).
    noise_q, noise_v : float, optional
        Standard deviation of Gaussian sensor noise, rad and rad/s.
    seed : int, optional
        Seed of the sensor noise.
    load : StanceLoad, optional
        The stance leg's load (:class:`exo_pin.stance.load.StanceLoad`: a trial's pelvis motion and ground
        reaction), added to the plant's dynamics in every scheme; None (default): the hanging leg.
    human_share : float, optional
        The wearer's share of the motion's own joint torques (0 to 1; default 0, a wearer who cannot help): the
        plant gets ``human_share`` times the reference's inverse dynamics (with the load, without friction) at each
        sample, beside the drives' torque, and no controller knows it.

    Attributes
    ----------
    model : pin.Model
        The plant's model: ``robot.model``, or its mismatched copy.

    Raises
    ------
    ExoPinError
        A torque limit that is not positive; a scale, a noise level or a seed that is not a
        finite number in range (noise >= 0, scales > 0); ``robot`` not a :class:`~exo_pin.leg.model.Robot`.
    """

    robot: Robot
    friction: StribeckFriction | None | str = "robot"
    mass_scale: float = 1.0
    inertia_scale: float | None = None
    torque_limit: Vector | bool | None = None
    noise_q: float = 0.0
    noise_v: float = 0.0
    seed: int = 0
    load: StanceLoad | None = None
    human_share: float = 0.0
    model: pin.Model = field(init=False)

    def __post_init__(self) -> None:
        of_type("robot", self.robot, Robot)
        self.mass_scale = real("mass_scale", self.mass_scale, 0.0, lo_open=True)
        if self.inertia_scale is not None:
            self.inertia_scale = real("inertia_scale", self.inertia_scale, 0.0, lo_open=True)
        self.noise_q, self.noise_v = real("noise_q", self.noise_q, 0.0), real("noise_v", self.noise_v, 0.0)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ExoPinError(f"seed: expected a whole number >= 0, got {self.seed!r}")
        if self.load is not None:
            of_type("load", self.load, StanceLoad)
        self.human_share = real("human_share", self.human_share, 0.0, hi=1.0)
        if isinstance(self.friction, str):
            self.friction = self.robot.friction
        self.model = (self.robot.model if self.mass_scale == 1.0 and self.inertia_scale in (None, 1.0)
                      else mismatched_model(self.robot.model, self.mass_scale, self.inertia_scale))
        if self.torque_limit is True:
            self.torque_limit = np.array(self.robot.model.effortLimit, dtype=float)
        elif self.torque_limit is False:
            self.torque_limit = None
        if self.torque_limit is not None:
            self.torque_limit = np.broadcast_to(np.asarray(self.torque_limit, dtype=float), (self.model.nv,)).copy()
            if not np.all(self.torque_limit > 0):  # nan too
                raise ExoPinError("torque_limit: must be positive")

    @property
    def actuators(self):
        """The robot's actuator set (:mod:`exo_pin.leg.actuators`), or None: ideal torque sources."""
        return self.robot.actuators

    def deliver(self, tau: Vector, v: Vector) -> Vector:
        """The torque the drives deliver for a command ``tau`` at speed ``v``: the actuators' envelope.

        Parameters
        ----------
        tau : ndarray, shape (nv,)
            The command, N m.
        v : ndarray, shape (nv,)
            Joint velocities, rad/s.

        Returns
        -------
        ndarray, shape (nv,)
            N m (``tau`` itself without an actuator set).
        """
        return tau if self.robot.actuators is None else self.robot.actuators.saturate(tau, v)
