"""Many robots stepped together: one Pinocchio model holding every robot as its own subtree.

Pinocchio's ``rneaInParallel``/``abaInParallel`` batch many states of *one* model; a data set
needs many *subjects*, i.e. many models. :class:`RobotStack` joins K robots into a single model
(``pin.appendModel``, each robot a disjoint subtree of the universe), so one ``pin.rnea`` or
``pin.aba`` call advances all K robots, with per-robot results equal to the robot's own
model's to rounding (1e-15 relative; tested). The C++ cost per robot is that of the robot alone; the Python
overhead of a step is paid once for all K.

The closed loop on a stack, :func:`exo_pin.sim.lockstep.ctc_batch`, lives beside the controller
it batches; :func:`ideal_torques_batch` (open-loop inverse dynamics) is model-level and lives here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..leg.friction import StribeckFriction

if TYPE_CHECKING:  # annotations only
    from ..leg.model import Robot
    from ..motion.trajectory import Trajectory

__all__ = ["RobotStack", "StackPart", "PART_ROBOTS", "ideal_torques_batch", "IDEAL_BLOCK"]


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
        A ``pin.Data`` of ``model``, reused by every call (one stack per thread); made on first
        use (seconds for 55 legs: the batched loops run on :meth:`parts` instead).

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
        # Data of a large multi-robot model is slow to allocate (seconds for 55 legs): made on first use.
        self._data: pin.Data | None = None
        self._parts: list[StackPart] | None = None
        self._pools: dict[int, pin.ModelPool] = {}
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

    @property
    def data(self) -> pin.Data:
        if self._data is None:
            self._data = self.model.createData()
        return self._data

    def parts(self) -> list[StackPart]:
        """The stack as consecutive models of at most :data:`PART_ROBOTS` robots each, made once.

        Each part holds its robots with the stack's own parameters, copied joint by joint
        (``pin.appendModel`` rounds a robot's inertias by the appends that follow it, so a
        robot's parameters in a stack depend on the stack): ``pin.rnea`` and ``pin.aba`` of a
        part give, bit for bit, the stack's own results for its robots (tested), and a part's
        ``pin.Data`` is made in milliseconds where the whole stack's takes seconds.

        Returns
        -------
        list of StackPart
        """
        if self._parts is None:
            self._parts = []
            big = self.model
            for a in range(0, self.k, PART_ROBOTS):
                b = min(a + PART_ROBOTS, self.k)
                if a == 0 and b == self.k:
                    model = big
                else:
                    model = _prefixed(self.robots[a].model, f"r{a}_")
                    for i in range(a + 1, b):
                        model = pin.appendModel(model, _prefixed(self.robots[i].model, f"r{i}_"), 0, pin.SE3.Identity())
                    first = 1 + sum(r.model.njoints - 1 for r in self.robots[:a])  # robot a's first joint in the stack
                    for j in range(1, model.njoints):
                        model.jointPlacements[j] = big.jointPlacements[first + j - 1]
                        model.inertias[j] = big.inertias[first + j - 1]
                    v = slice(a * self.nv, b * self.nv)
                    for key in ("armature", "rotorInertia", "rotorGearRatio", "friction", "damping"):
                        setattr(model, key, getattr(big, key)[v].copy())
                    model.gravity = big.gravity
                self._parts.append(StackPart(model, model.createData(), a, b, slice(a * self.nv, b * self.nv)))
        return self._parts

    def pool(self, part: int) -> pin.ModelPool:
        """A one-thread ``pin.ModelPool`` of part ``part`` (:meth:`parts`), for Pinocchio's batched calls; made once."""
        if part not in self._pools:
            self._pools[part] = pin.ModelPool(self.parts()[part].model, 1)
        return self._pools[part]


class StackPart(NamedTuple):
    """Robots ``first:stop`` of a :class:`RobotStack` as a model of their own (:meth:`RobotStack.parts`).

    Parameters
    ----------
    model : pin.Model
        The part's robots with the stack's parameters.
    data : pin.Data
        Its data.
    first, stop : int
        The robots it holds.
    coords : slice
        Its velocity coordinates in the stack's.
    """

    model: pin.Model
    data: pin.Data
    first: int
    stop: int
    coords: slice


PART_ROBOTS = 14
"""Robots per model of :meth:`RobotStack.parts` (a 14-leg model's data is made in milliseconds)."""


def ideal_torques_batch(stack: RobotStack, trajectory: Trajectory) -> NDArray[np.float64]:
    """rnea(q_d, qd_d, qdd_d) + f(qd_d) for every robot and sample, ``(n, K, nv)``: open-loop labels.

    The samples go through ``pin.rneaInParallel`` (one thread) by blocks of
    :data:`IDEAL_BLOCK` on each of the stack's :meth:`~RobotStack.parts`: the bits of
    ``pin.rnea`` on the whole stack, sample by sample (tested).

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
    K, nv, n = stack.k, stack.nv, trajectory.n
    out = np.empty((n, K, nv))
    for b0 in range(0, n, IDEAL_BLOCK):
        s = slice(b0, min(b0 + IDEAL_BLOCK, n))
        m = s.stop - s.start
        for i, part in enumerate(stack.parts()):
            k = part.stop - part.first
            # (k nv, m) in Fortran order: one column per sample, as rneaInParallel takes them.
            q, v, a = (np.tile(x[s], (1, k)).T for x in (trajectory.q, trajectory.qd, trajectory.qdd))
            tau = np.empty((k * nv, m), order="F")
            pin.rneaInParallel(1, stack.pool(i), q, v, a, tau)
            out[s, part.first:part.stop] = tau.T.reshape(m, k, nv)
        if stack.friction is not None:
            out[s] += stack.friction.torque(np.tile(trajectory.qd[s], (1, K))).reshape(m, K, nv)
    return out


IDEAL_BLOCK = 4096
"""Samples per ``rneaInParallel`` call of :func:`ideal_torques_batch`."""
