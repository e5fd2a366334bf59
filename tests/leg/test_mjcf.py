"""`exo-pin urdf --format mjcf`: MuJoCo's model of the leg has Pinocchio's dynamics, joint by joint.

Along a walking motion and at random states, for two subjects and the default actuator set:
``mj_inverse`` against RNEA (armature included on both sides; no friction on either: the MJCF has
none), ``mj_fullM`` against CRBA, and the foot's, toe's and heel's poses against Pinocchio's forward
kinematics.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.cli import main
from exo_pin.leg.mjcf import render_mjcf, urdf_to_mjcf
from exo_pin.motion.walking import walking_motion

TORQUE_TOL = 1e-6  # N m
MASS_TOL = 1e-9  # kg m^2
POSE_TOL = 1e-12  # m, and rotation-matrix entries

CASES = {
    "default": (exo_pin.DEFAULT_SUBJECT, "paper", None),
    "60in_200lb_de_leva": (exo_pin.Subject.from_imperial(60, 200), "de_leva", None),
    "default_actuators": (exo_pin.DEFAULT_SUBJECT, "paper", "default"),
}


@pytest.fixture(scope="module", params=list(CASES))
def pair(request):
    """(MuJoCo's model loaded back from the written MJCF, exo_pin's frictionless Pinocchio leg)."""
    from exo_pin.leg.actuators import load_actuators

    subject, coefficients, actuators = CASES[request.param]
    text = render_mjcf(subject, coefficients, actuators=load_actuators(actuators or "none"))
    robot = exo_pin.load_subject(subject, coefficients, friction=None, geometry=False, actuators=actuators)
    return mujoco.MjModel.from_xml_string(text), robot


def states(robot, n_random: int = 40):
    """The slow walking motion at 100 Hz for one second, then random states inside the joint limits."""
    walk = walking_motion("slow", 1.0, 100.0)
    rng = np.random.default_rng(7)
    lo, hi = robot.position_limits
    q = rng.uniform(lo + 1e-3, hi - 1e-3, size=(n_random, 7))
    v = rng.normal(0.0, 2.0, size=(n_random, 7))
    a = rng.normal(0.0, 20.0, size=(n_random, 7))
    return np.vstack([walk.q, q]), np.vstack([walk.qd, v]), np.vstack([walk.qdd, a])


def full_mass_matrix(m: mujoco.MjModel, d: mujoco.MjData, out: np.ndarray) -> None:
    """MuJoCo's dense M into ``out``: ``mj_fullM(m, dst, d.qM)`` up to MuJoCo 3, ``mj_fullM(m, d, dst)`` from 4."""
    if hasattr(d, "qM"):
        mujoco.mj_fullM(m, out, d.qM)
    else:
        mujoco.mj_fullM(m, d, out)


def parity(mj_model: mujoco.MjModel, robot) -> dict[str, np.ndarray]:
    """Per joint (torque) or overall (M, poses): the largest |MuJoCo - Pinocchio| over :func:`states`."""
    model, data = robot.model, robot.create_data()
    d = mujoco.MjData(mj_model)
    frames = {name: model.getFrameId(name) for name in ("foot", "toe", "heel")}
    foot = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, "foot")
    sites = {name: mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, name) for name in ("toe", "heel")}
    full = np.zeros((mj_model.nv, mj_model.nv))
    err = {"torque": np.zeros(7), "M": 0.0, "pose": 0.0}
    for q, v, a in zip(*states(robot)):
        d.qpos[:], d.qvel[:], d.qacc[:] = q, v, a
        mujoco.mj_inverse(mj_model, d)
        assert d.nefc == 0 and d.ncon == 0  # no joint limit reached, no contact: nothing but the rigid bodies
        tau = pin.rnea(model, data, q, v, a)  # Pinocchio's RNEA includes model.armature * a
        err["torque"] = np.maximum(err["torque"], np.abs(d.qfrc_inverse - tau))
        full_mass_matrix(mj_model, d, full)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        err["M"] = max(err["M"], float(np.abs(full - M).max()))
        pin.framesForwardKinematics(model, data, q)
        pose = data.oMf[frames["foot"]]
        err["pose"] = max(err["pose"], float(np.abs(d.xpos[foot] - pose.translation).max()),
                          float(np.abs(d.xmat[foot].reshape(3, 3) - pose.rotation).max()))
        for name, site in sites.items():
            err["pose"] = max(err["pose"], float(np.abs(d.site_xpos[site] - data.oMf[frames[name]].translation).max()))
    return err


