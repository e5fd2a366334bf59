"""exo_pin.stance.moments: a trial's joint torques from its IK file, ground reaction and hip offset, against the
fixed-base leg under the same load where the pelvis is still, and its bad input refused before any work."""

from __future__ import annotations

import numpy as np
import pytest

import exo_pin
from exo_pin.errors import TrajectoryFileError
from exo_pin.leg.loads import Wrench, loaded_inverse_dynamics
from exo_pin.motion.grf import OPENSIM_TO_LEG
from exo_pin.stance.moments import trial_moments
from tests.motion.test_grf import write_grf

HIP = np.array([-0.07, -0.066, 0.083])


def write_ik(path, t, hip_deg, knee_deg, ankle_deg, tilt_deg=0.0, ty=0.93):
    cols = ["time", "pelvis_tilt", "pelvis_tx", "pelvis_ty", "hip_flexion_r", "knee_angle_r", "ankle_angle_r"]
    rows = np.column_stack([t] + [np.broadcast_to(x, t.shape) for x in (tilt_deg, 0.0, ty, hip_deg, knee_deg, ankle_deg)])
    path.write_text(f"ik\nversion=1\nnRows={t.size}\nnColumns={len(cols)}\ninDegrees=yes\nendheader\n" + "\t".join(cols)
                    + "\n" + "\n".join("\t".join(f"{x:.12g}" for x in r) for r in rows) + "\n")
    return path


def grf_rows(t, force, point, torque):
    n = t.size
    z = np.zeros((n, 3))
    return np.hstack([np.broadcast_to(force, (n, 3)), np.broadcast_to(point, (n, 3)), z, z,
                      np.broadcast_to(torque, (n, 3)), z])


@pytest.fixture(scope="module")
def leg():
    return exo_pin.load_subject(exo_pin.Subject(height_m=1.8, mass_kg=72.6), "winter", geometry=False, friction=None)


def test_a_still_trial_is_the_fixed_leg_under_the_same_load(leg, tmp_path):
    """Every coordinate held: the pelvis is still and upright, so the free-flyer leg is the fixed leg with the load
    measured from the hip centre, turned from OpenSim's axes into the leg's."""
    t = np.linspace(0.0, 0.5, 31)
    ik = write_ik(tmp_path / "ik.mot", t, 10.0, -20.0, 5.0)
    F, P, M = np.array([30.0, 700.0, -10.0]), np.array([0.12, 0.0, 0.09]), np.array([0.0, 4.0, 0.0])
    grf = write_grf(tmp_path / "grf.mot", t, grf_rows(t, F, P, M))
    got = trial_moments(leg, ik, grf, HIP)
    q = np.radians([0.0, 10.0, 0.0, 20.0, 0.0, 5.0, 0.0])  # the planar model's signs: knee negative in flexion
    T, hip = OPENSIM_TO_LEG, np.array([0.0, 0.93, 0.0]) + HIP
    want = loaded_inverse_dynamics(leg.model, leg.create_data(), q, np.zeros(7), np.zeros(7),
                                   [Wrench("foot", T @ F, T @ (P - hip), T @ M)])
    np.testing.assert_allclose(got.q, np.broadcast_to(q, got.q.shape), atol=1e-9)
    np.testing.assert_allclose(got.tau, np.broadcast_to(want, got.tau.shape), rtol=1e-7, atol=1e-6)
    assert got.stance.all() and got.summary()["stance_samples"] == t.size
    np.testing.assert_allclose(got.force[:, 2], 700.0)


def test_a_ground_reaction_that_does_not_cover_or_never_loads_the_foot_is_refused(leg, tmp_path):
    t = np.linspace(0.0, 0.5, 31)
    ik = write_ik(tmp_path / "ik.mot", t, 10.0, -20.0, 5.0)
    short = write_grf(tmp_path / "short.mot", t[:20], grf_rows(t[:20], [0, 700.0, 0], [0.1, 0, 0.1], [0, 0, 0]))
    with pytest.raises(TrajectoryFileError, match=r"^--grf: .* covers 0-0.3\d* s; the motion runs 0-0.5 s"):
        trial_moments(leg, ik, short, HIP)
    idle = write_grf(tmp_path / "idle.mot", t, grf_rows(t, [0, 5.0, 0], [0.1, 0, 0.1], [0, 0, 0]))
    with pytest.raises(TrajectoryFileError, match=r"never loads the right foot"):
        trial_moments(leg, ik, idle, HIP)
    bare = tmp_path / "bare.mot"
    bare.write_text(ik.read_text().replace("pelvis_tilt", "lumbar_bending"))
    with pytest.raises(TrajectoryFileError, match=r"no 'pelvis_tilt' column"):
        trial_moments(leg, bare, write_grf(tmp_path / "g.mot", t, grf_rows(t, [0, 700.0, 0], [0.1, 0, 0.1], [0, 0, 0])), HIP)


def test_an_insole_loads_the_heel_frame_in_its_own_axes(leg, tmp_path):
    """A still trial under an insole's wrench (sole frame: the heel frame's axes, point on the sole) is the fixed leg
    under the same wrench on the heel frame, whatever the pelvis's place in the room."""
    t = np.linspace(0.0, 0.5, 31)
    ik = write_ik(tmp_path / "ik.mot", t, 10.0, -20.0, 5.0)
    F, P, mz = np.array([20.0, -5.0, 650.0]), np.array([0.12, 0.01, 0.0]), 2.0
    rows = "\n".join(f"{x:.6f},{F[0]},{F[1]},{F[2]},{P[0]},{P[1]},{mz}" for x in t)
    insole = tmp_path / "insole.csv"
    insole.write_text("t,fx,fy,fz,cop_x,cop_y,mz\n" + rows + "\n")
    got = trial_moments(leg, ik, insole, HIP)
    q = np.radians([0.0, 10.0, 0.0, 20.0, 0.0, 5.0, 0.0])
    want = loaded_inverse_dynamics(leg.model, leg.create_data(), q, np.zeros(7), np.zeros(7),
                                   [Wrench("heel", F, P, [0.0, 0.0, mz], world=False)])
    np.testing.assert_allclose(got.tau, np.broadcast_to(want, got.tau.shape), rtol=1e-7, atol=1e-6)
    assert got.stance.all() and got.about["load_on"].startswith("heel")
