"""``exo-pin moments``: a gait trial's joint moments on the subject's leg under its ground reaction and pelvis
motion (:mod:`exo_pin.stance`), with the drives against them."""

from __future__ import annotations

import argparse
import sys

from .footprints import FOLDER, declare_outputs
from .options import add_subject_options, subject_from_args
from .types import float_list, positive

MOMENTS_COEFFICIENTS = "winter"
"""``moments``' default coefficient set: the paper's shank (0.285 H, the knee's height above the floor) leaves
the foot about 7 cm short, which moves the ground reaction's lever arm (measured on OpenSim's walking example:
the ankle's stance moment 7.1 % of peak off OpenSim's with ``paper``, 1.8 % with ``winter``)."""


def _lowpass(text: str) -> float | None:
    return None if text == "none" else positive(text)


def _coefficients(args: argparse.Namespace, subject) -> tuple:
    """The coefficient set to load (the lab model's lengths written into ``DIR/coefficients.yaml`` where asked) and
    what the lengths are, for ``moments.json``."""
    from pathlib import Path

    from ..errors import ExoPinError
    from ..leg.anthropometry import with_lengths
    from ..motion.osim import segment_lengths

    segments = args.segments or ("model" if args.osim_model else "coefficients")
    if segments == "coefficients":
        return args.coefficients, {"from": f"the coefficient set {args.coefficients}"}
    if not args.osim_model:
        raise ExoPinError("--segments model: needs the lab's scaled model, --model FILE.osim", option="--segments")
    seg = segment_lengths(args.osim_model, args.side)
    metres = {"thigh": seg.thigh_m, "shank": seg.shank_m, "ankle_height": seg.ankle_height_m}
    folder = Path(args.output)
    folder.mkdir(parents=True, exist_ok=True)
    path = with_lengths(args.coefficients, subject.height_m, folder / "coefficients.yaml", metres,
                        Path(args.osim_model).name)
    return path, {"from": f"the model {args.osim_model} ({path.name}; masses and inertias {args.coefficients}'s)",
                  **{f"{k}_m": v for k, v in metres.items()}}


def cmd_moments(args: argparse.Namespace) -> int:
    from ..errors import ExoPinError
    from ..leg import load_subject
    from ..leg.actuators import load_actuators
    from ..stance.moments import trial_moments
    from ..stance.outputs import write_moments

    subject = subject_from_args(args)
    if args.hip is not None and len(args.hip) != 3:
        raise ExoPinError(f"--hip: expected three numbers X,Y,Z (m), got {len(args.hip)}", option="--hip")
    hip = args.osim_model or args.hip
    actuators = load_actuators(args.actuators)
    coefficients, lengths = _coefficients(args, subject)
    robot = load_subject(subject, coefficients, geometry=False, friction=None, armature=0.0)  # the limb's own
    result = trial_moments(robot, args.trajectory, args.grf, hip, side=args.side, pelvis_moving=args.pelvis == "moving",
                           lowpass_hz=args.lowpass)
    c3d = str(args.trajectory).lower().endswith(".c3d")
    hip_from = ("the model " + str(args.osim_model) if args.osim_model else "--hip" if args.hip is not None else
                "the C3D's pelvis markers (Harrington 2007)" if c3d else "gait2392's generic hip scaled to the height")
    write_moments(result, args.output, robot, actuators, extra={"hip_offset_from": hip_from, "segment_lengths": lengths})
    summary = result.summary()["phases"]
    stance = summary.get("stance", summary["trial"])
    peak = max(range(7), key=lambda j: stance["peak_abs_torque_nm"][j])
    print(f"wrote {args.output}: {result.t.size} samples, {int(result.stance.sum())} in stance; stance peak "
          f"{stance['peak_abs_torque_nm'][peak]:.1f} N m at joint {peak + 1}", file=sys.stderr)
    return 0


