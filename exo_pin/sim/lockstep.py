"""The closed loop of many robot stacks in lockstep: computed torque control (eq 44) of every robot of
every stack along its own trajectory, one ``pin.rnea``/``pin.aba`` call a step for all of them.

:func:`ctc_batch` is one stack on one trajectory; :func:`ctc_lockstep` many, each bit for bit as alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..controllers.ctc import DEFAULT_KP, DEFAULT_KV
from ..errors import ExoPinError
from ..leg.friction import StribeckFriction
from .stack_kernels import command as _command
from .stack_kernels import integrate as _integrate

if TYPE_CHECKING:  # annotations only
    from ..motion.trajectory import Trajectory
    from .stack import RobotStack, StackPart

__all__ = ["LockstepRun", "ctc_lockstep", "control_step", "CHECK_EVERY", "ctc_batch", "BatchRun"]


class LockstepRun(NamedTuple):
    """One job's closed-loop results (:func:`ctc_lockstep`).

    Parameters
    ----------
    tau : ndarray, shape (n, K, nv)
        The torques, N m; NaN after the point where a robot diverged.
    max_abs_error : ndarray, shape (K, nv)
        The largest ``|q_d - q|`` per robot and joint, rad.
    diverged : ndarray of bool, shape (K,)
        Per robot, whether it diverged.
    """

    tau: NDArray
    max_abs_error: NDArray[np.float64]
    diverged: NDArray[np.bool_]


CHECK_EVERY = 1024
"""Steps between a job's divergence checks, counted from its own first step (and one at its last)."""
_BLOCK_ELEMENTS = 1 << 18
"""The reference block's size, steps x coordinates running: 2 MB of each of q_d, qd_d, qdd_d."""


def control_step(trajectory: Trajectory) -> float:
    """The uniform sampling step of ``trajectory``.

    Parameters
    ----------
    trajectory : Trajectory
        A reference motion.

    Returns
    -------
    float
        Its step, s.

    Raises
    ------
    ExoPinError
        The motion is not uniformly sampled.
    """
    dt = np.diff(trajectory.t)
    h = float(dt[0])
    if not np.allclose(dt, h, rtol=1e-9, atol=0):
        raise ExoPinError("trajectory: must be uniformly sampled (resample it to the control rate)")
    return h


class _Job:
    """A job's data and, between blocks, its state (:func:`ctc_lockstep`)."""

    def __init__(self, index: int, stack: RobotStack, traj: Trajectory, dtype) -> None:
        if traj.q.shape[1] != stack.nv:
            raise ExoPinError(f"trajectory: {traj.q.shape[1]} joints for a stack of {stack.nv}")
        self.index, self.stack, self.traj, self.h = index, stack, traj, control_step(traj)
        self.n, self.K, self.size, self.k = traj.n, stack.k, stack.k * stack.nv, 0  # k: the job's next step
        self.q, self.v = np.tile(traj.q[0], stack.k), np.tile(traj.qd[0], stack.k)  # robots start on the reference
        self.max_err = np.zeros(self.size)
        self.tau = np.empty((traj.n, stack.k, stack.nv), dtype=dtype)
        self.diverged = np.zeros(stack.k, dtype=bool)

    def check(self, q: NDArray[np.float64], max_err: NDArray[np.float64], limit: float) -> bool:
        """ctc_batch's divergence check on the job's state and errors so far: True where a robot diverged."""
        if not np.all(np.isfinite(q)) or max_err.max() > limit:
            per_robot = max_err.reshape(self.K, -1).max(axis=1)
            self.diverged = ~np.isfinite(q).reshape(self.K, -1).all(axis=1) | ~(per_robot <= limit)
            return bool(self.diverged.any())
        return False


