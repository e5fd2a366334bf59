"""exo_pin.leg.loads: external wrenches through Pinocchio's fext against J^T F, virtual work and a standing leg
by hand; the free-flyer pelvis against the fixed base with the base's terms moved into gravity."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.errors import ExoPinError
from exo_pin.leg.dynamics import inverse_dynamics
from exo_pin.leg.loads import BaseMotion, MovingBase, Wrench, joint_forces, loaded_forward_dynamics, loaded_inverse_dynamics


@pytest.fixture(scope="module")
def leg():
    return exo_pin.load_subject(geometry=False)


def _state(rng, leg):
    lo, hi = leg.position_limits
    return rng.uniform(0.8 * lo, 0.8 * hi), rng.normal(size=7), rng.normal(size=7)


def _point_jacobian(model, data, q, frame, point):
    """The world-aligned Jacobians (linear of the body point at ``point``, angular), by Pinocchio's frame Jacobian."""
    fid = model.getFrameId(frame)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    r = point - data.oMf[fid].translation
    return J[:3] - pin.skew(r) @ J[3:], J[3:]


@pytest.mark.parametrize("frame", ["foot", "heel", "toe", "shank"])
def test_a_wrench_in_rnea_is_minus_j_transpose_f(leg, frame, rng=np.random.default_rng(11)):
    model, data = leg.model, leg.create_data()
    for _ in range(5):
        q, v, a = _state(rng, leg)
        F, p, m = rng.normal(scale=300.0, size=3), rng.normal(scale=0.3, size=3), rng.normal(scale=10.0, size=3)
        Jp, Jw = _point_jacobian(model, data, q, frame, p)
        want = inverse_dynamics(model, data, q, v, a) - Jp.T @ F - Jw.T @ m
        got = loaded_inverse_dynamics(model, data, q, v, a, [Wrench(frame, F, p, m)])
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-9 * np.abs(want).max())


def test_the_wrenches_work_is_the_torques_work_virtual_displacements(leg, rng=np.random.default_rng(12)):
    """F . dp + m . dtheta = tau_ext . dq for a small dq (central differences of the point's path)."""
    model, data = leg.model, leg.create_data()
    q, _, _ = _state(rng, leg)
    z = np.zeros(7)
    F, m = np.array([40.0, -25.0, 700.0]), np.array([0.0, 0.0, 6.0])
    fid = model.getFrameId("heel")
    pin.framesForwardKinematics(model, data, q)
    p = data.oMf[fid].translation + np.array([0.05, 0.01, -0.02])
    local = data.oMf[fid].actInv(p)  # the point, carried by the heel
    tau_ext = inverse_dynamics(model, data, q, z, z) - loaded_inverse_dynamics(model, data, q, z, z, [Wrench("heel", F, p, m)])
    for _ in range(5):
        dq = rng.normal(size=7) * 1e-6
        ends = []
        for s in (-1, 1):
            pin.framesForwardKinematics(model, data, q + s * dq)
            ends.append((data.oMf[fid].act(local), data.oMf[fid].rotation.copy()))
        dp = ends[1][0] - ends[0][0]
        dtheta = pin.log3(ends[1][1] @ ends[0][1].T)
        assert F @ dp + m @ dtheta == pytest.approx(tau_ext @ (2 * dq), rel=1e-6)


def test_a_wrench_in_the_frames_axes_is_the_same_wrench_in_the_world(leg, rng=np.random.default_rng(13)):
    model, data = leg.model, leg.create_data()
    q, v, a = _state(rng, leg)
    F, p, m = np.array([10.0, 20.0, 600.0]), np.array([0.08, -0.01, -0.03]), np.array([1.0, -2.0, 3.0])
    pin.framesForwardKinematics(model, data, q)
    oMf = data.oMf[model.getFrameId("foot")]
    local = loaded_inverse_dynamics(model, data, q, v, a, [Wrench("foot", F, p, m, world=False)])
    world = loaded_inverse_dynamics(model, data, q, v, a,
                                    [Wrench("foot", oMf.rotation @ F, oMf.act(p), oMf.rotation @ m)])
    np.testing.assert_allclose(local, world, rtol=1e-12, atol=1e-10)
    two = loaded_inverse_dynamics(model, data, q, v, a, [Wrench("foot", F / 2, p, m / 2, world=False)] * 2)
    np.testing.assert_allclose(two, local, rtol=1e-12, atol=1e-10)  # wrenches on one joint add up


