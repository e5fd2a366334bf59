"""Tasks of the data set (a worker's job): a motion for a block of subjects, closed loop.

A computed torque controller (eq 44 with friction compensation, as
:func:`exo_pin.sim.lockstep.ctc_batch`) drives all the task's subjects at once through one
Pinocchio model (:class:`~exo_pin.sim.stack.RobotStack`); the desired motion and the controller's
torques are recorded at the control rate. A states block (no trajectory) is labelled open loop
with the ideal inverse dynamics plus friction. :func:`compute_tasks` computes a batch of tasks
(pieces, :mod:`.lockstep`) with their closed loops stepped together
(:func:`~exo_pin.sim.lockstep.ctc_lockstep`); each task's result is the same bits as
:func:`compute_task` gives it alone. Workers only compute; the caller writes the store.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..features import LEG, subject_row
from ..leg.model import load_subject
from ..leg.subject import Subject
from ..motion.trajectory import Trajectory
from ..sim.lockstep import BatchRun, ctc_lockstep
from ..sim.stack import RobotStack, ideal_torques_batch
from .plan import Task
from .stats import run_moments

__all__ = ["TaskResult", "compute_task", "compute_tasks"]


@dataclass
class TaskResult:
    """What a task sends back: the shared reference, its subjects and their torques, and summaries.

    Parameters
    ----------
    index : int
        The task's number.
    reference : ndarray of float32, shape (n, 3 nv)
        q_d, qd_d, qdd_d, shared by the task's runs.
    subjects : ndarray of float32, shape (K, 2)
        height_m, mass_kg.
    torques : ndarray of float32, shape (n, K, nv)
        The labels, N m.
    max_error_deg : ndarray of float32, shape (K, nv)
        Largest tracking error, deg (zero for open-loop labels).
    ideal_rms_nm : ndarray of float32, shape (K, nv)
        RMS distance of the labels from the ideal inverse dynamics, N m.
    moments : ndarray of float64, shape (K, 1 + n_inputs + nv, 1 + n_inputs + nv)
        Per run (:func:`~exo_pin.dataset.stats.run_moments`).
    diverged : ndarray of bool, shape (K,)
        Per run.
    seconds : float, optional
        The task's computing time, s.
    """

    index: int
    reference: NDArray[np.float32]    # (n, 3 nv): q_d, qd_d, qdd_d, shared by the task's runs
    subjects: NDArray[np.float32]     # (K, 2): height_m, mass_kg
    torques: NDArray[np.float32]      # (n, K, nv)
    max_error_deg: NDArray[np.float32]  # (K, nv)
    ideal_rms_nm: NDArray[np.float32]   # (K, nv)
    moments: NDArray[np.float64]      # (K, 1 + n_inputs + nv, same)
    diverged: NDArray[np.bool_]
    seconds: float = 0.0


_STACKS: dict = {}
_ROBOTS: dict = {}


def _robot(height_in: float, weight_lb: float, coefficients: str, actuators: str = "none"):
    """A subject's leg, kept for the pieces that follow (a task's pieces share its subjects)."""
    key = (height_in, weight_lb, coefficients, actuators)
    if key not in _ROBOTS:
        if len(_ROBOTS) >= 64:
            _ROBOTS.pop(next(iter(_ROBOTS)))
        _ROBOTS[key] = load_subject(Subject.from_imperial(height_in, weight_lb), coefficients, geometry=False,
                                    actuators=actuators)
    return _ROBOTS[key]


def _stack(subjects: tuple[tuple[float, float], ...], coefficients: str, actuators: str = "none") -> RobotStack:
    """The subjects' stack, kept (the last 8 used: a task's pieces and the grid's whole block; 55 legs take 10 s)."""
    key = (subjects, coefficients, actuators)
    if key in _STACKS:
        _STACKS[key] = _STACKS.pop(key)  # most recently used last
    else:
        if len(_STACKS) >= 8:
            _STACKS.pop(next(iter(_STACKS)))
        _STACKS[key] = RobotStack([_robot(h, w, coefficients, actuators) for h, w in subjects])
    return _STACKS[key]


