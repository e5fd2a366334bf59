"""``exo-pin demo``: the main job.

For now (the model issue) it builds the subject's model and reports it: URDF, anthropometry,
the mass matrix at the zero pose and at the hip gimbal, gravity torques, inverse dynamics of a
short motion with and without friction, and the paper's Figure 4. Later stages add the
controller comparison and the meshcat replay.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from . import dynamics as dyn
from .friction import plot_figure4
from .model import load_subject
from .resources import JOINT_NAMES
from .subject import Subject

__all__ = ["run_demo"]


def _say(msg: str) -> None:
    print(msg, flush=True)


def run_demo(subject: Subject, coefficients: str, output: Path) -> dict:
    """Run the demo into ``output`` and return its summary (also written as ``summary.json``)."""
    t0 = time.perf_counter()
    output.mkdir(parents=True, exist_ok=True)
    _say(f"[1/4] building the model of {subject} ({coefficients} coefficients)")
    robot = load_subject(subject, coefficients)
    (output / "subject.urdf").write_text(robot.urdf, encoding="utf-8")
    _say(robot.anthropometry.table())

    _say("[2/4] mass matrix, gravity")
    data = robot.create_data()
    q0 = robot.neutral()
    q_gimbal = q0.copy()
    q_gimbal[JOINT_NAMES.index("hip_flexion")] = np.pi / 2
    q_pose = np.radians([10.0, 45.0, 5.0, 60.0, 5.0, 10.0, 5.0])
    summary: dict = {
        "subject": {"height_m": subject.height_m, "mass_kg": subject.mass_kg},
        "coefficients": coefficients,
        "segment_mass_kg": {s.name: s.mass for s in robot.anthropometry.segments},
        "armature_kgm2": robot.armature.tolist(),
        "min_eig_M_zero_pose": dyn.min_mass_eigenvalue(robot.model, data, q0),
        "min_eig_M_hip_flexion_90deg": dyn.min_mass_eigenvalue(robot.model, data, q_gimbal),
        "gravity_nm_at_pose": dict(zip(JOINT_NAMES, dyn.gravity(robot.model, data, q_pose).tolist())),
    }
    _say(f"  smallest eigenvalue of M: {summary['min_eig_M_zero_pose']:.4g} kg m^2 upright, "
         f"{summary['min_eig_M_hip_flexion_90deg']:.4g} at 90 deg hip flexion (armature keeps it regular)")

    _say("[3/4] inverse dynamics of a 2 s, 0.5 Hz swing of every joint, with and without friction")
    t = np.linspace(0.0, 2.0, 201)
    w = np.pi
    amp = np.radians([10.0, 30.0, 10.0, 40.0, 10.0, 15.0, 10.0])
    centre = np.radians([-5.0, 30.0, 0.0, 45.0, 0.0, -10.0, 5.0])
    q = centre + amp * np.sin(w * t)[:, None]
    v = amp * w * np.cos(w * t)[:, None]
    a = -amp * w * w * np.sin(w * t)[:, None]
    tau = np.array([dyn.inverse_dynamics(robot.model, data, *s) for s in zip(q, v, a)])
    tau_f = np.array([dyn.inverse_dynamics(robot.model, data, *s, friction=robot.friction) for s in zip(q, v, a)])
    summary["peak_torque_nm"] = dict(zip(JOINT_NAMES, np.abs(tau).max(axis=0).tolist()))
    summary["peak_friction_nm"] = dict(zip(JOINT_NAMES, np.abs(tau_f - tau).max(axis=0).tolist()))
    a_back = np.array([dyn.forward_dynamics(robot.model, data, qi, vi, ti, friction=robot.friction)
                       for qi, vi, ti in zip(q, v, tau_f)])
    summary["forward_inverse_roundtrip_max_error"] = float(np.abs(a_back - a).max())
    _say(f"  {'joint':20s} {'peak tau N m':>13s} {'peak friction N m':>18s}")
    for name in JOINT_NAMES:
        _say(f"  {name:20s} {summary['peak_torque_nm'][name]:13.3f} {summary['peak_friction_nm'][name]:18.3f}")
    _say(f"  ABA(RNEA) round trip, largest acceleration error: {summary['forward_inverse_roundtrip_max_error']:.2e} rad/s^2")

    _say("[4/4] the paper's Figure 4 (friction model)")
    plot_figure4(output / "figure4_friction.png")
    summary["elapsed_s"] = time.perf_counter() - t0
    (output / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    _say(f"wrote {output}/subject.urdf, figure4_friction.png, summary.json in {summary['elapsed_s']:.1f} s")
    return summary