def test_a_standing_leg_under_a_vertical_load_by_hand(leg):
    """Zero pose (the leg vertical), gravity off, a vertical force F at d ahead of the ankle line: the sagittal
    joints carry F d (hip and ankle flexion axes along -y, the knee's along +y: signs by the conventions' table),
    the frontal and vertical axes nothing, since the force's line meets them."""
    model = leg.model.copy()
    model.gravity = pin.Motion.Zero()
    data = model.createData()
    z = np.zeros(7)
    pin.forwardKinematics(model, data, z)
    ankle = data.oMi[model.getJointId("ankle_dorsiflexion")].translation
    F, d = 700.0, 0.12
    cop = ankle + np.array([d, 0.0, -0.08])
    tau = loaded_inverse_dynamics(model, data, z, z, z, [Wrench("foot", [0.0, 0.0, F], cop)])
    lateral = [data.oMi[j].translation[1] for j in range(1, model.njoints)]
    assert np.allclose(lateral, lateral[0])  # every joint on one vertical line in the zero pose
    np.testing.assert_allclose(tau, [0.0, -F * d, 0.0, F * d, 0.0, -F * d, 0.0], atol=1e-9)
    # and with gravity: the leg's own weight adds G(q), the load's part is unchanged
    with_g = loaded_inverse_dynamics(leg.model, leg.create_data(), z, z, z, [Wrench("foot", [0.0, 0.0, F], cop)])
    np.testing.assert_allclose(with_g - inverse_dynamics(leg.model, leg.create_data(), z, z, z), tau, atol=1e-9)


def test_forward_dynamics_under_loads_inverts_the_inverse(leg, rng=np.random.default_rng(14)):
    model, data = leg.model, leg.create_data()
    for _ in range(5):
        q, v, a = _state(rng, leg)
        loads = [Wrench("heel", rng.normal(scale=200, size=3), None, rng.normal(size=3)),
                 Wrench("toe", rng.normal(scale=200, size=3), rng.normal(scale=0.02, size=3), world=False)]
        tau = loaded_inverse_dynamics(model, data, q, v, a, loads, friction=leg.friction)
        np.testing.assert_allclose(loaded_forward_dynamics(model, data, q, v, tau, loads, friction=leg.friction), a,
                                   rtol=1e-8, atol=1e-8)


def test_the_pelvis_at_rest_is_the_fixed_base(leg, rng=np.random.default_rng(15)):
    base, model, data = MovingBase(leg), leg.model, leg.create_data()
    for _ in range(5):
        q, v, a = _state(rng, leg)
        load = [Wrench("foot", rng.normal(scale=300, size=3), rng.normal(scale=0.3, size=3))]
        np.testing.assert_allclose(base.inverse_dynamics(BaseMotion(), q, v, a, load, friction=leg.friction),
                                   loaded_inverse_dynamics(model, data, q, v, a, load, friction=leg.friction),
                                   rtol=1e-10, atol=1e-9)


def test_the_pelvis_accelerating_or_tilted_is_gravity_moved_into_its_frame(leg, rng=np.random.default_rng(16)):
    """A pelvis translating with acceleration a_b is the fixed leg under gravity g - a_b; a pelvis turned by R
    (at rest) is the fixed leg under R^T g: the equivalence principle, on Pinocchio's free-flyer."""
    base = MovingBase(leg)
    g = np.array([0.0, 0.0, -9.81])
    for _ in range(3):
        q, v, a = _state(rng, leg)
        acc, vel = rng.normal(scale=3.0, size=3), rng.normal(size=3)
        R = pin.exp3(rng.normal(scale=0.4, size=3))
        shifted = leg.model.copy()
        shifted.gravity = pin.Motion(g - acc, np.zeros(3))
        want = inverse_dynamics(shifted, shifted.createData(), q, v, a)
        got = base.inverse_dynamics(BaseMotion(velocity=vel, acceleration=acc, position=rng.normal(size=3)), q, v, a)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
        turned = leg.model.copy()
        turned.gravity = pin.Motion(R.T @ g, np.zeros(3))
        np.testing.assert_allclose(base.inverse_dynamics(BaseMotion(rotation=R), q, v, a),
                                   inverse_dynamics(turned, turned.createData(), q, v, a), rtol=1e-9, atol=1e-9)


