"""Many robots stepped together: one Pinocchio model holding every robot as its own subtree.

Pinocchio's ``rneaInParallel``/``abaInParallel`` batch many states of *one* model; a data set
needs many *subjects*, i.e. many models. :class:`RobotStack` joins K robots into a single model
(``pin.appendModel``, each robot a disjoint subtree of the universe), so one ``pin.rnea`` or
``pin.aba`` call advances all K robots, with per-robot results equal to the robot's own
model's to rounding (1e-15 relative; tested). The C++ cost per robot is that of the robot alone; the Python
overhead of a step is paid once for all K.

The closed loop on a stack, :func:`exo_pin.controllers.ctc.ctc_batch`, lives beside the controller
it batches; :func:`ideal_torques_batch` (open-loop inverse dynamics) is model-level and lives here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .errors import ExoPinError
from .friction import StribeckFriction

if TYPE_CHECKING:  # annotations only
    from .model import Robot
    from .motion.trajectory import Trajectory

__all__ = ["RobotStack", "ideal_torques_batch"]


def _prefixed(model: pin.Model, prefix: str) -> pin.Model:
    out = pin.Model(model)
    for i in range(1, out.njoints):
        out.names[i] = prefix + out.names[i]
    for i in range(out.nframes):
        frame = out.frames[i]
        if frame.name != "universe":
            frame.name = prefix + frame.name
            out.frames[i] = frame
    return out


class RobotStack:
    """K fixed-base robots with the same number of joints, as one Pinocchio model.

    Parameters
    ----------
    robots : sequence of Robot
        At least one; all with the same ``nv`` and ``nq == nv``.

    Attributes
    ----------
    robots : list of Robot
        The robots, in order.
    model : pin.Model
        The joint model; robot i owns velocity coordinates ``i*nv:(i+1)*nv``.
    nv : int
        Joints per robot.
    friction : StribeckFriction or None
        Per-joint friction tiled over the robots (``None`` if any robot has none).
    data : pin.Data
        A ``pin.Data`` of ``model``, reused by every call (one stack per thread).

    Raises
    ------
    ExoPinError
        No robots, or robots of different sizes.
    """

    def __init__(self, robots: Sequence[Robot]) -> None:
        if not robots:
            raise ExoPinError("robots: need at least one")
        nv = robots[0].nv
        if any(r.nv != nv or r.nq != nv for r in robots):
            raise ExoPinError("robots: all must have the same number of joints and nq == nv")
        self.robots = list(robots)
        self.nv = nv
        model = _prefixed(robots[0].model, "r0_")
        for i, r in enumerate(robots[1:], start=1):
            model = pin.appendModel(model, _prefixed(r.model, f"r{i}_"), 0, pin.SE3.Identity())
        model.armature = np.concatenate([r.model.armature for r in robots])  # appendModel drops it
        self.model = model
        # Data of a large multi-robot model is slow to allocate (seconds for 55 legs): make it once.
        self.data = model.createData()
        if all(r.friction is not None for r in robots):
            fr = [r.friction for r in robots]
            self.friction: StribeckFriction | None = StribeckFriction(
                *(np.concatenate([getattr(f, k) for f in fr])
                  for k in ("breakaway_torque", "coulomb_torque", "viscous", "breakaway_velocity"))
            )
        else:
            self.friction = None

    @property
    def k(self) -> int:
        """Number of robots."""
        return len(self.robots)


def ideal_torques_batch(stack: RobotStack, trajectory: Trajectory) -> NDArray[np.float64]:
    """rnea(q_d, qd_d, qdd_d) + f(qd_d) for every robot and sample, ``(n, K, nv)``: open-loop labels.

    Parameters
    ----------
    stack : RobotStack
        The K robots.
    trajectory : Trajectory
        The desired motion, ``nv`` joints.

    Returns
    -------
    ndarray, shape (n, K, nv)
        N m.
    """
    K, nv = stack.k, stack.nv
    data = stack.data
    out = np.empty((trajectory.n, K, nv))
    for k in range(trajectory.n):
        qd = np.tile(trajectory.qd[k], K)
        tau = pin.rnea(stack.model, data, np.tile(trajectory.q[k], K), qd, np.tile(trajectory.qdd[k], K))
        if stack.friction is not None:
            tau = tau + stack.friction.torque(qd)
        out[k] = tau.reshape(K, nv)
    return out
