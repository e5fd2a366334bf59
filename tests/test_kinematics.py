"""Kinematics: Table 1 by an independent modified-DH implementation, yourdfpy, anatomy.

The DH forward kinematics below is written from Table 1 and eq (1) (with docs/paper-notes.md's
correction: the top-right entry is the link length a_{i-1}), never from eqs (2)-(8).
"""

from __future__ import annotations

import io

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from exo_pin import JOINT_NAMES


# Table 1: (a_{i-1}, alpha_{i-1}, d_i, theta offset), with l1 = thigh, l2 = shank, a1 = joint 7 drop.
def table1(l1: float, l2: float, a1: float):
    h = np.pi / 2
    return [
        (0.0, 0.0, 0.0, 0.0),
        (0.0, -h, 0.0, -h),
        (0.0, -h, -l1, 0.0),
        (0.0, h, 0.0, 0.0),
        (0.0, -h, -l2, 0.0),
        (0.0, h, 0.0, -h),
        (a1, -h, 0.0, 0.0),
    ]


def dh_link(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Eq (1), Craig's modified DH link transform."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([
        [ct, -st, 0.0, a],
        [st * ca, ct * ca, -sa, -sa * d],
        [st * sa, ct * sa, ca, ca * d],
        [0.0, 0.0, 0.0, 1.0],
    ])


