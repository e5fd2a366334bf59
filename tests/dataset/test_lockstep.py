"""Pieces stepped together (exo_pin.dataset.lockstep, exo_pin.sim.lockstep.ctc_lockstep, worker.compute_tasks): each job's
labels, errors and divergence flags are the bits of the loop they replaced (tests/dataset/ctc_batch_reference.py), in
any batch; and the batches cover every piece once, longest first, bounded and shrinking towards the end."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

import exo_pin
from exo_pin.dataset import GenerationConfig, make_plan
from exo_pin.dataset.lockstep import BATCH_SAMPLES, batch_label, batches
from exo_pin.dataset.worker import compute_task, compute_tasks
from exo_pin.motion.movements import paper_motion, random_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.paper import TABLE2_HEIGHTS_IN, TABLE2_WEIGHTS_LB
from exo_pin.sim.lockstep import ctc_lockstep
from exo_pin.sim.stack import RobotStack

from .ctc_batch_reference import compute_task_reference, ctc_batch_reference


def _cut(traj: Trajectory, n: int) -> Trajectory:
    return Trajectory(traj.t[:n], traj.q[:n], traj.qd[:n], traj.qdd[:n])


@pytest.fixture(scope="module")
def legs():
    return [exo_pin.load_subject(exo_pin.Subject.from_imperial(h, w), geometry=False)
            for h in TABLE2_HEIGHTS_IN[:2] for w in TABLE2_WEIGHTS_LB[:5]]


@pytest.fixture(scope="module")
def jobs(legs):
    """Three stacks (one twice), five references: lengths across the 1,024-step checks, one at 500 Hz."""
    a, b, c = RobotStack(legs[:3]), RobotStack(legs[3:8]), RobotStack(legs[8:10])
    slow = paper_motion("sequential", 90.0, rate_hz=500.0)
    return [(a, _cut(paper_motion("simultaneous", 100.0), 2500)), (b, _cut(paper_motion("sequential", 90.0), 3100)),
            (a, random_motion(3, 1.5)), (c, _cut(paper_motion("simultaneous", 60.0), 1024)), (b, _cut(slow, 700))]


def assert_same_run(run, ref) -> None:
    np.testing.assert_array_equal(run.tau, ref.tau)  # NaN where the other has NaN, bit for bit elsewhere
    assert run.tau.dtype == ref.tau.dtype and run.tau.shape == ref.tau.shape
    np.testing.assert_array_equal(run.max_abs_error, ref.max_abs_error)
    np.testing.assert_array_equal(run.diverged, ref.diverged)


@pytest.mark.parametrize("max_robots", [None, 8, 1])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_each_job_is_the_old_loops_bits(jobs, dtype, max_robots):
    runs = ctc_lockstep(jobs, 400.0, 40.0, dtype=dtype, max_robots=max_robots)
    assert len(runs) == len(jobs)
    for (stack, traj), run in zip(jobs, runs):
        assert_same_run(run, ctc_batch_reference(stack, traj, dtype=dtype))
        assert not run.diverged.any() and np.isfinite(run.tau).all()


def test_divergence_is_the_old_loops_and_stops_only_its_job(jobs):
    """A run-away limit some robots cross (flagged at a check, torques NaN after it), and gains that blow up."""
    for kp, limit in ((400.0, 2e-5), (1e9, 1.0)):
        with np.errstate(all="ignore"):
            runs = ctc_lockstep(jobs, kp, 40.0, runaway_error_rad=limit, max_robots=9)
            refs = [ctc_batch_reference(stack, traj, kp=kp, runaway_error_rad=limit) for stack, traj in jobs]
        for run, ref in zip(runs, refs):
            assert_same_run(run, ref)
        assert any(r.diverged.any() for r in refs) and any(np.isnan(r.tau).any() for r in refs)
        if kp == 400.0:  # beside jobs that diverged, one that did not ran to its end
            assert any(not r.diverged.any() and np.isfinite(r.tau).all() for r in refs)


def test_without_friction_and_without_its_compensation(legs, jobs):
    bare = RobotStack([exo_pin.load_subject(exo_pin.Subject.from_imperial(70, 170), friction=None, geometry=False)])
    mixed = [jobs[0], (bare, jobs[1][1]), jobs[3]]  # stepped in two groups, the results in order
    for compensate in (True, False):
        runs = ctc_lockstep(mixed, 400.0, 40.0, compensate_friction=compensate)
        for (stack, traj), run in zip(mixed, runs):
            assert_same_run(run, ctc_batch_reference(stack, traj, compensate_friction=compensate))


def test_ctc_batch_is_the_old_loop(jobs):
    from exo_pin.sim.lockstep import BatchRun, ctc_batch

    stack, traj = jobs[1]
    run = ctc_batch(stack, traj, kp=300.0, kv=30.0, dtype=np.float32)
    assert isinstance(run, BatchRun)
    assert_same_run(run, ctc_batch_reference(stack, traj, kp=300.0, kv=30.0, dtype=np.float32))


def assert_same_result(a, b) -> None:
    for f in fields(a):
        if f.name != "seconds":
            np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)


@pytest.mark.slow
def test_a_paper_grid_batch_gives_each_piece_the_old_compute_tasks_bits():
    """Two of ``generate --grid paper``'s tasks (all 55 subjects, the two fastest simultaneous motions) and a piece of
    13 subjects of a third, stepped together: each result equals the old compute_task's, field by field."""
    plan = make_plan(GenerationConfig.paper())
    pieces = [t for t in plan.pieces() if t.motion.label in ("simultaneous 100 deg/s", "simultaneous 90 deg/s")]
    other = next(t for t in plan.pieces() if t.motion.label == "simultaneous 80 deg/s")
    from dataclasses import replace

    pieces.append(replace(other, subjects=other.subjects[20:33], first_run=other.first_run + 20))
    assert [len(t.subjects) for t in pieces] == [55, 55, 13]
    for task, res in zip(pieces, compute_tasks(pieces)):
        assert_same_result(res, compute_task_reference(task))
        assert res.seconds > 0


