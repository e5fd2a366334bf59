"""Many robots stepped together: one Pinocchio model holding every robot as its own subtree.

Pinocchio's ``rneaInParallel``/``abaInParallel`` batch many states of *one* model; a data set
needs many *subjects*, i.e. many models. :class:`RobotStack` joins K robots into a single model
(``pin.appendModel``, each robot a disjoint subtree of the universe), so one ``pin.rnea`` or
``pin.aba`` call advances all K closed loops, with per-robot results equal to the robot's own
model's to rounding (1e-15 relative; tested). The C++ cost per robot is that of the robot alone; the Python
overhead of a step is paid once for all K.

:func:`ctc_batch` runs eq (44) (with friction compensation) on all robots along one reference
with the ``explicit`` scheme of :mod:`exo_pin.simulate`, so each robot's run equals
``simulate(ComputedTorque(robot), Plant(robot), trajectory, scheme="explicit")``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .controllers.ctc import DEFAULT_KP, DEFAULT_KV
from .friction import StribeckFriction
from .model import Robot
from .trajectory import Trajectory

__all__ = ["RobotStack", "BatchRun", "ctc_batch", "ideal_torques_batch"]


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

    Attributes:
        robots: the robots, in order.
        model: the joint model; robot i owns velocity coordinates ``i*nv:(i+1)*nv``.
        nv: joints per robot.
        friction: per-joint friction tiled over the robots (``None`` if any robot has none).
        data: a ``pin.Data`` of ``model``, reused by every call (one stack per thread).
    """

    def __init__(self, robots: Sequence[Robot]) -> None:
        if not robots:
            raise ValueError("robots: need at least one")
        nv = robots[0].nv
        if any(r.nv != nv or r.nq != nv for r in robots):
            raise ValueError("robots: all must have the same number of joints and nq == nv")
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


@dataclass(frozen=True, eq=False)
class BatchRun:
    """Closed-loop results of K robots along one reference, at the control rate.

    Attributes:
        tau: recorded controller torques, ``(n, K, nv)``, N m.
        max_abs_error: largest |q_d - q| per robot and joint, ``(K, nv)``, rad.
        diverged: per robot.
    """

    tau: NDArray[np.float64]
    max_abs_error: NDArray[np.float64]
    diverged: NDArray[np.bool_]


def ctc_batch(stack: RobotStack, trajectory: Trajectory, kp: float = DEFAULT_KP, kv: float = DEFAULT_KV,
              compensate_friction: bool = True, runaway_error_rad: float = 1.0,
              dtype: type = np.float64) -> BatchRun:
    """Computed torque control (eq 44) of every robot of ``stack`` along ``trajectory``.

    The trajectory must already be sampled at the control rate (uniform ``t``). Each step:
    ``tau = rnea(q, v, a_cmd) + f(v)``, ``a = aba(q, v, tau - f(v))``, then
    ``q += h v + h^2 a / 2``, ``v += h a`` (the ``explicit`` scheme; CTC's error poles at
    -sqrt(kp) are far from stiff at control rates). Robots start on the reference. Divergence
    (non-finite state, error above ``runaway_error_rad``) is checked every 1,024 steps; the
    torques of a diverged batch after that point are NaN and the robots flagged.
    """
    dt = np.diff(trajectory.t)
    h = float(dt[0])
    if not np.allclose(dt, h, rtol=1e-9, atol=0):
        raise ValueError("trajectory: must be uniformly sampled (resample it to the control rate)")
    K, nv, n = stack.k, stack.nv, trajectory.n
    model, data = stack.model, stack.data
    fr = stack.friction if compensate_friction else None
    plant_fr = stack.friction
    kp, kv = float(kp), float(kv)
    q = np.tile(trajectory.q[0], K)
    v = np.tile(trajectory.qd[0], K)
    tau_log = np.empty((n, K, nv), dtype=dtype)  # float32 halves a data set's memory traffic
    max_err = np.zeros(K * nv)
    diverged = np.zeros(K, dtype=bool)
    err, a_cmd = np.empty(K * nv), np.empty(K * nv)
    half_h2 = 0.5 * h * h
    block = 1024
    for b0 in range(0, n, block):
        # The reference of the next steps, tiled over the robots once per block.
        qr = np.tile(trajectory.q[b0:b0 + block], (1, K))
        vr = np.tile(trajectory.qd[b0:b0 + block], (1, K))
        ar = np.tile(trajectory.qdd[b0:b0 + block], (1, K))
        for i in range(qr.shape[0]):
            k = b0 + i
            np.subtract(qr[i], q, out=err)
            np.maximum(max_err, np.abs(err), out=max_err)
            np.subtract(vr[i], v, out=a_cmd)
            a_cmd *= kv
            a_cmd += ar[i]
            a_cmd += kp * err
            f_plant = plant_fr.torque(v) if plant_fr is not None else None
            tau = pin.rnea(model, data, q, v, a_cmd)
            if fr is not None:
                tau = tau + f_plant
            tau_log[k] = tau.reshape(K, nv)
            if k == n - 1:
                break
            drive = tau - f_plant if plant_fr is not None else tau
            a = pin.aba(model, data, q, v, drive)
            q = q + h * v + half_h2 * a
            v = v + h * a
        if not np.all(np.isfinite(q)) or max_err.max() > runaway_error_rad:
            per_robot = max_err.reshape(K, nv).max(axis=1)
            diverged = ~np.isfinite(q).reshape(K, nv).all(axis=1) | ~(per_robot <= runaway_error_rad)
            if diverged.any():
                tau_log[k + 1:] = np.nan
                break
    max_err = max_err.reshape(K, nv)
    return BatchRun(tau_log, max_err, diverged)


def ideal_torques_batch(stack: RobotStack, trajectory: Trajectory) -> NDArray[np.float64]:
    """rnea(q_d, qd_d, qdd_d) + f(qd_d) for every robot and sample, ``(n, K, nv)``: open-loop labels."""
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
