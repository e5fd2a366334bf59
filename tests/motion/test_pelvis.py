"""exo_pin.motion.pelvis: the pelvis's pose, twist and acceleration from OpenSim's pelvis coordinates, against
finite differences of the exact rotation and hip path, and through an IK file."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.errors import TrajectoryFileError
from exo_pin.motion.grf import OPENSIM_TO_LEG
from exo_pin.motion.pelvis import pelvis_from_storage, pelvis_motion

HIP = np.array([-0.07, -0.066, 0.083])  # gait10dof18musc's right hip in its pelvis frame (OpenSim axes)


def coordinates(t):
    """Smooth pelvis coordinates: tilt, list, rotation (rad), and tx, ty, tz (m)."""
    angles = np.column_stack([0.15 * np.sin(2 * np.pi * t), 0.08 * np.sin(3.0 * t + 0.4), 0.1 * np.cos(2.5 * t)])
    trans = np.column_stack([1.3 * t, 0.95 + 0.03 * np.sin(4 * np.pi * t), 0.02 * np.sin(2 * np.pi * t)])
    return angles, trans


def exact(t):
    """The exact rotation (OpenSim axes) and hip centre at times t."""
    a, tr = coordinates(np.atleast_1d(t))
    Rs = [pin.rpy.rpyToMatrix(0, 0, 0) for _ in a]
    for i, (tilt, lst, rot) in enumerate(a):
        Rs[i] = pin.exp3(np.array([0, 0, tilt])) @ pin.exp3(np.array([lst, 0, 0])) @ pin.exp3(np.array([0, rot, 0]))
    R = np.array(Rs)
    return R, tr + R @ HIP


def test_the_twist_and_accelerations_are_the_exact_paths_derivatives():
    t = np.linspace(0.0, 1.5, 301)
    angles, trans = coordinates(t)
    m = pelvis_motion(t, angles, trans, HIP)
    T, h = OPENSIM_TO_LEG, 1e-5
    inner = slice(20, -20)  # the spline's ends aside
    R, p = exact(t)
    np.testing.assert_allclose(m.rotation, T @ R @ T.T, atol=1e-9)
    np.testing.assert_allclose(m.position, p @ T.T, atol=1e-9)
    (Rm, pm), (Rp, pp) = exact(t - h), exact(t + h)
    w = np.array([pin.log3(b @ a.T) for a, b in zip(Rm, Rp)]) / (2 * h)  # world-axes angular velocity
    np.testing.assert_allclose(m.angular_velocity[inner], (w @ T.T)[inner], rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(m.velocity[inner], ((pp - pm) / (2 * h) @ T.T)[inner], rtol=1e-4, atol=1e-4)
    _, p0 = exact(t)
    acc = (pp - 2 * p0 + pm) / h ** 2
    np.testing.assert_allclose(m.acceleration[inner], (acc @ T.T)[inner], rtol=1e-3, atol=2e-3)
    H = 1e-4
    (Rm, _), (Rp, _), (R0, _) = exact(t - H), exact(t + H), exact(t)
    wm = np.array([pin.log3(b @ a.T) for a, b in zip(exact(t - 2 * H)[0], R0)]) / (2 * H)
    wp = np.array([pin.log3(b @ a.T) for a, b in zip(R0, exact(t + 2 * H)[0])]) / (2 * H)
    alpha = (wp - wm) / (2 * H)
    np.testing.assert_allclose(m.angular_acceleration[inner], (alpha @ T.T)[inner], rtol=1e-3, atol=2e-3)
    base = m.at(150)
    assert np.allclose(base.rotation, m.rotation[150]) and np.allclose(base.angular_acceleration, m.angular_acceleration[150])


def test_an_ik_files_pelvis_columns_in_degrees_give_the_same_motion(tmp_path):
    t = np.linspace(0.0, 1.0, 101)
    angles, trans = coordinates(t)
    cols = ["time", "pelvis_tilt", "pelvis_list", "pelvis_rotation", "pelvis_tx", "pelvis_ty", "pelvis_tz", "knee_angle_r"]
    rows = np.column_stack([t, np.degrees(angles), trans, np.zeros_like(t)])
    path = tmp_path / "ik.mot"
    path.write_text(f"ik\nversion=1\nnRows={t.size}\nnColumns={len(cols)}\ninDegrees=yes\nendheader\n" + "\t".join(cols)
                    + "\n" + "\n".join("\t".join(f"{x:.12g}" for x in r) for r in rows) + "\n")
    from_file, direct = pelvis_from_storage(path, HIP), pelvis_motion(t, angles, trans, HIP)
    np.testing.assert_allclose(from_file.position, direct.position, atol=1e-9)
    np.testing.assert_allclose(from_file.angular_velocity, direct.angular_velocity, atol=1e-6)
    planar = tmp_path / "planar.mot"  # a planar model: tilt, tx, ty only; the rest held at zero
    keep = [0, 1, 4, 5]
    planar.write_text(f"ik\nversion=1\nnRows={t.size}\nnColumns=4\ninDegrees=no\nendheader\n"
                      + "\t".join(cols[i] for i in keep) + "\n"
                      + "\n".join("\t".join(f"{x:.12g}" for x in r) for r in np.column_stack([t, angles[:, 0], trans[:, :2]]))
                      + "\n")
    flat = pelvis_from_storage(planar, np.zeros(3))
    np.testing.assert_allclose(flat.angular_velocity[:, [0, 2]], 0.0, atol=1e-12)  # tilt is about OpenSim's Z: the leg's -y
    inner = slice(10, -10)
    np.testing.assert_allclose(flat.angular_velocity[inner, 1], -0.3 * np.pi * np.cos(2 * np.pi * t[inner]), rtol=1e-3,
                               atol=1e-3)
    (tmp_path / "legs.mot").write_text("ik\nversion=1\nnRows=2\nnColumns=2\ninDegrees=yes\nendheader\n"
                                       "time\tknee_angle_r\n0\t1\n0.01\t2\n")
    with pytest.raises(TrajectoryFileError, match=r"no 'pelvis_tilt' column"):
        pelvis_from_storage(tmp_path / "legs.mot", HIP)
