"""Computed torque (exo_pin.controllers.ctc): eq (44)'s error dynamics, MRCTC's reference model, friction
compensation, and the batched closed loop on a stack equal to single runs."""

from __future__ import annotations

import numpy as np
import pytest

import exo_pin
from exo_pin.controllers import ComputedTorque, make_controller
from exo_pin.motion.movements import paper_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sim.simulator import Plant, simulate


@pytest.fixture(scope="module")
def leg():
    return exo_pin.load_subject(geometry=False)


def short(tr: Trajectory, seconds: float) -> Trajectory:
    n = int(seconds * 1000) + 1
    return Trajectory(tr.t[:n], tr.q[:n], tr.qd[:n], tr.qdd[:n], tr.name)


@pytest.fixture(scope="module")
def motion():
    return short(paper_motion("simultaneous", 100.0), 2.0)


def _hold(robot, q_ref, seconds=0.4):
    n = int(seconds * 1000) + 1
    t = np.arange(n) / 1000.0
    z = np.zeros((n, robot.nv))
    return Trajectory(t, np.tile(q_ref, (n, 1)), z, z.copy())


def test_ctc_error_decays_as_its_gains_predict(robot):
    """Eq (44) on a perfect model: e'' + kv e' + kp e = 0; kp = 400, kv = 40 is critically damped at 20 rad/s."""
    q_ref = np.radians([5, 20, 0, 30, 0, 5, 0])
    e0 = np.radians([2, -2, 1, 2, -1, 1, -1])
    ref = _hold(robot, q_ref)
    res = simulate(make_controller("ctc", robot, tuned=False, kp=400.0, kv=40.0), Plant(robot), ref, q0=q_ref - e0)
    w = 20.0
    predicted = np.outer((1 + w * res.t) * np.exp(-w * res.t), e0)
    assert np.abs(res.error - predicted).max() < 0.02 * np.abs(e0).max()
    # and not as a different gain would predict
    w2 = 30.0
    other = np.outer((1 + w2 * res.t) * np.exp(-w2 * res.t), e0)
    assert np.abs(res.error - other).max() > 0.1 * np.abs(e0).max()


def test_mrctc_follows_its_reference_model(robot):
    """mrctc's error follows the model's response e'' + 2w e' + w^2 e = 0 from the initial offset (w = 10),
    much slower than its CTC gains (error poles at -100)."""
    q_ref = np.radians([5, 20, 0, 30, 0, 5, 0])
    e0 = np.radians([2, -2, 1, 2, -1, 1, -1])
    c = make_controller("mrctc", robot, tuned=False, kp=1e4, kv=200.0, model_bandwidth=10.0)
    res = simulate(c, Plant(robot), _hold(robot, q_ref, 0.6), q0=q_ref - e0)
    w = 10.0
    predicted = np.outer((1 + w * res.t) * np.exp(-w * res.t), e0)
    assert np.abs(res.error - predicted).max() < 0.03 * np.abs(e0).max()
    ctc = simulate(make_controller("ctc", robot, tuned=False, kp=1e4, kv=200.0), Plant(robot),
                   _hold(robot, q_ref, 0.6), q0=q_ref - e0)
    k = int(0.1 * 1000)  # at 0.1 s ctc has converged, mrctc is still on the model's way
    assert np.abs(ctc.error[k]).max() < 0.01 * np.abs(e0).max() < np.abs(res.error[k]).max()


def test_ctc_with_friction_compensation_tracks_the_friction_plant(leg, motion):
    res = simulate(ComputedTorque(leg), Plant(leg), motion)
    assert np.degrees(np.abs(res.error).max()) < 5e-3
    # Eq (44) as printed (no friction term) leaves the distal joints' friction uncompensated.
    bare = simulate(ComputedTorque(leg, compensate_friction=False), Plant(leg), motion)
    assert np.degrees(np.abs(bare.error).max()) > 20 * np.degrees(np.abs(res.error).max())
