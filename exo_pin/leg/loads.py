"""The leg under external loads and on a moving pelvis (beyond the paper: the stance leg).

The paper's leg hangs from a fixed pelvis. In walking the stance foot carries the body: the ground
reaction (a force at the centre of pressure and a free moment about the vertical) sets the joint
moments, and the pelvis accelerates and turns. Both go through Pinocchio, not by hand:

* :class:`Wrench`: a force, its point of application and a free moment on a named frame (``foot``,
  ``heel``, ``toe``), expressed in the base frame (``pelvis``, REP-103: x forward, y left, z up) or in
  the frame's own axes. :func:`joint_forces` turns wrenches into Pinocchio's ``fext`` (one spatial
  force per joint, in the joint's frame), which RNEA and ABA take: tau = M a + V + G - sum J_i^T F_i.
* :class:`MovingBase`: the leg on a pelvis whose motion is prescribed (pose, twist, acceleration in the
  world frame), as a free-flyer root: the joint rows of the free-flyer model's RNEA are the leg's
  torques, so the pelvis's linear and angular accelerations, and gravity in the pelvis's axes, reach
  the joints exactly.

Sign: a wrench is what the environment applies to the leg (the ground pushing the foot up is +z).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError
from .dynamics import _check_pair, _vec
from .friction import StribeckFriction

__all__ = ["Wrench", "joint_forces", "loaded_inverse_dynamics", "loaded_forward_dynamics", "BaseMotion", "MovingBase"]

Vector = NDArray[np.float64]


@dataclass(frozen=True)
class Wrench:
    """A load the environment applies to the leg: a force at a point, and a free moment.

    Parameters
    ----------
    frame : str
        The frame of the model the load acts on (``foot``, ``heel``, ``toe``, a link).
    force : array_like, shape (3,)
        The force, N.
    point : array_like, shape (3,), optional
        Where it acts, m (default the frame's origin).
    moment : array_like, shape (3,), optional
        A free moment (a torque about the point, such as the ground's about the vertical), N m.
    world : bool, optional
        True (default): force, point and moment are in the base frame's axes and the point is a position in
        the base frame; False: all three in the frame's own axes, the point relative to its origin.

    Raises
    ------
    ExoPinError
        A vector that is not three finite numbers, or a frame name that is not text.
    """

    frame: str
    force: ArrayLike
    point: ArrayLike | None = None
    moment: ArrayLike | None = None
    world: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.frame, str):
            raise ExoPinError(f"frame: expected a frame's name, got {type(self.frame).__name__}", option="frame")
        for name in ("force", "point", "moment"):
            value = getattr(self, name)
            if value is None and name != "force":
                value = np.zeros(3)
            arr = _vec(value, 3, name)
            if not np.all(np.isfinite(arr)):
                raise ExoPinError(f"{name}: must be finite, got {arr.tolist()}", option=name)
            object.__setattr__(self, name, arr)


def _frame_id(model: pin.Model, name: str) -> int:
    if not model.existFrame(name):
        names = sorted({f.name for f in model.frames})
        raise ExoPinError(f"frame: {name!r} is not a frame of the model; it has {', '.join(names)}", option="frame")
    return model.getFrameId(name)


def joint_forces(model: pin.Model, data: pin.Data, q: ArrayLike, wrenches: Sequence[Wrench]) -> list[pin.Force]:
    """The wrenches as Pinocchio's ``fext``: one spatial force per joint, in the joint's local frame.

    Each wrench is moved to its frame's parent joint: f = (F, p x F + m) about the joint's origin in its axes,
    with the point p and the vectors taken from the base frame through the joint's placement at ``q``
    (``world=True``) or from the frame's placement on its joint (``world=False``).

    Parameters
    ----------
    model : pin.Model
        The leg's model (a fixed base: the base frame is the world).
    data : pin.Data
        Its workspace; its joint placements are updated at ``q``.
    q : array_like, shape (nq,)
        Joint positions, rad.
    wrenches : sequence of Wrench
        The loads.

    Returns
    -------
    list of pin.Force
        ``model.njoints`` forces (the universe's first, zero).

    Raises
    ------
    ExoPinError
        A wrench on a frame the model lacks, or ``q`` not ``nq`` numbers.
    """
    _check_pair(model, data)
    pin.forwardKinematics(model, data, _vec(q, model.nq, "q"))
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for w in wrenches:
        frame = model.frames[_frame_id(model, w.frame)]
        joint = frame.parentJoint
        if w.world:  # the base frame's vectors and point into the joint's frame
            oMi = data.oMi[joint]
            force, moment = oMi.rotation.T @ w.force, oMi.rotation.T @ w.moment
            point = oMi.actInv(w.point)
        else:  # the frame's own axes and origin, placed on the joint
            jMf = frame.placement
            force, moment = jMf.rotation @ w.force, jMf.rotation @ w.moment
            point = jMf.act(w.point)
        fext[joint] = fext[joint] + pin.Force(force, np.cross(point, force) + moment)
    return fext


def loaded_inverse_dynamics(model: pin.Model, data: pin.Data, q: ArrayLike, v: ArrayLike, a: ArrayLike,
                            wrenches: Sequence[Wrench] = (), friction: StribeckFriction | None = None) -> Vector:
    """Joint torques under external loads: tau = M a + V + G - sum J^T F (+ friction, eq 41), by RNEA.

    Parameters
    ----------
    model : pin.Model
        The leg's model.
    data : pin.Data
        Its workspace.
    q, v, a : array_like
        Joint positions, velocities and accelerations (rad, rad/s, rad/s^2).
    wrenches : sequence of Wrench, optional
        What the environment applies (the ground reaction on the foot).
    friction : StribeckFriction, optional
        Joint friction added at ``v``.

    Returns
    -------
    ndarray, shape (nv,)
        The torques the joints must deliver, N m.

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import load_subject
    >>> from exo_pin.leg.loads import Wrench, loaded_inverse_dynamics
    >>> leg = load_subject(geometry=False)
    >>> model, data, z = leg.model, leg.create_data(), np.zeros(7)
    >>> tau = loaded_inverse_dynamics(model, data, z, z, z, [Wrench("foot", [0.0, 0.0, 700.0], moment=[0, 0, 5.0])])
    >>> round(float(tau[2]), 6)   # the free moment about the vertical reaches the hip's rotation axis
    -5.0
    """
    fext = joint_forces(model, data, q, wrenches)
    tau = np.array(pin.rnea(model, data, _vec(q, model.nq, "q"), _vec(v, model.nv, "v"), _vec(a, model.nv, "a"), fext))
    if friction is not None:
        tau += friction.torque(v)
    return tau


def loaded_forward_dynamics(model: pin.Model, data: pin.Data, q: ArrayLike, v: ArrayLike, tau: ArrayLike,
                            wrenches: Sequence[Wrench] = (), friction: StribeckFriction | None = None) -> Vector:
    """Joint accelerations under external loads, by ABA: the inverse of :func:`loaded_inverse_dynamics`.

    Parameters
    ----------
    model : pin.Model
        The leg's model.
    data : pin.Data
        Its workspace.
    q, v : array_like
        Joint positions and velocities.
    tau : array_like, shape (nv,)
        The drive torques, N m.
    wrenches : sequence of Wrench, optional
        What the environment applies.
    friction : StribeckFriction, optional
        Joint friction, subtracted from ``tau`` at ``v``.

    Returns
    -------
    ndarray, shape (nv,)
        The accelerations, rad/s^2.
    """
    fext = joint_forces(model, data, q, wrenches)
    v = _vec(v, model.nv, "v")
    drive = _vec(tau, model.nv, "tau")
    if friction is not None:
        drive = drive - friction.torque(v)
    return np.array(pin.aba(model, data, _vec(q, model.nq, "q"), v, drive, fext))


@dataclass(frozen=True)
class BaseMotion:
    """The pelvis's motion at one instant, in the world frame (REP-103: x forward, y left, z up).

    Parameters
    ----------
    rotation : array_like, shape (3, 3), optional
        The pelvis frame's axes in the world (default upright).
    position : array_like, shape (3,), optional
        The hip centre (the pelvis frame's origin), m.
    velocity, angular_velocity : array_like, shape (3,), optional
        Its linear velocity (m/s) and angular velocity (rad/s), world axes.
    acceleration, angular_acceleration : array_like, shape (3,), optional
        Its linear acceleration (the second derivative of ``position``, m/s^2) and angular
        acceleration (rad/s^2), world axes.
    """

    rotation: ArrayLike = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    position: ArrayLike = (0.0, 0.0, 0.0)
    velocity: ArrayLike = (0.0, 0.0, 0.0)
    angular_velocity: ArrayLike = (0.0, 0.0, 0.0)
    acceleration: ArrayLike = (0.0, 0.0, 0.0)
    angular_acceleration: ArrayLike = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        R = np.asarray(self.rotation, dtype=float)
        if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise ExoPinError("rotation: expected a 3x3 rotation matrix", option="rotation")
        object.__setattr__(self, "rotation", R)
        for name in ("position", "velocity", "angular_velocity", "acceleration", "angular_acceleration"):
            object.__setattr__(self, name, _vec(getattr(self, name), 3, name))

    def free_flyer(self) -> tuple[Vector, Vector, Vector]:
        """The free-flyer joint's (q, v, a): position and quaternion; body twist and its derivative, in the
        pelvis's axes (Pinocchio's convention: a = d/dt of the body twist, the spatial acceleration)."""
        R = self.rotation
        quat = pin.Quaternion(R).coeffs()  # x, y, z, w
        v_lin, w = R.T @ self.velocity, R.T @ self.angular_velocity
        a_lin = R.T @ self.acceleration - np.cross(w, v_lin)  # classical -> spatial
        return (np.concatenate([self.position, quat]), np.concatenate([v_lin, w]),
                np.concatenate([a_lin, R.T @ self.angular_acceleration]))


class MovingBase:
    """The leg on a pelvis whose motion is prescribed: the robot's URDF with a free-flyer root.

    Parameters
    ----------
    robot : Robot
        The leg (its URDF and armature).

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import load_subject
    >>> from exo_pin.leg.loads import BaseMotion, MovingBase
    >>> leg = load_subject(geometry=False)
    >>> base, z = MovingBase(leg), np.zeros(7)
    >>> still = base.inverse_dynamics(BaseMotion(), z, z, z)
    >>> rising = base.inverse_dynamics(BaseMotion(acceleration=[0.0, 0.0, 9.81]), z, z, z)
    >>> bool(np.allclose(rising, 2 * still))     # accelerating up at g: the leg weighs twice as much
    True
    """

    def __init__(self, robot) -> None:
        self.robot = robot
        self.model = pin.buildModelFromXML(robot.urdf, pin.JointModelFreeFlyer())
        if self.model.nv != robot.model.nv + 6:
            raise ExoPinError("robot: its URDF does not rebuild into the same joints under a free-flyer root")
        armature = np.array(self.model.armature)
        armature[6:] = robot.model.armature
        self.model.armature = armature
        self.model.gravity = robot.model.gravity
        self.data = self.model.createData()

    def inverse_dynamics(self, base: BaseMotion, q: ArrayLike, v: ArrayLike, a: ArrayLike,
                         wrenches: Sequence[Wrench] = (), friction: StribeckFriction | None = None) -> Vector:
        """The leg's joint torques with the pelvis moving as ``base`` says: the joint rows of the free-flyer RNEA.

        Parameters
        ----------
        base : BaseMotion
            The pelvis's pose, twist and acceleration.
        q, v, a : array_like, shape (nv,)
            The leg's joint positions, velocities and accelerations.
        wrenches : sequence of Wrench, optional
            Loads on the leg; ``world=True`` ones are in the world frame (not the pelvis's).
        friction : StribeckFriction, optional
            Joint friction added at ``v``.

        Returns
        -------
        ndarray, shape (nv,)
            The joint torques, N m.
        """
        nv = self.robot.model.nv
        qb, vb, ab = base.free_flyer()
        qf = np.concatenate([qb, _vec(q, nv, "q")])
        vf, af = np.concatenate([vb, _vec(v, nv, "v")]), np.concatenate([ab, _vec(a, nv, "a")])
        fext = joint_forces(self.model, self.data, qf, wrenches)
        tau = np.array(pin.rnea(self.model, self.data, qf, vf, af, fext))[6:]
        if friction is not None:
            tau += friction.torque(np.asarray(v, dtype=float))
        return tau