def register_moments(sub) -> None:
    from ..motion.gaitlab import SIDES

    p = sub.add_parser("moments", help="a gait trial's joint moments under its ground reaction (like OpenSim's ID)",
                       description="The joint torques the exo's leg needs along a gait trial: the trial's motion (an "
                                   "OpenSim IK .mot/.sto with its pelvis coordinates), its ground reaction on the "
                                   "foot and its pelvis's motion (a free-flyer root), as OpenSim's Inverse Dynamics "
                                   "tool computes them; writes moments.csv, moments.sto, moments.json, moments.png "
                                   "and, with drives, drives.csv and drives.png (docs/guide.md, the stance leg).")
    p.add_argument("--trajectory", required=True, metavar="IK.mot|IK.sto|TRIAL.c3d",
                   help="the trial's inverse kinematics, with the pelvis's coordinates (pelvis_tilt, _tx, _ty; "
                        "list, rotation and tz where the model has them), or a C3D's Plug-in Gait angles with its "
                        "pelvis markers (LASI, RASI, LPSI/RPSI or SACR; the hip centre by Harrington et al. 2007)")
    p.add_argument("--grf", required=True, metavar="LOADS.xml|GRF.mot|GRF.sto|TRIAL.c3d|INSOLE.csv",
                   help="its ground reaction: OpenSim's ExternalLoads .xml; a .mot/.sto with OpenSim's example "
                        "column names (ground_force_v*, _p*, ground_torque_*; 1_ for the left foot); a C3D's force "
                        "platforms (each contact given to the foot by its markers or the file's events); or an insole "
                        "CSV in the sole frame (t, fx, fy, fz, cop_x, cop_y, mz; docs/conventions.md)")
    add_subject_options(p)
    p.set_defaults(coefficients=MOMENTS_COEFFICIENTS)
    for action in p._actions:
        if action.dest == "coefficients":
            action.help = (f"anthropometric coefficient set (default {MOMENTS_COEFFICIENTS}: the paper's shank leaves "
                           "the foot 7 cm short and moves the ground reaction's lever arm, the ankle 7.1 %% of peak "
                           "off OpenSim's on its walking example against 1.8 %% with winter)")
    hip = p.add_mutually_exclusive_group()
    hip.add_argument("--model", dest="osim_model", metavar="FILE.osim", default=None,
                     help="the lab's scaled OpenSim model: the stance hip's centre in the pelvis from its hip joint")
    hip.add_argument("--hip", type=float_list, metavar="X,Y,Z", default=None,
                     help="the stance hip's centre in the pelvis frame, m, OpenSim axes (X forward, Y up, Z right; "
                          "default gait2392's generic right hip, (-0.0707, -0.0661, 0.0835) m, scaled to the height; "
                          "write --hip=-0.07,-0.066,0.083: a value that starts with a minus needs the =)")
    p.add_argument("--segments", choices=("model", "coefficients"), default=None,
                   help="the thigh, shank and ankle height: model (the default with --model): the scaled model's, "
                        "measured in its default pose, into DIR/coefficients.yaml with the set's masses and inertias; "
                        "coefficients (the default without): the coefficient set's fractions of height")
    p.add_argument("--side", choices=SIDES, default="right", help="the trial's leg the exo's leg takes (default right)")
    p.add_argument("--lowpass", type=_lowpass, default=6.0, metavar="HZ|none",
                   help="the coordinates' low-pass cut-off before differentiation, as OpenSim's Inverse Dynamics tool "
                        "(3rd-order Butterworth forward and backward; default 6 Hz, OpenSim's examples'); none: "
                        "exo_pin's cross-validated quintic spline")
    p.add_argument("--pelvis", choices=("moving", "still"), default="moving",
                   help="moving (default): the pelvis's accelerations reach the joints; still: held at its pose at "
                        "each sample, to show what its motion does")
    p.add_argument("--actuators", default="default", metavar="default|none|FILE.yaml",
                   help="the drives judged against the trial (default: the shipped set; none: no drive check)")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    declare_outputs(p, output=FOLDER)
    p.set_defaults(func=cmd_moments)


COMMANDS = {"moments": register_moments}
"""The commands of this module, by name, with the function that registers each."""
