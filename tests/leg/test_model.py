"""Loading robots (exo_pin.leg.model): any URDF with its armature read from the transmissions, the subject's
leg, example-robot-data robots, the Robot's accessors, and the hip gimbal's margin and warning."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import exo_pin
from exo_pin.errors import ExoPinError, SingularityWarning
from exo_pin.leg.friction import StribeckFriction, leg_friction
from exo_pin.leg.model import (
    example_robot_urdf,
    hip_singularity_margin,
    load_example_robot,
    load_subject,
    load_urdf,
    read_armature,
    warn_near_singularity,
)
from exo_pin.util.resources import JOINT_NAMES

TWO_LINK = """<robot name="two" xmlns:drake="http://drake.mit.edu">
  <link name="base"/>
  <link name="a"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="2" effort="10" velocity="5"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 -0.4"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="10" velocity="5"/></joint>
  <transmission name="t1"><joint name="j1"/>
    <actuator name="m1"><drake:rotor_inertia value="2e-6"/><drake:gear_ratio value="50"/></actuator></transmission>
  <transmission name="t2"><joint name="j2"/><actuator name="m2"><drake:rotor_inertia value="0.003"/></actuator></transmission>
  <transmission name="t3"><joint name="elsewhere"/><actuator name="m3"><drake:rotor_inertia value="1"/></actuator></transmission>
  <transmission name="t4"><joint name="j1"/><actuator name="m4"/></transmission>
</robot>
"""


def test_singularity_margin_and_warning():
    q = np.zeros((3, 7))
    q[:, 1] = np.radians([0.0, 88.0, -91.0])
    np.testing.assert_allclose(np.degrees(hip_singularity_margin(q)), [90.0, 2.0, 1.0], atol=1e-9)
    with pytest.warns(SingularityWarning, match="within 1.00 deg"):
        assert warn_near_singularity(q, threshold_deg=5.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not warn_near_singularity(q[:1])


def test_panda_loads_through_the_same_path(panda):
    assert panda.nq == 9 and not panda.is_exo_leg
    with_geometry = exo_pin.load_example_robot("panda")
    assert with_geometry.visual_model.ngeoms > 5


def test_the_armature_is_read_from_the_transmissions():
    robot = load_urdf(TWO_LINK, geometry=False)
    # rotor inertia times the gear ratio squared; ratio 1 when absent; unknown joints and bare actuators ignored
    np.testing.assert_allclose(robot.armature, [2e-6 * 50 ** 2, 0.003], rtol=1e-12)
    np.testing.assert_array_equal(read_armature(TWO_LINK, robot.model), robot.armature)
    np.testing.assert_array_equal(read_armature("<robot name='none'/>", robot.model), [0.0, 0.0])
    np.testing.assert_array_equal(load_urdf(TWO_LINK, armature=0.1, geometry=False).armature, [0.1, 0.1])
    np.testing.assert_array_equal(load_urdf(TWO_LINK, armature=[0.0, 0.2], geometry=False).armature, [0.0, 0.2])


def test_a_robots_accessors(tmp_path):
    path = tmp_path / "two.urdf"
    path.write_text(TWO_LINK)
    robot = load_urdf(path, geometry=False)  # a path as well as the text
    assert (robot.nq, robot.nv, robot.joint_names) == (2, 2, ("j1", "j2")) and not robot.is_exo_leg
    assert robot.urdf == TWO_LINK and robot.visual_model is None and robot.collision_model is None
    assert robot.friction is None and robot.subject is None and robot.anthropometry is None
    lo, hi = robot.position_limits
    np.testing.assert_array_equal(lo, [-1.0, -0.5])
    np.testing.assert_array_equal(hi, [2.0, 0.5])
    np.testing.assert_array_equal(robot.neutral(), [0.0, 0.0])
    q = np.array([robot.random_configuration(np.random.default_rng(s)) for s in range(200)])
    assert np.all(q >= lo) and np.all(q <= hi) and np.ptp(q[:, 0]) > 2.5
    robot.armature[0] = 5.0  # a copy
    assert robot.model.armature[0] != 5.0
    assert robot.create_data() is not robot.create_data()


def test_the_subjects_leg(subject):
    leg = load_subject(subject, geometry=False)
    assert leg.is_exo_leg and leg.joint_names == JOINT_NAMES and leg.subject == subject
    assert leg.anthropometry == exo_pin.compute_anthropometry(subject)
    np.testing.assert_array_equal(leg.friction.coulomb_torque, leg_friction().coulomb_torque)  # "leg": the documented one
    np.testing.assert_allclose(leg.armature, 0.01)
    assert load_subject(subject, friction=None, geometry=False).friction is None
    custom = StribeckFriction(np.ones(7), np.ones(7), np.zeros(7), np.full(7, 0.01))
    assert load_subject(subject, friction=custom, geometry=False).friction is custom


@pytest.mark.parametrize(("call", "pattern"), [
    (lambda: load_urdf("/nonexistent/leg.urdf"), r"^urdf: no such file '/nonexistent/leg.urdf'$"),
    (lambda: load_urdf("<robot name='x'><joint></robot>"), r"^urdf: Pinocchio could not parse it"),
    (lambda: load_urdf(TWO_LINK, armature=-1.0, geometry=False), r"^armature: must be finite and >= 0"),
    (lambda: load_urdf(TWO_LINK, armature=[0.1, np.nan], geometry=False), r"^armature: must be finite and >= 0"),
    (lambda: load_urdf(TWO_LINK, friction=leg_friction(), geometry=False), r"^friction: has 7 joints, the model has 2$"),
    (lambda: load_subject(friction="stiction", geometry=False), r"^friction: expected 'leg', None or StribeckFriction"),
    (lambda: example_robot_urdf("nonesuch"), r"^name: unknown example robot 'nonesuch'; known: "),
], ids=["missing file", "malformed", "negative armature", "nan armature", "friction size", "friction name", "example"])
def test_bad_requests_are_refused_naming_the_parameter(call, pattern):
    with pytest.raises(ExoPinError, match=pattern):
        call()


def test_example_robot_data_paths():
    urdf, package_dirs = example_robot_urdf("panda")
    assert urdf.is_file() and urdf.suffix == ".urdf" and all(d.is_dir() for d in package_dirs)
    assert load_example_robot("panda", geometry=False, armature=0.5).armature.tolist() == [0.5] * 9


def test_the_gimbal_margin_is_periodic_and_its_warning_counts_the_samples():
    q = np.zeros((4, 7))
    q[:, 1] = np.radians([90.0 + 360.0, -270.0, 180.0, 45.0])
    np.testing.assert_allclose(np.degrees(hip_singularity_margin(q)), [0.0, 0.0, 90.0, 45.0], atol=1e-9)
    assert hip_singularity_margin(np.zeros(7)).shape == ()  # one configuration: a number
    with pytest.warns(SingularityWarning, match=r"^the walk comes within 0.00 deg .* at 2 of 4 samples$"):
        warn_near_singularity(q, what="the walk")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not warn_near_singularity(q[2:], threshold_deg=44.9)
