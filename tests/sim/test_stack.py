"""Many robots as one Pinocchio model (exo_pin.sim.stack): per-robot dynamics equal each robot's own, the
tiled friction, and the open-loop labels of ideal_torques_batch."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.errors import ExoPinError
from exo_pin.motion.movements import random_motion
from exo_pin.sim.stack import RobotStack, ideal_torques_batch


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


def test_the_parts_of_a_stack_give_its_own_bits(thirty_legs, rng=np.random.default_rng(7)):
    """A robot's stacked parameters depend on its stack (appendModel rounds them): the parts copy the stack's."""
    from exo_pin.sim.stack import PART_ROBOTS

    stack = RobotStack(thirty_legs)
    assert stack._data is None  # the whole stack's data is made on first use only
    parts = stack.parts()
    assert [(p.first, p.stop) for p in parts] == [(0, PART_ROBOTS), (PART_ROBOTS, 2 * PART_ROBOTS), (2 * PART_ROBOTS, 30)]
    assert stack.parts() is parts and stack.pool(1) is stack.pool(1)
    for _ in range(5):
        q, v, a = rng.uniform(-2, 2, 210), 3 * rng.normal(size=210), 30 * rng.normal(size=210)
        tau = pin.rnea(stack.model, stack.data, q, v, a).copy()
        acc = pin.aba(stack.model, stack.data, q, v, tau).copy()
        for p in parts:
            s = p.coords
            np.testing.assert_array_equal(pin.rnea(p.model, p.data, q[s], v[s], a[s]), tau[s])
            np.testing.assert_array_equal(pin.aba(p.model, p.data, q[s], v[s], tau[s]), acc[s])
    # Why they copy: the same robots stacked anew are not the same bits.
    fresh = RobotStack(thirty_legs[PART_ROBOTS:2 * PART_ROBOTS])
    s = parts[1].coords
    assert not np.array_equal(pin.rnea(fresh.model, fresh.data, q[s], v[s], a[s]), tau[s])


def test_ideal_torques_are_the_sample_by_sample_bits(thirty_legs):
    from exo_pin.sim.stack import IDEAL_BLOCK
    from tests.dataset.ctc_batch_reference import ideal_torques_reference

    stack = RobotStack(thirty_legs)
    traj = random_motion(5, duration_s=(IDEAL_BLOCK + 300) / 1000.0)  # two blocks
    np.testing.assert_array_equal(ideal_torques_batch(stack, traj), ideal_torques_reference(stack, traj))
    bare = RobotStack([exo_pin.load_subject(friction=None, geometry=False)])
    np.testing.assert_array_equal(ideal_torques_batch(bare, traj), ideal_torques_reference(bare, traj))
