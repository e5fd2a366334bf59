"""exo_pin.sim.lockstep: many stacks stepped together, each robot as its own closed loop (eq 44)."""

from __future__ import annotations

import numpy as np
import pytest

import exo_pin
from exo_pin.controllers import ComputedTorque
from exo_pin.errors import ExoPinError
from exo_pin.motion.movements import paper_motion, random_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sampling import Sampling
from exo_pin.sim.lockstep import ctc_batch
from exo_pin.sim.simulator import Plant, simulate
from exo_pin.sim.stack import RobotStack


@pytest.fixture(scope="module")
def motion():
    tr = paper_motion("simultaneous", 100.0)
    return Trajectory(tr.t[:2001], tr.q[:2001], tr.qd[:2001], tr.qdd[:2001], tr.name)


def test_batched_ctc_equals_single_runs(motion):
    subjects = ((50, 250), (75, 150), (70, 170))
    legs = [exo_pin.load_subject(exo_pin.Subject.from_imperial(h, w), geometry=False) for h, w in subjects]
    stack = RobotStack(legs)
    batch = ctc_batch(stack, motion)
    for i, leg in enumerate(legs):
        single = simulate(ComputedTorque(leg), Plant(leg), motion, sampling=Sampling(scheme="explicit"))
        np.testing.assert_allclose(batch.tau[:, i], single.tau, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(np.degrees(batch.max_abs_error[i]), single.metrics()["max_abs_error_deg"],
                                   rtol=1e-6, atol=1e-9)


def test_the_lockstep_runs_each_job_as_ctc_batch_did(thirty_legs):
    """ctc_lockstep (the engine of ctc_batch and of the data set's batches): tests/dataset/test_lockstep.py holds the
    rest; here a 30-leg stack (three parts) beside a 2-leg one, against the loop it replaced."""
    from exo_pin.motion.movements import paper_motion
    from exo_pin.motion.trajectory import Trajectory
    from exo_pin.sim.lockstep import LockstepRun, control_step, ctc_lockstep
    from tests.dataset.ctc_batch_reference import ctc_batch_reference

    big, small = RobotStack(thirty_legs), RobotStack(thirty_legs[:2])
    full = paper_motion("simultaneous", 100.0)
    traj = Trajectory(full.t[:1500], full.q[:1500], full.qd[:1500], full.qdd[:1500])
    runs = ctc_lockstep([(big, traj), (small, random_motion(1, 0.8))], 400.0, 40.0, dtype=np.float32)
    assert all(isinstance(r, LockstepRun) for r in runs) and runs[0].tau.shape == (1500, 30, 7)
    for (stack, tr), run in zip([(big, traj), (small, random_motion(1, 0.8))], runs):
        ref = ctc_batch_reference(stack, tr, dtype=np.float32)
        np.testing.assert_array_equal(run.tau, ref.tau)
        np.testing.assert_array_equal(run.max_abs_error, ref.max_abs_error)
        np.testing.assert_array_equal(run.diverged, ref.diverged)
    assert control_step(traj) == pytest.approx(1e-3)
    bent = Trajectory(np.r_[traj.t[:10], traj.t[10:20] + 1e-4], traj.q[:20], traj.qd[:20], traj.qdd[:20])
    with pytest.raises(ExoPinError, match=r"^trajectory: must be uniformly sampled"):
        ctc_lockstep([(small, bent)], 400.0, 40.0)
    with pytest.raises(ExoPinError, match=r"^trajectory: 7 joints for a stack of 9$"):
        ctc_lockstep([(RobotStack([exo_pin.load_example_robot("panda", geometry=False)]), traj)], 400.0, 40.0)
