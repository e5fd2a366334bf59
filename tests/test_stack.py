"""Many robots as one Pinocchio model (exo_pin.stack): per-robot dynamics equal each robot's own, the
tiled friction, and the open-loop labels of ideal_torques_batch."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.errors import ExoPinError
from exo_pin.motion.movements import random_motion
from exo_pin.stack import RobotStack, ideal_torques_batch


def test_stack_dynamics_equal_each_robot(rng=np.random.default_rng(4)):
    legs = [exo_pin.load_subject(exo_pin.Subject.from_imperial(h, 180), geometry=False) for h in (55, 72)]
    stack = RobotStack(legs)
    q, v, a = (rng.normal(size=14) for _ in range(3))
    tau = pin.rnea(stack.model, stack.data, q, v, a).copy()
    acc = pin.aba(stack.model, stack.data, q, v, tau).copy()
    for i, leg in enumerate(legs):
        s = slice(7 * i, 7 * i + 7)
        d = leg.create_data()
        np.testing.assert_allclose(pin.rnea(leg.model, d, q[s], v[s], a[s]), tau[s], rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(pin.aba(leg.model, d, q[s], v[s], tau[s]), acc[s], rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def two_legs():
    return [exo_pin.load_subject(exo_pin.Subject.from_imperial(h, w), geometry=False) for h, w in ((55, 150), (75, 240))]


def test_the_stack_keeps_each_robots_joints_armature_and_friction(two_legs):
    stack = RobotStack(two_legs)
    assert stack.k == 2 and stack.nv == 7 and stack.model.nv == 14 and stack.robots == two_legs
    assert stack.model.names[1] == "r0_hip_adduction" and stack.model.names[8] == "r1_hip_adduction"
    np.testing.assert_array_equal(stack.model.armature, np.concatenate([r.model.armature for r in two_legs]))
    np.testing.assert_array_equal(stack.friction.coulomb_torque, np.tile(two_legs[0].friction.coulomb_torque, 2))
    v = np.random.default_rng(0).normal(size=14)
    np.testing.assert_allclose(stack.friction.torque(v), np.concatenate([r.friction.torque(v[7 * i:7 * i + 7])
                                                                         for i, r in enumerate(two_legs)]), rtol=1e-15)
    frictionless = exo_pin.load_subject(friction=None, geometry=False)
    assert RobotStack([two_legs[0], frictionless]).friction is None  # one without: none for the stack


def test_ideal_torques_are_rnea_plus_friction_of_each_robot(two_legs):
    traj = random_motion(2, duration_s=0.05)
    tau = ideal_torques_batch(RobotStack(two_legs), traj)
    assert tau.shape == (traj.n, 2, 7)
    for i, leg in enumerate(two_legs):
        data = leg.create_data()
        for k in (0, traj.n // 2, traj.n - 1):
            want = pin.rnea(leg.model, data, traj.q[k], traj.qd[k], traj.qdd[k]) + leg.friction.torque(traj.qd[k])
            np.testing.assert_allclose(tau[k, i], want, rtol=1e-12, atol=1e-12)
    assert not np.allclose(tau[:, 0], tau[:, 1])  # two subjects, two sets of labels


def test_bad_stacks_are_refused(two_legs, panda):
    with pytest.raises(ExoPinError, match="^robots: need at least one$"):
        RobotStack([])
    with pytest.raises(ExoPinError, match="^robots: all must have the same number of joints and nq == nv$"):
        RobotStack([two_legs[0], panda])
