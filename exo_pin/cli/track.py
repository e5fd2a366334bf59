"""``exo-pin track``: one closed-loop run of a controller on a trajectory."""

from __future__ import annotations

import argparse
import json
import sys

from .footprints import DATA_FILE, FOLDER, declare_outputs
from .gaitlab import add_gaitlab_options, announce_source, gaitlab_from_args
from .options import (
    CONTROLLER_NAMES,
    actuators_from_args,
    add_actuator_option,
    add_digital_options,
    add_envelope_option,
    add_network_option,
    add_subject_options,
    envelope_demands,
    envelope_messages,
    envelope_record,
    load_reference,
    network_from_args,
    sampling_from_args,
    subject_from_args,
)
from .types import count0, non_negative, positive


def limit_messages(report: dict) -> list[str]:
    """The stderr lines of ``track --limits warn|clip``: one per joint outside the range (warn) or changed (clip)."""
    lines = []
    for key, j in report["joints"].items():
        which = {"upper": "its upper limit", "lower": "its lower limit", "both": "its limits"}[j["limit"]]
        joint = f"{key} ({j['name']}, range of motion {j['lower_deg']:g} .. {j['upper_deg']:g} deg)"
        share = f"{j['samples']} samples ({100 * j['fraction']:.1f} % of the reference, {j['duration_s']:.3g} s)"
        if report["mode"] == "warn":
            lines.append(f"exo-pin: warning: {joint}: the reference goes up to {j['max_excess_deg']:.2f} deg beyond "
                         f"{which} for {share}; tracked as given (--limits warn)")
        elif report["mode"] == "clip":
            lines.append(f"exo-pin: {joint}: the reference, up to {j['max_excess_deg']:.2f} deg beyond {which}, was "
                         f"saturated smoothly inside the range: cut by up to {j['max_cut_deg']:.2f} deg, {share} "
                         f"changed (--limits clip)")
    return lines