def test_inverse_dynamics_mass_matrix_and_kinematics_match_pinocchio(pair):
    mj_model, robot = pair
    err = parity(mj_model, robot)
    assert np.all(err["torque"] < TORQUE_TOL), f"max |qfrc_inverse - rnea| per joint, N m: {err['torque']}"
    assert err["M"] < MASS_TOL, err["M"]
    assert err["pose"] < POSE_TOL, err["pose"]


def test_the_model_is_the_urdfs(pair):
    m, robot = pair
    model = robot.model
    assert tuple(m.joint(j).name for j in range(m.njnt)) == exo_pin.JOINT_NAMES
    assert np.all(m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE) and m.nq == m.nv == 7
    lo, hi = robot.position_limits
    np.testing.assert_array_equal(m.jnt_range, np.column_stack([lo, hi]))
    assert np.all(m.jnt_limited)
    np.testing.assert_array_equal(m.jnt_actfrcrange, np.column_stack([-model.effortLimit, model.effortLimit]))
    np.testing.assert_array_equal(m.actuator_ctrlrange, m.jnt_actfrcrange)
    np.testing.assert_array_equal(m.actuator_trnid[:, 0], np.arange(7))
    np.testing.assert_allclose(m.dof_armature, robot.armature, rtol=1e-15, atol=0)
    assert np.all(m.dof_armature > 0)
    assert not np.any(m.dof_damping) and not np.any(m.dof_frictionloss)  # friction: not written
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -9.81])
    assert not np.any(m.geom_contype) and not np.any(m.geom_conaffinity)
    bodies = [m.body(b).name for b in range(m.nbody)]
    assert bodies == ["world", "pelvis", "thigh", "shank", "foot"]  # the massless links folded away, exactly
    assert m.body_jntnum.tolist() == [0, 0, 3, 2, 2] and m.body_weldid[1] == 0  # the pelvis fixed to the world
    assert [m.site(s).name for s in range(m.nsite)] == ["toe", "heel"]
    masses = {robot.model.names[j]: robot.model.inertias[j].mass for j in range(1, robot.model.njoints)}
    np.testing.assert_array_equal(m.body_mass[2:], [masses["hip_rotation"], masses["knee_rotation"],
                                                    masses["ankle_inversion"]])


def test_the_checks_catch_a_dropped_armature_and_a_flipped_joint(pair):
    """The parity test is not blind: no armature, or one joint's axis reversed, fails it by far."""
    mj_model, robot = pair
    for break_it in ("armature", "axis"):
        m = mj_model.__copy__()
        if break_it == "armature":
            m.dof_armature[:] = 0.0
        else:
            m.jnt_axis[4] *= -1.0
        err = parity(m, robot)
        assert err["torque"].max() > 1e3 * TORQUE_TOL, (break_it, err)


def test_a_urdf_with_a_massless_moving_leaf_is_refused():
    urdf = ("<robot name='r'><link name='base'/><link name='tip'/>"
            "<joint name='j' type='revolute'><parent link='base'/><child link='tip'/><axis xyz='0 0 1'/>"
            "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>")
    with pytest.raises(exo_pin.ExoPinError, match="moves but has no mass"):
        urdf_to_mjcf(urdf)


def test_cli_writes_mjcf_that_mujoco_loads(tmp_path, capsys):
    out = tmp_path / "deep" / "leg.xml"
    assert main(["urdf", "--format", "mjcf", "--height-in", "64", "--weight-lb", "140", "--output", str(out)]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nv == 7 and np.allclose(m.dof_armature, 0.01, rtol=1e-12, atol=0)
    assert "wrote" in capsys.readouterr().err
    assert main(["urdf", "--format", "mjcf", "--actuators", "default"]) == 0
    m = mujoco.MjModel.from_xml_string(capsys.readouterr().out)
    assert np.allclose(m.dof_armature, 0.135, rtol=1e-12, atol=0)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--format", "sdf"], "argument --format: invalid choice: 'sdf'"),
        (["--format", "mjcf", "--output", "leg.urdf"], "--output: leg.urdf is a URDF file name, but --format is mjcf"),
        (["--output", "leg.mjcf"], "--output: leg.mjcf is an MJCF file name, but --format is urdf"),
        (["--format", "mjcf", "--armature", "0.1", "--actuators", "default"], "give --armature or --actuators"),
    ],
)
def test_cli_bad_format_is_one_line_and_status_2(args, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["urdf", *args]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], captured.err
    assert captured.out == "" and not list(tmp_path.iterdir())
