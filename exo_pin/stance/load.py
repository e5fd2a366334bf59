"""The stance leg's load on a simulated plant (beyond the paper; issue 36, part 1): a trial's pelvis motion and
ground reaction as the extra bias torque they add to the fixed-base leg's dynamics.

On a pelvis whose motion is prescribed, with a wrench on the foot, the leg's joint rows of the free-flyer dynamics
(:class:`exo_pin.leg.loads.MovingBase`) read ``M(q) qdd + b(q, v) + d(t, q, v) = tau``, with ``M`` and ``b`` the
fixed-base leg's (the joint block of the free-flyer mass matrix is the fixed-base one) and

    d(t, q, v) = RNEA_free(base(t), q, v, 0, wrench(t))[joints] - b(q, v),

the pelvis's accelerations and velocities, gravity in the pelvis's axes less gravity upright, and the ground
reaction's ``-J^T F``. :class:`StanceLoad` holds the trial's (a pelvis motion that can be evaluated at any times, its
ground reaction's samples); :meth:`StanceLoad.sampled` evaluates the pelvis at a run's sample times (its splines, no
interpolation of rotations) and the ground reaction linearly between its samples, and the plant adds
:meth:`SampledLoad.bias` to ``b`` at each sample (held over the sample's substeps: a sampled load). The ground
reaction is the trial's, where the trial's foot was: a prescribed load, not a contact model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError
from ..leg.loads import BaseMotion, MovingBase, Wrench
from ..leg.stance_kernels import joint_wrench
from ..util.numba_cache import entry_point

__all__ = ["StanceLoad", "SampledLoad", "inverse_dynamics_along"]

Vector = NDArray[np.float64]


def _columns(t: Vector, ts: Vector, x: Vector) -> Vector:
    return np.column_stack([np.interp(t, ts, x[:, j]) for j in range(x.shape[1])])


@dataclass(frozen=True, eq=False)
class StanceLoad:
    """A trial's load on the leg: its pelvis's prescribed motion and the ground reaction on a frame of the foot.

    Parameters
    ----------
    pelvis_at : callable
        ``pelvis_at(times)``: the pelvis's motion at those times (a :class:`~exo_pin.motion.pelvis.PelvisMotion`).
    t : array_like, shape (n,)
        The ground reaction's sample times, s.
    force, point, moment : array_like, shape (n, 3)
        The wrench on ``frame``: in the world's axes with the point a world position (``world``), or in the
        frame's own axes.
    frame : str, optional
        The frame it acts on (``foot``; an insole's ``heel``).
    world : bool, optional
        As :class:`exo_pin.leg.loads.Wrench`.

    Raises
    ------
    ExoPinError
        Arrays that do not match the times.
    """

    pelvis_at: Callable
    t: ArrayLike
    force: ArrayLike
    point: ArrayLike
    moment: ArrayLike
    frame: str = "foot"
    world: bool = True

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        object.__setattr__(self, "t", t)
        for name in ("force", "point", "moment"):
            x = np.asarray(getattr(self, name), dtype=float)
            if x.shape != (t.size, 3):
                raise ExoPinError(f"{name}: expected ({t.size}, 3), got {x.shape}", option=name)
            object.__setattr__(self, name, x)

    def sampled(self, robot, times: ArrayLike, model: pin.Model | None = None) -> SampledLoad:
        """The load at a run's sample times, on the leg of ``robot`` (with ``model``'s inertias: a mismatched plant).

        Parameters
        ----------
        robot : Robot
            The leg.
        times : array_like, shape (m,)
            The run's sample times, inside the trial.
        model : pin.Model, optional
            The plant's model, if its inertias differ from the robot's (:func:`exo_pin.sim.plant.mismatched_model`).

        Returns
        -------
        SampledLoad

        Raises
        ------
        ExoPinError
            Times outside the trial.
        """
        times = np.asarray(times, dtype=float)
        if times[0] < self.t[0] - 1e-9 or times[-1] > self.t[-1] + 1e-9:
            raise ExoPinError(f"the run's {times[0]:g}-{times[-1]:g} s are outside the load's {self.t[0]:g}-"
                              f"{self.t[-1]:g} s", option="--grf")
        base = MovingBase(robot)
        if model is not None:  # the plant's inertias: the joints' bodies, after the free flyer's
            for j in range(1, model.njoints):
                base.model.inertias[j + 1] = model.inertias[j]
        pelvis = self.pelvis_at(times)
        wrench = tuple(_columns(times, self.t, x) for x in (self.force, self.point, self.moment))
        return SampledLoad(times, pelvis, wrench, self.frame, self.world, base, model if model is not None else
                           robot.model)


@dataclass(eq=False)
class SampledLoad:
    """:class:`StanceLoad` at a run's samples: :meth:`bias` adds to the fixed-base leg's ``b(q, v)`` at sample ``k``.

    Parameters
    ----------
    t : ndarray, shape (m,)
        The samples' times, s.
    pelvis : PelvisMotion
        The pelvis at those times.
    wrench : tuple of three ndarrays, shape (m, 3)
        Force, point and moment at those times.
    frame : str
        The foot's frame they act on.
    world : bool
        World or the frame's own axes.
    base : MovingBase
        The leg on its free-flyer root.
    model : pin.Model
        The fixed-base leg whose ``b`` the bias completes.
    """

    t: Vector
    pelvis: object
    wrench: tuple
    frame: str
    world: bool
    base: MovingBase
    model: pin.Model
    data: pin.Data = field(init=False)

    def __post_init__(self) -> None:
        self.data = self.model.createData()
        ff = [self.pelvis.at(k).free_flyer() for k in range(self.t.size)]  # once: the hot path reads these
        self.qb, self.vb, self.ab = (np.array([x[i] for x in ff]) for i in range(3))
        self.frames: dict = {}
        self.loaded = 0
        self.fext = pin.StdVec_Force()  # Pinocchio's own vector: a Python list is converted at every call
        for _ in range(self.base.model.njoints):
            self.fext.append(pin.Force.Zero())
        nv = self.model.nv
        self._qf, self._vf, self._af = np.zeros(7 + nv), np.zeros(6 + nv), np.zeros(6 + nv)  # the free flyer's
        self._w = np.zeros(6)
        self._wrench = entry_point(joint_wrench, np.eye(3), *(np.zeros(3),) * 4, self._w)

    def _frame(self, name: str) -> tuple[int, Vector, Vector]:
        """The frame's parent joint and its placement there (rotation, translation: the wrench kernel's)."""
        if name not in self.frames:
            frame = self.base.model.frames[self.base.model.getFrameId(name)]
            self.frames[name] = (frame.parentJoint, np.ascontiguousarray(frame.placement.rotation),
                                 np.ascontiguousarray(frame.placement.translation))
        return self.frames[name]

    def free_bias(self, qb: Vector, vb: Vector, ab: Vector, q: Vector, v: Vector, force: Vector, point: Vector,
                  moment: Vector, world: bool, frame: str | None = None) -> Vector:
        """The bias for a pelvis given as its free-flyer (q, v, a) and one wrench on a frame (world or its own axes):
        one forward kinematics, one free-flyer RNEA and one fixed-base ``b`` (the known terms' tick).

        Parameters
        ----------
        qb, vb, ab : ndarray
            The free flyer's position (7), twist (6) and spatial acceleration (6).
        q, v : ndarray, shape (nv,)
            The leg's state.
        force, point, moment : ndarray, shape (3,)
            The wrench.
        world : bool
            In the world's axes (the point a world position), or the frame's own.
        frame : str, optional
            The frame (default :attr:`frame`).

        Returns
        -------
        ndarray, shape (nv,)
        """
        model, data = self.base.model, self.base.data
        joint, R, p0 = self._frame(frame or self.frame)
        qf, vf, af = self._qf, self._vf, self._af
        qf[:7], qf[7:], vf[:6], vf[6:], af[:6] = qb, q, vb, v, ab
        if world:  # the wrench into the joint's frame: R^T (x - p) of its world pose
            pin.forwardKinematics(model, data, qf)
            oMi = data.oMi[joint]
            R, p0 = np.ascontiguousarray(oMi.rotation.T), -(oMi.rotation.T @ oMi.translation)
        self._wrench(R, p0, force, point, moment, self._w)
        self.fext[self.loaded] = pin.Force.Zero()  # one wrench at a time: the last one's joint cleared
        self.fext[joint], self.loaded = pin.Force(self._w), joint
        tau = pin.rnea(model, data, qf, vf, af, self.fext)[6:]
        return tau - pin.nonLinearEffects(self.model, self.data, q, v)

    def base_motion(self, k: int) -> BaseMotion:
        """The pelvis at sample ``k``.

        Parameters
        ----------
        k : int

        Returns
        -------
        BaseMotion
        """
        return self.pelvis.at(k)

    def wrenches(self, k: int) -> list[Wrench]:
        """The ground reaction at sample ``k``.

        Parameters
        ----------
        k : int

        Returns
        -------
        list of Wrench
        """
        f, p, m = (x[k] for x in self.wrench)
        return [Wrench(self.frame, f, p, m, self.world)]

    def bias(self, k: int, q: Vector, v: Vector) -> Vector:
        """``d(t_k, q, v)`` of the module docstring, N m.

        Parameters
        ----------
        k : int
            The sample.
        q, v : ndarray, shape (nv,)
            The leg's state.

        Returns
        -------
        ndarray, shape (nv,)
        """
        f, p, m = (x[k] for x in self.wrench)
        return self.free_bias(self.qb[k], self.vb[k], self.ab[k], q, v, f, p, m, self.world)


def inverse_dynamics_along(model: pin.Model, q: Vector, qd: Vector, qdd: Vector, load: SampledLoad | None = None) -> Vector:
    """A motion's own inverse dynamics, sample by sample: ``rnea(q, qd, qdd)`` on ``model`` plus, on the ground, the
    load's bias at the motion's state (no friction): the ideal torques, the wearer's and the drives' demand share it.

    Parameters
    ----------
    model : pin.Model
        The leg.
    q, qd, qdd : ndarray, shape (n, nv)
        The motion at the load's samples.
    load : SampledLoad, optional
        The stance load at those samples.

    Returns
    -------
    ndarray, shape (n, nv)
        N m.
    """
    data = model.createData()
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd)]).reshape(np.shape(q))
    if load is not None:
        tau = tau + np.array([load.bias(k, a, b) for k, (a, b) in enumerate(zip(q, qd))]).reshape(tau.shape)
    return tau