def ctc_lockstep(jobs: Sequence[tuple[RobotStack, Trajectory]], kp: float, kv: float, compensate_friction: bool = True,
                 runaway_error_rad: float = 1.0, dtype: type = np.float64,
                 max_robots: int | None = None) -> list[LockstepRun]:
    """Computed torque control (eq 44) of many stacks, each along its own trajectory, stepped together.

    Every job (a stack and a trajectory sampled at the control rate) runs as
    :func:`exo_pin.sim.lockstep.ctc_batch` documents: ``tau = rnea(q, v, a_cmd) + f(v)``,
    ``a = aba(q, v, tau - f(v))``, ``q += h v + h^2 a / 2``, ``v += h a``, robots starting on the
    reference, divergence checked every :data:`CHECK_EVERY` of the job's steps and at its last (a
    diverged job's torques after that point are NaN, its diverged robots flagged; it stops).
    Together: one state vector holds the robots of every running job; the command, the friction
    and the integrator are numpy operations on all of it (a Python loop over time, none over
    robots); each step calls ``pin.rnea`` and ``pin.aba`` once per part of each running stack
    (:meth:`RobotStack.parts`). All of it is element-wise IEEE arithmetic or the stack's own
    Pinocchio arithmetic, so each job's results are the bits of its run alone, whatever runs
    beside it (tested). Not one ``abaInParallel`` call for all: it runs ABA in the world
    convention, whose accelerations differ from ``pin.aba``'s (local) in the last bits.

    Parameters
    ----------
    jobs : sequence of (RobotStack, Trajectory)
        The stacks (plants and controllers' models) and their references, uniformly sampled.
    kp, kv : float
        Eq (44)'s gains in acceleration units, 1/s^2 and 1/s.
    compensate_friction : bool, optional
        Add each stack's friction at the measured velocity to the command.
    runaway_error_rad : float, optional
        Tracking error beyond which a robot counts as diverged, rad.
    dtype : numpy dtype, optional
        Of the recorded torques.
    max_robots : int, optional
        Robots stepped at a time: jobs start in the order given while the running ones hold fewer
        (one always runs), the next as soon as one ends. Default: all at once.

    Returns
    -------
    list of LockstepRun
        In the order of ``jobs``.

    Raises
    ------
    ExoPinError
        A trajectory not uniformly sampled, or with another number of joints than its stack.
    """
    todo = [_Job(i, stack, traj, dtype) for i, (stack, traj) in enumerate(jobs)]
    for friction in (True, False):  # a stack without friction has none in its plant: stepped apart
        pending = [j for j in todo if (j.stack.friction is not None) == friction]
        running: list[_Job] = []
        while pending or running:
            robots = sum(j.K for j in running)
            while pending and (not running or max_robots is None or robots + pending[0].K <= max_robots):
                running.append(pending.pop(0))
                robots += running[-1].K
            _Block(running, float(kp), float(kv), compensate_friction and friction, friction).run(float(runaway_error_rad))
            running = [j for j in running if j.k < j.n]
    return [LockstepRun(j.tau, j.max_err.reshape(j.K, -1).copy(), j.diverged) for j in todo]