def test_a_pieces_result_does_not_depend_on_its_batch():
    cfg = GenerationConfig(modes=(), gait_motions=3, gait_duration_s=0.3, heights_in=(60.0, 70.0), weights_lb=(150.0,),
                           normative_motions=1, normative_duration_s=0.4, subjects_per_task=1, downsample=2)
    pieces = make_plan(cfg).pieces()
    assert len(pieces) == 8
    together = compute_tasks(pieces)
    for task, res in zip(pieces, together):
        assert_same_result(res, compute_task(task))
        assert_same_result(res, compute_task_reference(task))
    ideal = GenerationConfig(**{**cfg.to_dict(), "labels": "ideal"})  # open-loop pieces in a batch: as alone
    for task, res in zip(make_plan(ideal).pieces()[:2], compute_tasks(make_plan(ideal).pieces()[:2])):
        assert_same_result(res, compute_task_reference(task))


def test_batches_hold_every_piece_once_longest_first_bounded_and_shrinking():
    plan = make_plan(GenerationConfig.paper())
    pieces = plan.pieces()
    out = batches(pieces, plan, workers=2)
    flat = [t for b in out for t in b]
    assert sorted((t.index, t.first_run) for t in flat) == sorted((t.index, t.first_run) for t in pieces)
    steps = [plan.task_samples(t) // len(t.subjects) for t in flat]
    assert steps == sorted(steps, reverse=True)  # similar lengths together
    sizes = [sum(plan.task_samples(t) for t in b) for b in out]
    assert max(sizes) <= BATCH_SAMPLES
    short = make_plan(GenerationConfig(modes=("simultaneous",), speeds_deg_s=tuple(range(150, 70, -10))))
    assert len(batches(short.pieces(), short, workers=1)) < len(short.pieces())  # short pieces share a batch
    left = sum(sizes)
    for b, size in zip(out, sizes):  # each at most the work left over twice the workers, or one piece
        assert len(b) == 1 or size <= -(-left // 4)
        left -= size
    assert sizes[-1] < sizes[0] / 4
    # One piece larger than the limit is a batch of its own; one worker, one piece: one batch.
    assert [len(b) for b in batches(pieces[:3], plan, workers=1, max_samples=1)] == [1, 1, 1]
    assert batches(pieces[:1], plan, workers=1) == [pieces[:1]]
    assert batches([], plan, workers=2) == []
    assert batch_label(out[0]) == "sequential 10 deg/s"
    assert batch_label([pieces[0], pieces[-1], pieces[-2]]) == \
        "sequential 10 deg/s (and 2 more motions beside it)"