def compute_task(task: Task) -> TaskResult:
    """Run one task: all its subjects along its motion, then summarise.

    Parameters
    ----------
    task : Task
        The motion and the block of subjects.

    Returns
    -------
    TaskResult
    """
    return compute_tasks([task])[0]


def _closed_loop(task: Task) -> bool:
    return task.config.labels == "ctc" and task.motion.family != "states"  # states have no trajectory to track


def compute_tasks(tasks: Sequence[Task]) -> list[TaskResult]:
    """Run several tasks (a batch of pieces), their closed loops stepped together, then summarise each.

    Each result is the same bits as :func:`compute_task` of its task alone; ``seconds`` shares
    the batch's closed-loop time between its tasks by their control steps.

    Parameters
    ----------
    tasks : sequence of Task
        The batch (any tasks; those of one configuration share the lockstep).

    Returns
    -------
    list of TaskResult
        In the order of ``tasks``.
    """
    built = []
    for task in tasks:
        t0 = time.perf_counter()
        cfg = task.config
        stack = _stack(task.subjects, cfg.coefficients, cfg.actuators)
        built.append((stack, task.motion.build(cfg.rate_hz), time.perf_counter() - t0))
    runs: dict[int, BatchRun] = {}
    groups: dict[tuple[float, float], list[int]] = {}
    for i, task in enumerate(tasks):
        if _closed_loop(task):
            groups.setdefault((float(task.config.kp), float(task.config.kv)), []).append(i)
    shared = [0.0] * len(tasks)
    for (kp, kv), members in groups.items():
        t0 = time.perf_counter()
        out = ctc_lockstep([built[i][:2] for i in members], kp, kv, dtype=np.float32)
        elapsed = time.perf_counter() - t0
        steps = [built[i][1].n * built[i][0].k for i in members]
        for i, run, n in zip(members, out, steps):
            runs[i] = BatchRun(*run)  # what ctc_batch gives the task alone, bit for bit
            shared[i] = elapsed * n / max(sum(steps), 1)
    return [_summarise(task, stack, traj, runs.get(i), seconds + shared[i])
            for i, (task, (stack, traj, seconds)) in enumerate(zip(tasks, built))]


def _summarise(task: Task, stack: RobotStack, traj: Trajectory, run: BatchRun | None, seconds: float) -> TaskResult:
    """A task's result from its closed-loop run (None: labelled open loop, here)."""
    t0 = time.perf_counter()
    cfg = task.config
    K, ds = stack.k, (1 if task.motion.family == "states" else cfg.downsample)
    if run is not None:
        tau, max_err, diverged = run.tau, run.max_abs_error, run.diverged
        # Distance of the labels from the ideal inverse dynamics, on every 10th sample.
        check = Trajectory(traj.t[::10], traj.q[::10], traj.qd[::10], traj.qdd[::10])
        ideal_check = ideal_torques_batch(stack, check)
        ideal_rms = np.sqrt(np.nanmean((tau[::10] - ideal_check) ** 2, axis=0))
    else:
        tau = ideal_torques_batch(stack, traj)
        max_err, diverged, ideal_rms = np.zeros((K, stack.nv)), np.zeros(K, bool), np.zeros((K, stack.nv))
    stop = task.motion.rows if task.motion.family == "states" else None  # one state comes back as two samples
    reference = LEG.reference_block(traj.q[:stop:ds], traj.qd[:stop:ds], traj.qdd[:stop:ds])
    subjects = np.array([subject_row(r.subject) for r in stack.robots], dtype=np.float32)
    torques = np.ascontiguousarray(tau[:stop:ds], dtype=np.float32)
    moments = run_moments(reference, subjects, torques)
    return TaskResult(task.index, reference, subjects, torques, np.degrees(max_err).astype(np.float32),
                      ideal_rms.astype(np.float32), moments, diverged, seconds + time.perf_counter() - t0)