def test_the_pelvis_turning_changes_the_joint_torques_and_a_world_wrench_turns_with_it(leg):
    base, z = MovingBase(leg), np.zeros(7)
    spin = base.inverse_dynamics(BaseMotion(angular_acceleration=[8.0, 0.0, 0.0]), z, z, z)
    still = base.inverse_dynamics(BaseMotion(), z, z, z)
    assert abs(spin[0] - still[0]) > 0.1  # a list acceleration loads the hip's adduction axis
    R = pin.exp3(np.array([0.0, 0.0, 0.5]))
    F = np.array([0.0, 0.0, 700.0])
    cop = np.array([0.1, 0.0, -0.9])
    upright = base.inverse_dynamics(BaseMotion(), z, z, z, [Wrench("foot", F, cop)])
    yawed = base.inverse_dynamics(BaseMotion(rotation=R), z, z, z, [Wrench("foot", R @ F, R @ cop)])
    np.testing.assert_allclose(yawed, upright, rtol=1e-10, atol=1e-9)  # the same load seen from a turned pelvis


def test_bad_loads_and_motions_are_refused_by_name(leg):
    z = np.zeros(7)
    with pytest.raises(ExoPinError, match=r"^frame: 'sole' is not a frame of the model; it has .*foot"):
        joint_forces(leg.model, leg.create_data(), z, [Wrench("sole", [0, 0, 1.0])])
    with pytest.raises(ExoPinError, match=r"^force: must be finite"):
        Wrench("foot", [0.0, np.nan, 1.0])
    with pytest.raises(ExoPinError, match=r"^point: expected shape \(3,\)"):
        Wrench("foot", [0.0, 0.0, 1.0], point=[1.0, 2.0])
    with pytest.raises(ExoPinError, match=r"^frame: expected a frame's name"):
        Wrench(3, [0.0, 0.0, 1.0])
    with pytest.raises(ExoPinError, match=r"^rotation: expected a 3x3 rotation matrix"):
        BaseMotion(rotation=np.diag([1.0, 1.0, -1.0]))


def test_mujoco_needs_the_same_torques_under_the_same_wrench(rng=np.random.default_rng(17)):
    """MuJoCo's inverse dynamics on the exported MJCF (frictionless on both sides, as tests/leg/test_mjcf.py), the
    wrench given to MuJoCo as ``xfrc_applied`` on the foot (a force and torque at the body's centre of mass, world
    axes) and mapped to joint space by MuJoCo itself: qfrc_inverse - J^T xfrc is what the joints deliver."""
    import mujoco  # in the test extra, as for tests/leg/test_mjcf.py: no skip

    from exo_pin.leg.mjcf import render_mjcf

    robot = exo_pin.load_subject(friction=None, geometry=False)
    m = mujoco.MjModel.from_xml_string(render_mjcf(exo_pin.DEFAULT_SUBJECT, "paper"))
    d = mujoco.MjData(m)
    foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "foot")
    model, data = robot.model, robot.create_data()
    worst = 0.0
    for _ in range(20):
        q, v, a = _state(rng, robot)
        F, p, mom = rng.normal(scale=400.0, size=3), rng.normal(scale=0.3, size=3), rng.normal(scale=10.0, size=3)
        d.qpos[:], d.qvel[:], d.qacc[:] = q, v, a
        mujoco.mj_inverse(m, d)
        d.xfrc_applied[:] = 0.0
        d.xfrc_applied[foot] = np.concatenate([F, mom + np.cross(p - d.xipos[foot], F)])  # the wrench at the COM
        applied = np.zeros(m.nv)
        if hasattr(mujoco, "mj_xfrcAccumulate"):
            mujoco.mj_xfrcAccumulate(m, d, applied)
        else:  # before MuJoCo 3.1: the same map, one body at a time
            mujoco.mj_applyFT(m, d, d.xfrc_applied[foot, :3].copy(), d.xfrc_applied[foot, 3:].copy(),
                              d.xipos[foot].copy(), foot, applied)
        ours = loaded_inverse_dynamics(model, data, q, v, a, [Wrench("foot", F, p, mom)])
        worst = max(worst, float(np.abs(d.qfrc_inverse - applied - ours).max()))
    assert worst < 1e-6, worst  # N m: the MJCF parity's own tolerance