class _Block:
    """The running jobs stepped together until the first of them ends (or a reference block is done).

    The state is laid out part-major: for each stack, for each of its parts (:meth:`RobotStack.parts`), the
    part's coordinates of each of its running jobs, one after the other, so that one ``rneaInParallel``
    call takes a part for all its jobs (columns of a Fortran-ordered view); ``pin.aba`` runs job by job.
    """

    def __init__(self, running: list[_Job], kp: float, kv: float, compensate: bool, friction: bool) -> None:
        self.jobs, self.kp, self.kv, self.compensate, self.friction = running, kp, kv, compensate, friction
        groups: dict[int, list[_Job]] = {}
        for j in running:
            groups.setdefault(id(j.stack), []).append(j)
        self.segs: dict[int, list[tuple[StackPart, slice]]] = {j.index: [] for j in running}  # each job's pieces
        spans, o = [], 0  # (stack, part index, its jobs, the part's span for all of them)
        for jobs in groups.values():
            for p, part in enumerate(jobs[0].stack.parts()):
                size = (part.stop - part.first) * jobs[0].stack.nv
                for j in jobs:
                    self.segs[j.index].append((part, slice(o, o + size)))
                    o += size
                spans.append((jobs[0].stack, p, jobs, slice(o - size * len(jobs), o)))
        N = o

        def gather(values) -> NDArray[np.float64]:  # per-job vectors (robot order) into the layout
            out = np.empty(N)
            for j in running:
                for part, sl in self.segs[j.index]:
                    out[sl] = values(j)[part.coords]
            return out

        self.q, self.v, self.max_err = gather(lambda j: j.q), gather(lambda j: j.v), gather(lambda j: j.max_err)
        # per coordinate (the same products as with one scalar step)
        self.h = gather(lambda j: np.full(j.size, j.h))
        self.half_h2 = gather(lambda j: np.full(j.size, 0.5 * j.h * j.h))
        if friction:  # every running robot's plant friction as one model, coordinate by coordinate
            self.plant_friction = StribeckFriction(*(gather(lambda j, key=key: getattr(j.stack.friction, key)) for key in
                                                     ("breakaway_torque", "coulomb_torque", "viscous", "breakaway_velocity")))
        self.L = L = min(min(j.n - j.k for j in running), max(16, min(CHECK_EVERY, _BLOCK_ELEMENTS // max(N, 1))))
        self.refs = [np.empty((L, N)) for _ in range(3)]
        for j in running:
            for part, sl in self.segs[j.index]:
                for out, ref in zip(self.refs, (j.traj.q, j.traj.qd, j.traj.qdd)):
                    out[:, sl].reshape(L, part.stop - part.first, -1)[:] = ref[j.k:j.k + L, None, :]
        self.log = np.empty((L, N), dtype=running[0].tau.dtype)
        self.a_cmd, self.tau, self.drive, self.acc = (np.empty(N) for _ in range(4))
        drive = self.drive if friction else self.tau
        cols = lambda x, sl, m: x[sl].reshape(m, -1).T  # noqa: E731 - a part's span as (coordinates, jobs)
        self.rnea = [(stack.pool(p), *(cols(x, sl, len(jobs)) for x in (self.q, self.v, self.a_cmd, self.tau)))
                     for stack, p, jobs, sl in spans]
        self.aba = [(part.model, part.data, self.q[sl], self.v[sl], drive[sl], self.acc[sl], j)
                    for stack, p, jobs, _ in spans for j in jobs for part, sl in self.segs[j.index][p:p + 1]]
        self.checks: dict[int, list[_Job]] = {}  # the block's steps after which a job is checked
        for j in running:
            for i in range((-(j.k + 1)) % CHECK_EVERY, L, CHECK_EVERY):
                if j.k + i < j.n - 1:
                    self.checks.setdefault(i, []).append(j)

    def of(self, j: _Job, x: NDArray) -> NDArray:
        """Job ``j``'s coordinates of the layout's vector ``x``, in its robots' order."""
        return np.concatenate([x[sl] for _, sl in self.segs[j.index]])

    def run(self, limit: float) -> None:
        """Step the block, check the jobs where due, record the torques and save the states."""
        stop = self.L
        for i in range(self.L):
            self.step(i, limit)
            dead = [j for j in self.checks.get(i, ()) if j.check(self.of(j, self.q), self.of(j, self.max_err), limit)]
            for j in dead:
                j.tau[j.k + i + 1:] = np.nan
                j.n = j.k + i + 1  # ends here
            if dead:
                stop = i + 1
                break
        for j in self.jobs:
            for part, sl in self.segs[j.index]:
                j.tau[j.k:j.k + stop, part.first:part.stop] = self.log[:stop, sl].reshape(stop, part.stop - part.first, -1)
            j.q, j.v, j.max_err = self.of(j, self.q), self.of(j, self.v), self.of(j, self.max_err)
            j.k += stop

    def step(self, i: int, limit: float) -> None:
        """Step ``i``: ctc_batch's operations, in its order, on every running robot at once."""
        q, v, a_cmd, tau = self.q, self.v, self.a_cmd, self.tau
        _command(self.refs[0][i], self.refs[1][i], self.refs[2][i], q, v, self.kp, self.kv, self.max_err, a_cmd)
        f = self.plant_friction.torque(v) if self.friction else None  # numpy's exp and tanh, as ctc_batch's
        for pool, qs, vs, acs, taus in self.rnea:  # pin.rnea's bits, a part's jobs in one call
            pin.rneaInParallel(1, pool, qs, vs, acs, taus)
        if self.compensate:
            tau += f
        self.log[i] = tau
        for j in self.jobs:  # a job's last step: checked before integrating, never integrated
            if j.k + i == j.n - 1:
                j.check(self.of(j, q), self.of(j, self.max_err), limit)
        if self.friction:
            np.subtract(tau, f, out=self.drive)
        for model, data, qs, vs, drs, accs, j in self.aba:
            if j.k + i < j.n - 1:
                accs[:] = pin.aba(model, data, qs, vs, drs)
        _integrate(q, v, self.acc, self.h, self.half_h2)


# ---------------------------------------------------------------- one stack on one trajectory
@dataclass(frozen=True, eq=False)
class BatchRun:
    """Closed-loop results of K robots along one reference, at the control rate.

    Parameters
    ----------
    tau : ndarray, shape (n, K, nv)
        Recorded controller torques, N m.
    max_abs_error : ndarray, shape (K, nv)
        Largest |q_d - q| per robot and joint, rad.
    diverged : ndarray of bool, shape (K,)
        Per robot.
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
    torques of a diverged batch after that point are NaN and the robots flagged. The loop is
    :func:`exo_pin.sim.lockstep.ctc_lockstep`'s (which also steps many stacks along many trajectories
    together, each bit for bit as here).

    Parameters
    ----------
    stack : RobotStack
        The K robots (the plant; also the controller's model).
    trajectory : Trajectory
        The reference, uniformly sampled at the control rate.
    kp, kv : float, optional
        Eq (44)'s gains in acceleration units, 1/s^2 and 1/s.
    compensate_friction : bool, optional
        Add the stack's friction at the measured velocity to the command.
    runaway_error_rad : float, optional
        Tracking error beyond which a robot counts as diverged, rad.
    dtype : numpy dtype, optional
        Of the recorded torques (``float32`` halves a data set's memory traffic).

    Returns
    -------
    BatchRun

    Raises
    ------
    ExoPinError
        A trajectory that is not uniformly sampled.
    """
    run = ctc_lockstep([(stack, trajectory)], kp, kv, compensate_friction, runaway_error_rad, dtype)[0]
    return BatchRun(run.tau, run.max_abs_error, run.diverged)