def _print_warnings(category, check) -> None:
    """Run ``check()`` and print each ``category`` warning it raises as an ``exo-pin: warning:`` line."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", category)
        check()
    for w in caught:
        print(f"exo-pin: warning: {w.message}", file=sys.stderr)


def _share(text: str) -> float:
    x = non_negative(text)
    if x > 1.0:
        raise argparse.ArgumentTypeError(f"expected a share from 0 to 1, got {text}")
    return x


def walking_stance_load(spec: str, robot, subject, sensing: str | None, reference) -> tuple:
    """``--stance``: the normative stance load of a ``walking:CLASS_OR_SPEED[:SECONDS]`` reference
    (:func:`exo_pin.stance.walking_load.walking_stance`) and what ``metrics.json`` says of it.

    Parameters
    ----------
    spec : str
        The reference (a built-in walking one).
    robot : Robot
    subject : Subject
        Its mass scales the load, its height the stride.
    sensing : str or None
        ``--grf-sensing`` (default insole).
    reference : Trajectory
        The reference as read (at the run's rate; before ``--limits``).

    Returns
    -------
    tuple
        ``(StanceLoad, dict)``.

    Raises
    ------
    ExoPinError
        Another reference.
    """
    from ..errors import ExoPinError
    from ..motion.walking import leg_length_m, parse_speed
    from ..stance.walking_load import walking_stance

    parts = spec.split(":")
    if parts[0] != "walking" or len(parts) not in (2, 3):
        raise ExoPinError(f"--stance: the normative stance is for the built-in walking (walking:CLASS_OR_SPEED"
                          f"[:SECONDS]), got {spec}; a trial's own load is --grf", option="--stance")
    load = walking_stance(robot, reference, parse_speed(parts[1]), subject.mass_kg, leg_length_m(subject.height_m))
    return load, {"grf": f"normative stance of {spec} (exo_pin.stance.walking_load)", "load_on": "foot",
                  "hip_offset_m": None, "sensing": sensing or "insole"}


def _stance_load(args: argparse.Namespace, robot, subject, reference) -> tuple:
    """``--grf``: the trial's load on the plant (:func:`exo_pin.stance.moments.trial_load`) and what ``metrics.json``
    says of it; (None, None) without it."""
    from ..errors import ExoPinError
    from ..motion.formats import TRAJECTORY_FORMATS
    from ..stance.moments import trial_load

    if args.stance:
        if args.grf is not None:
            raise ExoPinError("--stance: the built-in walking's normative stance; a trial's own load is --grf, not both",
                              option="--stance")
        return walking_stance_load(args.trajectory, robot, subject, args.grf_sensing, reference)
    if args.grf is None:
        for option, value in (("--model", args.osim_model), ("--grf-sensing", args.grf_sensing),
                              ("--observer-hz", args.observer_hz)):
            if value is not None:
                raise ExoPinError(f"{option}: applies to a stance run (--grf or --stance), and neither is given",
                                  option=option)
        return None, None
    row = TRAJECTORY_FORMATS.find(args.trajectory)
    if row is None or not row.gaitlab:
        raise ExoPinError(f"--grf: needs the trial's own motion as --trajectory (an OpenSim IK .mot/.sto or a C3D), "
                          f"got {args.trajectory}", option="--grf")
    _, load, about = trial_load(robot, args.trajectory, args.grf, args.osim_model, side=args.side, lowpass_hz=None)
    return load, {"grf": about["grf"], "load_on": about["load_on"], "hip_offset_m": about["hip_offset_m"],
                  "sensing": args.grf_sensing or "insole"}


def cmd_track(args: argparse.Namespace) -> int:
    """One run: ``metrics.json`` and ``timeseries.csv`` (and ``--mot``); status 1 if it diverged."""
    from ..controllers import make_controller
    from ..errors import SingularityWarning
    from ..leg.model import load_subject, warn_near_singularity
    from ..motion.limits import apply_limits
    from ..motion.trajectory import MIN_MOVEMENT_S
    from ..sim.results import check_run
    from ..sim.simulator import Plant, simulate
    subject = subject_from_args(args)
    sampling = sampling_from_args(args)
    robot = load_subject(subject, args.coefficients, geometry=False, actuators=actuators_from_args(args))
    controller = make_controller(args.controller, robot, sampling=sampling, net=network_from_args(args, [args.controller]))
    trajectory = load_reference(args.trajectory, args.control_rate, subject, check_limits=args.limits == "refuse",
                                announce=False, **gaitlab_from_args(args))
    check_run(trajectory.duration, args.control_rate, robot.model.nv, motion=f"--trajectory {args.trajectory}",
              rate="--control-rate", min_duration_s=MIN_MOVEMENT_S)
    read, (trajectory, limits_report) = trajectory, apply_limits(trajectory, args.limits)
    load, stance = _stance_load(args, robot, subject, read)
    plant = Plant(robot, mass_scale=args.mass_scale, torque_limit=args.torque_limits or None,
                  noise_q=args.noise_q, noise_v=args.noise_v, seed=args.seed, load=load, human_share=args.human_share)
    if load is not None:
        from ..sim.sensing import load_aware

        controller = load_aware(controller, plant, trajectory, args.control_rate, stance["sensing"], seed=args.seed,
                                delay_ticks=sampling.delay_ticks,
                                observer_hz=args.observer_hz, scheme=sampling.scheme)
        stance["known_terms"] = getattr(controller, "sensor", None) is not None
        stance["observer_hz"] = controller.observer.cutoff_hz if getattr(controller, "observer", None) else 0.0
    demands = envelope_demands(args.envelope, robot, {f"--trajectory {args.trajectory}": trajectory}, plant.model,
                               load=load)
    announce_source(read)  # after the last refusal (--envelope refuse): a refused run's stderr stays one line
    for line in limit_messages(limits_report) + envelope_messages(args.envelope, demands):
        print(line, file=sys.stderr)
    _print_warnings(SingularityWarning,
                    lambda: warn_near_singularity(trajectory.q, what=f"trajectory {trajectory.name or args.trajectory}"))
    if sampling.scheme == "zoh" and sampling.digital is None and controller.torque_pd:
        from ..errors import SampledStabilityWarning
        from ..paper import HYBRID_KP, HYBRID_KV
        from ..stability.continuous import check_control_rate

        _print_warnings(SampledStabilityWarning, lambda: check_control_rate(robot, args.control_rate, HYBRID_KP, HYBRID_KV))
    print(f"track: {args.controller} on {trajectory.name or args.trajectory} ({trajectory.duration:.2f} s), "
          f"{subject}, {sampling.label} at {args.control_rate:g} Hz"
          + (f", actuators {robot.actuators.name}" if robot.actuators is not None else ""), file=sys.stderr)
    result = simulate(controller, plant, trajectory, sampling, progress=True)
    out = result.write(args.output, extra={"reference_limits": limits_report,  # what --limits did to the reference
                                           "reference_envelope": envelope_record(args.envelope, demands, robot),
                                           "stance": stance, "human_share": args.human_share})
    metrics = result.metrics()
    print(json.dumps({k: metrics[k] for k in ("max_abs_error_deg", "rms_error_deg", "peak_abs_torque_nm",
                                               "reference_ideal_peak_nm", "mean_tick_us", "diverged")}, indent=1))
    if result.diverged:
        print(f"exo-pin: {result.message}", file=sys.stderr)
    print(f"wrote {out}/metrics.json and timeseries.csv", file=sys.stderr)
    if args.mot:
        import numpy as np

        from ..motion.gaitlab import write_mot

        done = np.all(np.isfinite(result.q), axis=1)  # a diverged run: the samples up to it
        print(f"wrote {write_mot(result.t[done], result.q[done], args.mot)} (the run's motion, the exo's joints, degrees)",
              file=sys.stderr)
    return 1 if result.diverged else 0


def register_track(sub) -> None:
    from ..motion.limits import LIMIT_MODES
    from ..sim.simulator import SCHEMES

    p = sub.add_parser("track", help="run one controller on one trajectory",
                       description="Closed-loop simulation of a controller on a trajectory; "
                                   "writes metrics.json and timeseries.csv.")
    p.add_argument("--controller", required=True, choices=CONTROLLER_NAMES,
                   help="controller (gains: the comparison's common tuning, exo_pin.controllers.tuning)")
    p.add_argument("--trajectory", required=True,
                   metavar="FILE.csv|FILE.mot|FILE.sto|FILE.c3d|paper:MODE:SPEED|random:SEED[:S]|walking:CLASS_OR_SPEED[:S]",
                   help="a trajectory CSV (docs/conventions.md), a gait-lab file (OpenSim .mot/.sto, C3D Plug-in Gait "
                        "angles; --side, --mapping, --gaps) or a built-in motion: a paper movement, a random gait "
                        "motion, or normative walking at a class (slow, fast; cgm23_spont, "
                        "for evaluation) or a speed in m/s")
    add_subject_options(p)
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--control-rate", type=positive, default=1000.0, metavar="HZ", help="control rate (default 1000)")
    p.add_argument("--scheme", default=None, choices=SCHEMES,
                   help="integration scheme (default implicit: the continuous-time loop; zoh: sampled control with the "
                        "paper's gains; --digital implies zoh)")
    p.add_argument("--mass-scale", type=positive, default=1.0, help="plant masses and inertias relative to the model")
    p.add_argument("--noise-q", type=non_negative, default=0.0, metavar="RAD", help="position sensor noise, std")
    p.add_argument("--noise-v", type=non_negative, default=0.0, metavar="RAD_S", help="velocity sensor noise, std")
    p.add_argument("--torque-limits", action="store_true", help="saturate at the URDF's effort limits")
    p.add_argument("--limits", default="refuse", choices=LIMIT_MODES,
                   help="a reference outside the range of motion: refuse (default) a file more than 10 deg beyond it; "
                        "warn: track it as given, one warning per joint outside (how far, how long); clip: saturate it "
                        "smoothly inside the range (velocities and accelerations by the chain rule) and report the cut "
                        "on stderr and in metrics.json")
    p.add_argument("--seed", type=count0, default=0, help="seed of the sensor noise")
    p.add_argument("--mot", metavar="FILE.mot", default=None,
                   help="also write the run's motion (the leg's actual angles) as an OpenSim Storage file with the "
                        "exo's joint names, in degrees")
    add_gaitlab_options(p)
    g = p.add_argument_group("stance (the leg on the ground; beyond the paper)")
    g.add_argument("--grf", metavar="LOADS.xml|GRF.mot|TRIAL.c3d|INSOLE.csv", default=None,
                   help="the trial's ground reaction (as `exo-pin moments --grf`): the plant carries it on the foot and "
                        "rides the trial's pelvis motion (from --trajectory's pelvis columns or markers)")
    g.add_argument("--stance", action="store_true",
                   help="with a built-in walking:CLASS_OR_SPEED[:SECONDS] reference: the leg on the ground under a "
                        "normative stance (the right foot's ground reaction and centre of pressure over stance from "
                        "OpenSim's walking example, scaled by the mass and the stride; the pelvis by Newton from both "
                        "feet; Schwartz 2008's pelvis angles: exo_pin.stance.walking_load)")
    g.add_argument("--grf-sensing", choices=("none", "insole", "exact"), default=None,
                   help="what the controllers know of it (with --grf; default insole: what an exoskeleton carries, "
                        "an instrumented insole's normal force and centre of pressure at 100 Hz, 20 ms late, and a "
                        "pelvis IMU; exact: the true load; none: a disturbance for the feedback). The model-based "
                        "controllers and the hybrid add the sensed load's known terms; pd and pd_gravity do not "
                        "(exo_pin.sim.sensing)")
    g.add_argument("--observer-hz", type=float, default=None, metavar="HZ",
                   help="with --grf: the residual observer's bandwidth (0: none; default 50 with --grf-sensing insole, 0 "
                        "otherwise): the encoders and the issued torque estimate what the model and the sensed terms "
                        "miss (the insole's unmeasured shear, its delay, the wearer)")
    g.add_argument("--human-share", type=_share, default=0.0, metavar="S",
                   help="the wearer's share of the motion's own joint torques (0 to 1; default 0, a wearer who cannot "
                        "help): a torque on the plant that no controller knows (exo_pin.sim.carried)")
    g.add_argument("--model", dest="osim_model", metavar="FILE.osim", default=None,
                   help="with --grf: the lab's scaled model, for the stance hip's centre in the pelvis (default "
                        "gait2392's generic hip scaled to the height)")
    add_actuator_option(p)
    add_envelope_option(p)
    add_digital_options(p)
    add_network_option(p)
    declare_outputs(p, output=FOLDER, mot=DATA_FILE)
    p.set_defaults(func=cmd_track)


COMMANDS = {"track": register_track}
"""The commands of this module, by name, with the function that registers each."""