# DH base (x0 up, z0 forward, leg along -x0) expressed in REP-103 pelvis axes.
R_BASE = np.column_stack([(0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (1.0, 0.0, 0.0)])
# Joint signs of the conventions relative to DH: all equal except the knee (docs/paper-notes.md).
DH_SIGN = np.array([1, 1, 1, -1, 1, 1, 1], dtype=float)


def dh_frames(q: np.ndarray, l1: float, l2: float, a1: float) -> list[np.ndarray]:
    T = np.eye(4)
    T[:3, :3] = R_BASE
    frames = []
    for (a, alpha, d, off), qi, s in zip(table1(l1, l2, a1), q, DH_SIGN):
        T = T @ dh_link(a, alpha, d, s * qi + off)
        frames.append(T.copy())
    return frames


@pytest.fixture(scope="module")
def lengths(robot):
    an = robot.anthropometry
    return an.thigh.length, an.shank.length, an.subtalar_drop


def pin_joint_frames(robot, data, q):
    pin.forwardKinematics(robot.model, data, q)
    return [data.oMi[robot.model.getJointId(n)] for n in JOINT_NAMES]


def test_table1_dh_matches_pinocchio(robot, lengths, rng):
    data = robot.create_data()
    l1, l2, a1 = lengths
    # Constant rotation between DH frame 7 and the URDF foot frame, read at the zero pose.
    T7_0 = dh_frames(np.zeros(7), *lengths)[-1]
    C = T7_0[:3, :3].T @ pin_joint_frames(robot, data, np.zeros(7))[-1].rotation
    for _ in range(100):
        q = robot.random_configuration(rng)
        dh = dh_frames(q, l1, l2, a1)
        oMi = pin_joint_frames(robot, data, q)
        J = pin.computeJointJacobians(robot.model, data, q)  # world-frame joint twists
        for i in range(7):
            # Joint axes coincide as lines: same direction (up to the knee's sign) ...
            axis_urdf = J[3:6, i]
            np.testing.assert_allclose(DH_SIGN[i] * dh[i][:3, 2], axis_urdf, atol=1e-12)
            # ... and the DH origin lies on the URDF joint's axis.
            offset = dh[i][:3, 3] - oMi[i].translation
            np.testing.assert_allclose(np.cross(offset, axis_urdf), 0.0, atol=1e-12)
        # Knee, ankle and joint 7 origins are unique points: they coincide exactly.
        for i in (3, 5, 6):
            np.testing.assert_allclose(dh[i][:3, 3], oMi[i].translation, atol=1e-12)
        # The end frame agrees in full, up to the constant tool rotation C.
        np.testing.assert_allclose(dh[6][:3, :3] @ C, oMi[6].rotation, atol=1e-12)
    # The tool rotation is a signed permutation (the frames differ by axis naming only).
    np.testing.assert_allclose(np.abs(C).sum(axis=0), 1.0, atol=1e-12)


def test_yourdfpy_matches_pinocchio(robot, rng):
    urdf = yourdfpy.URDF.load(io.StringIO(robot.urdf), load_meshes=False, build_scene_graph=True)
    assert list(urdf.actuated_joint_names) == list(JOINT_NAMES)
    data = robot.create_data()
    for _ in range(25):
        q = robot.random_configuration(rng)
        urdf.update_cfg(q)
        pin.framesForwardKinematics(robot.model, data, q)
        for link in ("thigh", "shank", "foot", "toe", "heel"):
            T = urdf.get_transform(link, "pelvis")
            oMf = data.oMf[robot.model.getFrameId(link)]
            np.testing.assert_allclose(T[:3, :3], oMf.rotation, atol=1e-12)
            np.testing.assert_allclose(T[:3, 3], oMf.translation, atol=1e-12)


def positions(robot, q, names=("knee_flexion", "ankle_dorsiflexion", "toe", "heel", "foot")):
    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    return {n: data.oMf[robot.model.getFrameId(n)].translation.copy() for n in names}


def pose(**deg):
    q = np.zeros(7)
    for k, v in deg.items():
        q[JOINT_NAMES.index(k)] = np.radians(v)
    return q


def test_zero_pose_is_upright(robot, lengths):
    l1, l2, _ = lengths
    p = positions(robot, np.zeros(7))
    np.testing.assert_allclose(p["knee_flexion"], [0, 0, -l1], atol=1e-12)
    np.testing.assert_allclose(p["ankle_dorsiflexion"], [0, 0, -l1 - l2], atol=1e-12)
    assert p["toe"][0] > 0.1 and p["heel"][0] < 0  # toes point forward (+x)
    np.testing.assert_allclose(p["toe"][2], p["heel"][2], atol=1e-12)  # foot flat
    sole = -l1 - l2 - robot.anthropometry.ankle_height
    np.testing.assert_allclose(p["toe"][2], sole, atol=1e-12)


def test_hip_flexion_moves_knee_forward_to_hip_height(robot, lengths):
    p = positions(robot, pose(hip_flexion=90))
    np.testing.assert_allclose(p["knee_flexion"], [lengths[0], 0, 0], atol=1e-12)


def test_knee_flexion_moves_ankle_behind_knee(robot, lengths):
    p = positions(robot, pose(knee_flexion=90))
    np.testing.assert_allclose(p["ankle_dorsiflexion"] - p["knee_flexion"], [-lengths[1], 0, 0], atol=1e-12)


def test_hip_adduction_moves_right_foot_medially(robot):
    assert positions(robot, pose(hip_adduction=10))["foot"][1] > 0.05
    assert positions(robot, pose(hip_adduction=-10))["foot"][1] < -0.05


def test_dorsiflexion_raises_toes(robot):
    z0 = positions(robot, np.zeros(7))["toe"][2]
    assert positions(robot, pose(ankle_dorsiflexion=15))["toe"][2] > z0 + 0.02
    assert positions(robot, pose(ankle_dorsiflexion=-15))["toe"][2] < z0 - 0.02


def test_internal_rotation_turns_toes_medially(robot):
    assert positions(robot, pose(hip_rotation=20))["toe"][1] > 0.05
    assert positions(robot, pose(knee_rotation=20))["toe"][1] > 0.05


def test_inversion_turns_sole_medially(robot):
    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, pose(ankle_inversion=20))
    sole_normal = -data.oMf[robot.model.getFrameId("foot")].rotation[:, 2]
    assert sole_normal[1] > 0.3
