"""``exo-pin demo``: the main job, on the default subject with the shipped network.

1. the subject's model: URDF, anthropometry (eqs 15-35), mass matrix, gravity, inverse dynamics
   with and without friction, the paper's Figure 4;
2. the comparison study (:func:`exo_pin.studies.compare.comparison_study`, as ``exo-pin compare``):
   every controller on the sequential and simultaneous movements (Tables 6-7, Figs 14-28) and on
   normative walking, the robustness tables and the stability analysis (eq 48, Table 3, sampled
   loop), written to ``report/report.md`` with its figures;
3. the digital setting (beyond the paper): every controller on walking with the default actuators
   and the firmware loop at 1 kHz (:mod:`exo_pin.sampling`), its gains designed for it, into
   ``report_digital/``;
4. the leg on the ground (beyond the paper): every controller on walking under the normative stance load
   (:mod:`exo_pin.stance.walking_load`), the controllers knowing it through the insole, the pelvis IMU and the
   residual observer (:mod:`exo_pin.sim.sensing`), into ``report_stance/``;
5. meshcat replays of the hybrid on each movement as self-contained HTML pages.

The subject's model is rendered once, with its geometry, for all of them. It prints the tables
and takes a few minutes on two cores.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ..leg import dynamics as dyn
from ..leg.friction import plot_figure4
from ..leg.model import Robot, load_subject
from ..leg.subject import Subject
from ..motion.movements import DEFAULT_SPEED_DEG_S, MODES
from ..util.resources import JOINT_NAMES
from ..util.writing import write_text

__all__ = ["run_demo", "CONTROL_RATE_HZ"]

CONTROL_RATE_HZ = 1000.0
"""Control rate of the demo's runs, Hz: our choice (the paper gives none), with the implicit scheme
(the continuous-time loop of eq 45; :mod:`exo_pin.stability` on why not a sampled one at 1 kHz)."""


def _say(msg: str) -> None:
    print(msg, flush=True)


def run_demo(subject: Subject, coefficients: str, output: Path, robustness: bool = True,
             progress: bool = True, net=None, digital: bool = True, stance: bool = True) -> dict:
    """Run the demo into ``output``; its summary is also written as ``summary.json``.

    Parameters
    ----------
    subject : Subject
        The subject (the command line's default: 70 in, 170 lb).
    coefficients : str
        The anthropometric coefficient set (``paper``, ``winter``, ``de_leva`` or a YAML path).
    output : Path
        The demo's folder.
    robustness : bool
        Run the robustness tables (about a minute).
    progress : bool
        Show progress bars on stderr.
    net : InverseDynamicsModel, str or Path, optional
        The hybrid's network: a model, a shipped name or a checkpoint folder, resolved once here
        (:func:`exo_pin.controllers.network_for`; default :data:`~exo_pin.networks.checkpoint.DEFAULT_NETWORK`).
    digital : bool
        Also run walking in the digital setting (step 7).
    stance : bool
        Also run walking on the ground (step 8).

    Returns
    -------
    dict
        The summary: the model's numbers, each comparison run's metrics, the report's and the
        replays' paths, the elapsed time.
    """
    from ..controllers import CONTROLLERS, network_for

    t0 = time.perf_counter()
    net = network_for(CONTROLLERS, net)
    output.mkdir(parents=True, exist_ok=True)
    _say(f"[1/9] building the model of {subject} ({coefficients} coefficients)")
    robot = load_subject(subject, coefficients)
    write_text(output / "subject.urdf", robot.urdf)
    _say(robot.anthropometry.table())
    summary = {"subject": {"height_m": subject.height_m, "mass_kg": subject.mass_kg}, "coefficients": coefficients,
               **_model_summary(robot), **_swing_summary(robot)}
    _say("[4/9] the paper's Figure 4 (friction model)")
    plot_figure4(output / "figure4_friction.png")
    study = _comparison(robot, coefficients, output, robustness, progress, net)
    digital_study = _digital_comparison(subject, coefficients, output, progress, net) if digital else None
    stance_study = _stance_comparison(robot, coefficients, output, progress, net) if stance else None
    _say("[9/9] meshcat replays of the hybrid (self-contained HTML)")
    replays = _replays(robot, study.results, output)
    _print_tables(study)
    summary["comparison"] = {mode: {name: res.metrics() for name, res in by.items()} for mode, by in study.results.items()}
    summary["report"] = str(study.report)
    if digital_study is not None:
        _print_tables(digital_study, " (digital: default actuators, 1 kHz, 1 tick late, 17-bit encoder)")
        summary["comparison_digital"] = {mode: {name: res.metrics() for name, res in by.items()}
                                         for mode, by in digital_study.results.items()}
        summary["report_digital"] = str(digital_study.report)
    if stance_study is not None:
        _print_tables(stance_study, " (on the ground: normative stance, insole, pelvis IMU and residual observer)")
        summary["comparison_stance"] = {mode: {name: res.metrics() for name, res in by.items()}
                                        for mode, by in stance_study.results.items()}
        summary["report_stance"] = str(stance_study.report)
    summary["replays"] = replays
    summary["elapsed_s"] = time.perf_counter() - t0
    write_text(output / "summary.json", json.dumps(summary, indent=2))
    _say(f"\nwrote {output}/: subject.urdf, figure4_friction.png, report/report.md (+ figures), "
         + ("report_digital/report.md, " if digital else "") + ("report_stance/report.md, " if stance else "") +
         f"{', '.join(replays)}, summary.json in {summary['elapsed_s']:.0f} s")
    return summary


def _model_summary(robot: Robot) -> dict:
    """Step 2: the segment masses, the armature, M's smallest eigenvalue (upright and at the hip
    gimbal singularity) and the gravity torques at a pose."""
    _say("[2/9] mass matrix, gravity")
    data = robot.create_data()
    q0 = robot.neutral()
    q_gimbal = q0.copy()
    q_gimbal[JOINT_NAMES.index("hip_flexion")] = np.pi / 2
    q_pose = np.radians([10.0, 45.0, 5.0, 60.0, 5.0, 10.0, 5.0])
    summary = {
        "segment_mass_kg": {s.name: s.mass for s in robot.anthropometry.segments},
        "armature_kgm2": robot.armature.tolist(),
        "min_eig_M_zero_pose": dyn.min_mass_eigenvalue(robot.model, data, q0),
        "min_eig_M_hip_flexion_90deg": dyn.min_mass_eigenvalue(robot.model, data, q_gimbal),
        "gravity_nm_at_pose": dict(zip(JOINT_NAMES, dyn.gravity(robot.model, data, q_pose).tolist())),
    }
    _say(f"  smallest eigenvalue of M: {summary['min_eig_M_zero_pose']:.4g} kg m^2 upright, "
         f"{summary['min_eig_M_hip_flexion_90deg']:.4g} at 90 deg hip flexion (armature keeps it regular)")
    return summary


def _swing_summary(robot: Robot) -> dict:
    """Step 3: inverse dynamics (eq 38) of a 2 s, 0.5 Hz swing of every joint with and without
    friction (eqs 41-43), and the forward dynamics (eq 40) round trip."""
    _say("[3/9] inverse dynamics of a 2 s, 0.5 Hz swing of every joint, with and without friction")
    data = robot.create_data()
    t = np.linspace(0.0, 2.0, 201)
    w = np.pi
    amp = np.radians([10.0, 30.0, 10.0, 40.0, 10.0, 15.0, 10.0])
    centre = np.radians([-5.0, 30.0, 0.0, 45.0, 0.0, -10.0, 5.0])
    q = centre + amp * np.sin(w * t)[:, None]
    v = amp * w * np.cos(w * t)[:, None]
    a = -amp * w * w * np.sin(w * t)[:, None]
    tau = np.array([dyn.inverse_dynamics(robot.model, data, *s) for s in zip(q, v, a)])
    tau_f = np.array([dyn.inverse_dynamics(robot.model, data, *s, friction=robot.friction) for s in zip(q, v, a)])
    summary = {"peak_torque_nm": dict(zip(JOINT_NAMES, np.abs(tau).max(axis=0).tolist())),
               "peak_friction_nm": dict(zip(JOINT_NAMES, np.abs(tau_f - tau).max(axis=0).tolist()))}
    a_back = np.array([dyn.forward_dynamics(robot.model, data, qi, vi, ti, friction=robot.friction)
                       for qi, vi, ti in zip(q, v, tau_f)])
    summary["forward_inverse_roundtrip_max_error"] = float(np.abs(a_back - a).max())
    _say(f"  {'joint':20s} {'peak tau N m':>13s} {'peak friction N m':>18s}")
    for name in JOINT_NAMES:
        _say(f"  {name:20s} {summary['peak_torque_nm'][name]:13.3f} {summary['peak_friction_nm'][name]:18.3f}")
    _say(f"  ABA(RNEA) round trip, largest acceleration error: {summary['forward_inverse_roundtrip_max_error']:.2e} rad/s^2")
    return summary


def _comparison(robot: Robot, coefficients: str, output: Path, robustness: bool, progress: bool, net):
    """Steps 5 and 6: the comparison study (:func:`~exo_pin.studies.compare.comparison_study`) into ``output/report``."""
    from ..controllers import CONTROLLERS
    from ..sampling import Sampling
    from .compare import COMPARE_MODES, comparison_study

    speed, rate = DEFAULT_SPEED_DEG_S, CONTROL_RATE_HZ
    _say(f"[5/9] the controller comparison: {len(CONTROLLERS)} controllers x {len(MODES)} movements at "
         f"{speed:g} deg/s and walking (slow, fast and cgm23_spont, the walking no network saw), implicit at "
         f"{rate / 1000:g} kHz "
         f"(the hybrid's network: {net.network_name})")
    return comparison_study(robot, output / "report", modes=COMPARE_MODES, speed_deg_s=speed, sampling=Sampling(rate),
                            coefficients=coefficients, net=net, robustness=robustness,
                            progress=progress, before_robustness=lambda: _say(
                                "[6/9] robustness: plant mass +-20 %, sensor noise, torque limits, held-out subjects"))


def _digital_comparison(subject: Subject, coefficients: str, output: Path, progress: bool, net):
    """Step 7: walking in the digital setting, every controller designed for it, into ``output/report_digital``."""
    from ..sampling import DigitalLoop, Sampling
    from .compare import comparison_study

    loop = DigitalLoop()
    robot = load_subject(subject, coefficients, geometry=False, actuators="default")
    _say(f"[7/9] the digital setting: every controller on normative walking with the default actuators "
         f"({robot.actuators.name}), sampled at {CONTROL_RATE_HZ / 1000:g} kHz, {loop.delay_ticks} tick late, "
         f"{loop.encoder_bits}-bit encoders, velocity filtered at {loop.velocity_filter_hz:g} Hz")
    return comparison_study(robot, output / "report_digital", modes=("walking",), sampling=Sampling(CONTROL_RATE_HZ, loop),
                            coefficients=coefficients, net=net, robustness=False, progress=progress)


def _stance_comparison(robot: Robot, coefficients: str, output: Path, progress: bool, net,
                       walking_seconds: float | None = None):
    """Step 8: walking on the ground, every controller, the load sensed through the insole, into
    ``output/report_stance`` (``walking_seconds``: the runs' length, default the comparison's)."""
    from ..sampling import Sampling
    from .compare import comparison_study

    _say("[8/9] the leg on the ground: every controller on normative walking under the normative stance load "
         "(OpenSim's walking example's ground reaction scaled to the subject, the pelvis by Newton), knowing it "
         "through an insole (100 Hz, 20 ms late), a pelvis IMU and the residual observer (50 Hz)")
    return comparison_study(robot, output / "report_stance", modes=("walking",), sampling=Sampling(CONTROL_RATE_HZ),
                            coefficients=coefficients, net=net, robustness=False, progress=progress, stance="insole",
                            walking_seconds=walking_seconds)


def _replays(robot: Robot, results: dict, output: Path) -> list[str]:
    """Step 9: a self-contained meshcat page of the hybrid on each movement; their file names."""
    from .view import replay

    replays = []
    for mode, by_ctl in results.items():
        r = by_ctl["hybrid"]
        replays.append(replay(robot, r.t, r.q, r.q_ref, html=output / f"replay_hybrid_{mode}.html").name)
    return replays


def _print_tables(study, setting: str = "") -> None:
    """Tables 6-7 and the walking rows, and each robustness table."""
    from .compare import max_error_table
    from .robustness import robustness_table

    for mode, by_ctl in study.results.items():
        _say(f"\nMaximum |error| (deg), {mode} movement{setting}:\n")
        _say(max_error_table(by_ctl, mode))
    for mv, table in (study.robustness or {}).items():
        _say(f"\nRobustness (worst joint's maximum |error|, deg, {mv.replace('_', ' ')} movement):\n")
        _say(robustness_table(table))
