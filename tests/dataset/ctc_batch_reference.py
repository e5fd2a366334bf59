"""A test-only copy of ``exo_pin.sim.lockstep.ctc_batch`` as it was before the lockstep engine
(:func:`exo_pin.sim.lockstep.ctc_lockstep`) replaced its loop, kept to show that the labels did not change
(tests/dataset/test_lockstep.py, tests/controllers/test_ctc.py), with ``compute_task`` and
``ideal_torques_batch`` as they were. Do not edit: it is the reference."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from exo_pin.controllers.ctc import DEFAULT_KP, DEFAULT_KV
from exo_pin.errors import ExoPinError
from exo_pin.sim.lockstep import BatchRun


def ctc_batch_reference(stack, trajectory, kp: float = DEFAULT_KP, kv: float = DEFAULT_KV,
                        compensate_friction: bool = True, runaway_error_rad: float = 1.0,
                        dtype: type = np.float64) -> BatchRun:
    """Computed torque control (eq 44) of every robot of ``stack`` along ``trajectory``.

    The trajectory must already be sampled at the control rate (uniform ``t``). Each step:
    ``tau = rnea(q, v, a_cmd) + f(v)``, ``a = aba(q, v, tau - f(v))``, then
    ``q += h v + h^2 a / 2``, ``v += h a`` (the ``explicit`` scheme; CTC's error poles at
    -sqrt(kp) are far from stiff at control rates). Robots start on the reference. Divergence
    (non-finite state, error above ``runaway_error_rad``) is checked every 1,024 steps; the
    torques of a diverged batch after that point are NaN and the robots flagged.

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
    dt = np.diff(trajectory.t)
    h = float(dt[0])
    if not np.allclose(dt, h, rtol=1e-9, atol=0):
        raise ExoPinError("trajectory: must be uniformly sampled (resample it to the control rate)")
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


def compute_task_reference(task):
    """``exo_pin.dataset.worker.compute_task`` as it was: its closed loop :func:`ctc_batch_reference`, its ideal
    torques :func:`ideal_torques_reference`."""
    import time

    from exo_pin.dataset.stats import run_moments
    from exo_pin.dataset.worker import TaskResult, _stack
    from exo_pin.features import LEG, subject_row
    from exo_pin.motion.trajectory import Trajectory

    ideal_torques_batch = ideal_torques_reference
    t0 = time.perf_counter()
    cfg = task.config
    stack = _stack(task.subjects, cfg.coefficients, cfg.actuators)
    traj = task.motion.build(cfg.rate_hz)
    K, ds = stack.k, (1 if task.motion.family == "states" else cfg.downsample)
    if cfg.labels == "ctc" and task.motion.family != "states":  # states have no trajectory to track
        run = ctc_batch_reference(stack, traj, cfg.kp, cfg.kv, dtype=np.float32)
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
                      ideal_rms.astype(np.float32), moments, diverged, time.perf_counter() - t0)


def ideal_torques_reference(stack, trajectory):
    """``exo_pin.sim.stack.ideal_torques_batch`` as it was: pin.rnea on the whole stack, sample by sample."""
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
