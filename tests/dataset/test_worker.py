"""One task of the data set (exo_pin.dataset.worker): the shared reference, its subjects' torques (closed-loop
CTC or ideal), the summaries, and a states block labelled open loop."""

from __future__ import annotations

import numpy as np
import pytest

import exo_pin
from exo_pin.dataset import GenerationConfig, make_plan
from exo_pin.dataset.stats import run_moments
from exo_pin.dataset.worker import TaskResult, compute_task
from exo_pin.features import LEG
from exo_pin.sim.lockstep import ctc_batch
from exo_pin.sim.stack import RobotStack, ideal_torques_batch

GRID = dict(modes=(), gait_motions=1, gait_duration_s=0.2, heights_in=(60.0, 70.0), weights_lb=(150.0,), downsample=2)


def stack_of(task):
    return RobotStack([exo_pin.load_subject(exo_pin.Subject.from_imperial(h, w), geometry=False) for h, w in task.subjects])


@pytest.mark.parametrize("labels", ["ideal", "ctc"])
def test_a_task_is_its_motion_for_its_subjects(labels):
    cfg = GenerationConfig(**GRID, labels=labels)
    task = make_plan(cfg).tasks[0]
    res = compute_task(task)
    assert isinstance(res, TaskResult) and res.index == 0 and res.seconds > 0
    traj, stack = task.motion.build(cfg.rate_hz), stack_of(task)
    n = -(-traj.n // 2)
    np.testing.assert_array_equal(res.reference, LEG.reference_block(traj.q[::2], traj.qd[::2], traj.qdd[::2]))
    assert res.reference.shape == (n, 21) and res.reference.dtype == np.float32
    np.testing.assert_array_equal(res.subjects, np.float32([[60 * 0.0254, 150 * 0.45359237], [70 * 0.0254, 150 * 0.45359237]]))
    assert res.torques.shape == (n, 2, 7) and res.torques.dtype == np.float32 and res.torques.flags.c_contiguous
    ideal = ideal_torques_batch(stack, traj)
    if labels == "ideal":
        np.testing.assert_allclose(res.torques, ideal[::2], rtol=1e-6, atol=1e-5)
        assert not res.max_error_deg.any() and not res.ideal_rms_nm.any()
    else:
        run = ctc_batch(stack, traj, cfg.kp, cfg.kv, dtype=np.float32)
        np.testing.assert_array_equal(res.torques, run.tau[::2])
        np.testing.assert_allclose(res.max_error_deg, np.degrees(run.max_abs_error), rtol=1e-6)
        assert 0 < res.max_error_deg.max() < 0.5  # CTC tracks a fast gait motion, not perfectly
        assert np.all(res.ideal_rms_nm > 0) and np.all(res.ideal_rms_nm < 0.05 * np.abs(ideal).max(axis=0))
    assert not res.diverged.any() and res.diverged.shape == (2,)
    np.testing.assert_allclose(res.moments, run_moments(res.reference, res.subjects, res.torques), rtol=1e-12)


def test_a_states_block_is_labelled_open_loop_for_its_own_subjects():
    cfg = GenerationConfig(modes=(), heights_in=(60.0, 70.0), weights_lb=(150.0, 200.0), states=6, states_block=3,
                           states_subjects=2, downsample=5)  # CTC labels asked: a state has no trajectory to track
    task = make_plan(cfg).tasks[0]
    assert task.motion.family == "states" and len(task.subjects) == 2
    res = compute_task(task)
    traj = task.motion.build(cfg.rate_hz)
    assert res.reference.shape == (3, 21)  # never downsampled
    np.testing.assert_allclose(res.torques, ideal_torques_batch(stack_of(task), traj), rtol=1e-6, atol=1e-5)
    assert not res.max_error_deg.any()


def test_a_states_block_of_one_state_gives_one_row():
    cfg = GenerationConfig(modes=(), heights_in=(60.0,), weights_lb=(150.0,), states=2, states_subjects=2)
    task = make_plan(cfg).tasks[0]
    res = compute_task(task)
    assert task.motion.rows == 1 and res.reference.shape == (1, 21) and res.torques.shape == (1, 2, 7)
    assert res.moments[:, 0, 0].tolist() == [1.0, 1.0]


def test_a_runs_results_do_not_depend_on_the_other_runs_of_its_piece():
    """Pieces regroup a task's subjects: each run's labels and summaries are the same bits in any group."""
    cfg = GenerationConfig(**{**GRID, "heights_in": (60.0, 70.0, 75.0)}, labels="ctc")
    task = make_plan(cfg).tasks[0]
    whole = compute_task(task)
    from dataclasses import replace

    for k in range(3):
        one = compute_task(replace(task, subjects=task.subjects[k:k + 1], first_run=task.first_run + k))
        np.testing.assert_array_equal(one.torques[:, 0], whole.torques[:, k])
        for field in ("max_error_deg", "ideal_rms_nm", "moments", "diverged"):
            np.testing.assert_array_equal(getattr(one, field)[0], getattr(whole, field)[k], err_msg=field)
