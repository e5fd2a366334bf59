"""`exo-pin demo`'s own steps (exo_pin.studies.demo): the model summary and the swing's inverse dynamics
(the whole demo runs in tests/test_cli.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from exo_pin.leg import dynamics as dyn
from exo_pin.studies import demo
from exo_pin.util.resources import JOINT_NAMES


def test_the_demos_control_rate():
    assert demo.CONTROL_RATE_HZ == 1000.0


def test_the_model_summary(robot, capsys):
    s = demo._model_summary(robot)
    assert "[2/8] mass matrix, gravity" in capsys.readouterr().out
    assert s["segment_mass_kg"] == {seg.name: seg.mass for seg in robot.anthropometry.segments}
    assert s["armature_kgm2"] == pytest.approx([0.01] * 7, rel=1e-12) == robot.armature.tolist()
    assert s["min_eig_M_hip_flexion_90deg"] == pytest.approx(0.01, rel=1e-6)  # joints 1 and 3 aligned: the armature
    assert s["min_eig_M_zero_pose"] > s["min_eig_M_hip_flexion_90deg"]
    q = np.radians([10.0, 45.0, 5.0, 60.0, 5.0, 10.0, 5.0])
    assert list(s["gravity_nm_at_pose"]) == list(JOINT_NAMES)
    np.testing.assert_allclose(list(s["gravity_nm_at_pose"].values()), dyn.gravity(robot.model, robot.create_data(), q))


def test_the_swing_summary(robot, capsys):
    s = demo._swing_summary(robot)
    out = capsys.readouterr().out
    assert "[3/8]" in out and all(name in out for name in JOINT_NAMES)
    assert s["forward_inverse_roundtrip_max_error"] < 1e-8
    # the swing's speeds are amp * pi * cos(pi t) on 0 .. 2 s, 201 samples: friction is eq 41 at those speeds
    t = np.linspace(0.0, 2.0, 201)
    v = np.radians([10.0, 30.0, 10.0, 40.0, 10.0, 15.0, 10.0]) * np.pi * np.cos(np.pi * t)[:, None]
    np.testing.assert_allclose(list(s["peak_friction_nm"].values()), np.abs(robot.friction.torque(v)).max(axis=0),
                               rtol=1e-9)
    assert all(x > 0 for x in s["peak_torque_nm"].values())
    bare = demo._swing_summary(dataclasses.replace(robot, friction=None))
    assert bare["peak_torque_nm"] == pytest.approx(s["peak_torque_nm"]) and not any(bare["peak_friction_nm"].values())
