"""`exo-pin demo`'s own steps (exo_pin.studies.demo): the model summary and the swing's inverse dynamics
(the whole demo runs in tests/test_cli.py)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from exo_pin.leg import dynamics as dyn
from exo_pin.studies import demo
from exo_pin.util.resources import JOINT_NAMES


def test_the_demos_control_rate():
    assert demo.CONTROL_RATE_HZ == 1000.0


def test_the_model_summary(robot, capsys):
    s = demo._model_summary(robot)
    assert "[2/9] mass matrix, gravity" in capsys.readouterr().out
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
    assert "[3/9]" in out and all(name in out for name in JOINT_NAMES)
    assert s["forward_inverse_roundtrip_max_error"] < 1e-8
    # the swing's speeds are amp * pi * cos(pi t) on 0 .. 2 s, 201 samples: friction is eq 41 at those speeds
    t = np.linspace(0.0, 2.0, 201)
    v = np.radians([10.0, 30.0, 10.0, 40.0, 10.0, 15.0, 10.0]) * np.pi * np.cos(np.pi * t)[:, None]
    np.testing.assert_allclose(list(s["peak_friction_nm"].values()), np.abs(robot.friction.torque(v)).max(axis=0),
                               rtol=1e-9)
    assert all(x > 0 for x in s["peak_torque_nm"].values())
    bare = demo._swing_summary(dataclasses.replace(robot, friction=None))
    assert bare["peak_torque_nm"] == pytest.approx(s["peak_torque_nm"]) and not any(bare["peak_friction_nm"].values())


def test_the_stance_step(robot, tmp_path, capsys):
    """Step 8: every controller on the three walking classes on the ground (the normative stance, the insole and the
    observer); CTC and the hybrid within their targets (issue 36: 0.3 and 0.5 deg, the hybrid at most half of
    pd_gravity's) with torques near the motion's own inverse dynamics with the load, which carries the body at the
    ankle."""
    from exo_pin.controllers import CONTROLLERS, network_for

    study = demo._stance_comparison(robot, "paper", tmp_path, False, network_for(CONTROLLERS, None),
                                    walking_seconds=1.5)
    assert "[8/9] the leg on the ground" in capsys.readouterr().out
    assert set(study.results) == {"walking_slow", "walking_fast", "walking_cgm23_spont"}
    assert not any(r.diverged for by in study.results.values() for r in by.values())
    for by in study.results.values():
        m = {name: r.metrics() for name, r in by.items()}
        assert max(m["ctc"]["max_abs_error_deg"]) < 0.3 and max(m["hybrid"]["max_abs_error_deg"]) < 0.5
        assert max(m["hybrid"]["max_abs_error_deg"]) < 0.5 * max(m["pd_gravity"]["max_abs_error_deg"])
        ratio = np.array(m["ctc"]["peak_abs_torque_nm"]) / np.array(m["ctc"]["reference_ideal_peak_nm"])
        assert ratio.max() < 2.0
        assert m["ctc"]["reference_ideal_peak_nm"][5] > 40.0  # the ankle under the body (hanging: a few N m)
    settings = json.loads((tmp_path / "report_stance" / "results.json").read_text())["settings"]
    assert settings["stance"]["sensing"] == "insole"
