"""``exo-pin urdf`` (the subject's URDF, MJCF or OpenSim model) and ``exo-pin inspect`` (a Lagrangian model beside
Pinocchio's)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import ExoPinError
from ..util.writing import write_text
from .footprints import FILE, FOLDER, declare_outputs
from .options import add_actuator_option, add_network_option, add_subject_options, load_reference, subject_from_args


def _armature(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(x) for x in text.replace(",", " ").split()]
    except ValueError:
        raise ExoPinError(f"--armature: expected one number or seven, got {text!r}") from None


_SUFFIXES = {".urdf": ("a URDF", "urdf"), ".mjcf": ("an MJCF", "mjcf"), ".osim": ("an OpenSim", "osim")}
_FILE_OF = {"urdf": ".urdf", "mjcf": ".xml", "osim": ".osim"}


def _check_format(args: argparse.Namespace) -> None:
    """Refuse an ``--output`` named for another format, and ``--pelvis`` (or the drive trains) the format lacks."""
    fmt = args.format
    suffix = Path(args.output).suffix.lower() if args.output not in (None, "-") else ""
    if suffix in _SUFFIXES and _SUFFIXES[suffix][1] != fmt:
        kind, other = _SUFFIXES[suffix]
        raise ExoPinError(f"--output: {args.output} is {kind} file name, but --format is {fmt}; give --format "
                          f"{other} or a {_FILE_OF[fmt]} file", option="--output")
    if args.pelvis is not None and fmt != "osim":
        raise ExoPinError(f"--pelvis: only with --format osim (the {fmt.upper()} has a fixed pelvis)", option="--pelvis")
    if fmt == "osim":
        for option, value in (("--armature", args.armature), ("--actuators", args.actuators)):
            if value not in (None, "none"):
                raise ExoPinError(f"{option}: not with --format osim: an OpenSim coordinate carries no rotor inertia and "
                                  "the model has no actuators (exo_pin.leg.opensim_model)", option=option)


def cmd_urdf(args: argparse.Namespace) -> int:
    """The subject's URDF (Table 1, eqs 15-35) or, with ``--format mjcf|osim``, its MJCF or OpenSim model, to stdout
    or ``--output``."""
    from ..leg.anthropometry import compute_anthropometry, resolve_coefficients
    from ..leg.template import render_urdf

    fmt = args.format
    _check_format(args)
    subject = subject_from_args(args)
    coefficients = resolve_coefficients(args.coefficients)
    compute_anthropometry(subject, coefficients)  # physical segments, checked before a URDF is written
    from ..leg.actuators import load_actuators

    actuators = load_actuators(args.actuators or "none")
    if actuators is not None and args.armature is not None:
        raise ExoPinError("--armature: give --armature or --actuators, not both (an actuator set carries its reflected "
                          "inertia)", option="--armature")
    if fmt == "mjcf":
        from ..leg.mjcf import render_mjcf

        text = render_mjcf(subject, coefficients, _armature(args.armature), actuators)
    elif fmt == "osim":
        from ..leg.opensim_model import render_osim

        text = render_osim(subject, coefficients, args.pelvis or "welded")
    else:
        text = render_urdf(subject, coefficients, _armature(args.armature), actuators)
    if args.output in (None, "-"):
        sys.stdout.write(text)
    else:
        out = Path(args.output)
        out.parent.mkdir(parents=True, exist_ok=True)
        write_text(out, text)
        print(f"wrote {out} ({fmt.upper()}, {subject}, coefficients {args.coefficients})", file=sys.stderr)
    return 0


def cmd_inspect(args: argparse.Namespace) -> int:
    """The learned M, gravity and friction of a Lagrangian model beside Pinocchio's for a subject."""
    from ..leg.model import load_subject
    from ..networks import inspect_network, resolve

    net = resolve(args.network)  # only read: the comparison evaluates a copy
    if not net.separates_terms:
        raise ExoPinError(f"--network: {args.network} is not a Lagrangian model (its M, gravity and friction are not "
                          "separate terms); train one with `exo-pin train --model lagrangian`")
    subject = subject_from_args(args)
    robot = load_subject(subject, args.coefficients, geometry=False)
    trajectory = load_reference(args.trajectory, 1000.0, subject)
    out = Path(args.output)
    s = inspect_network(net, robot, trajectory, out, {"network": str(args.network), "subject": str(subject),
                                                     "trajectory": args.trajectory})
    figs = s["figures"]
    print(f"M, relative Frobenius error along {args.trajectory}: median {s['mass_matrix_relative_error']['median']:.3g}, "
          f"max {s['mass_matrix_relative_error']['max']:.3g}")
    print("gravity, RMS error / RMS (N m): " + ", ".join(
        f"q{j + 1} {e:.3g}/{r:.3g}" for j, (e, r) in enumerate(zip(s["gravity_rms_error_nm"], s["gravity_rms_nm"]))))
    print("friction, Coulomb torque learned / model (N m): " + ", ".join(
        f"q{j + 1} {a:.3g}/{b:.3g}" for j, (a, b) in enumerate(zip(s["friction_learned"]["coulomb_torque"],
                                                                   (s["friction_model"] or {}).get("coulomb_torque",
                                                                                                   [0.0] * 7)))))
    print(f"wrote {out}/inspect.json and {', '.join(figs)}", file=sys.stderr)
    return 0


def register_urdf(sub) -> None:
    p = sub.add_parser("urdf", help="write a subject's URDF (or its MJCF for MuJoCo, or its OpenSim model)",
                       description="Render the subject's leg URDF from urdf/exo_leg.urdf.xacro; with --format mjcf, "
                                   "convert it through MuJoCo's URDF compiler to MJCF (docs/guide.md, MuJoCo); with "
                                   "--format osim, write it as an OpenSim 4 model (docs/guide.md, OpenSim).")
    add_subject_options(p)
    p.add_argument("--format", choices=("urdf", "mjcf", "osim"), default="urdf",
                   help="urdf (default); mjcf: MuJoCo's model, the same kinematics, inertias, limits and armature, "
                        "without friction (exo_pin.leg.mjcf); osim: OpenSim's model, the same kinematics, inertias and "
                        "limits, coordinates named as the joints, without friction, armature or muscles "
                        "(exo_pin.leg.opensim_model)")
    p.add_argument("--pelvis", choices=("welded", "free"),
                   help="with --format osim: the pelvis welded to ground (default) or free (six coordinates "
                        "pelvis_rx ... pelvis_tz, in the leg's world axes)")
    p.add_argument("--armature", metavar="KGM2",
                   help="reflected rotor inertia, kg m^2: one value or seven (default leg.yaml: 0.01); not with "
                        "--format osim")
    add_actuator_option(p)
    p.add_argument("--output", "-o", metavar="FILE", help="output file (default stdout)")
    declare_outputs(p, output=FILE)
    p.set_defaults(func=cmd_urdf)


def register_inspect(sub) -> None:
    p = sub.add_parser("inspect", help="a Lagrangian model's learned M, gravity and friction beside Pinocchio's",
                       description="Plot and print a Lagrangian model's mass matrix (eigenvalues along a motion), gravity "
                                   "torques and friction curves beside the subject's Pinocchio model and eqs 41-43.")
    add_network_option(p, shipped=("lagrangian",), default="lagrangian",
                       help="the shipped Lagrangian model (default) or a checkpoint of `exo-pin train --model lagrangian`")
    add_subject_options(p)
    p.add_argument("--trajectory", default="walking:slow", metavar="SPEC",
                   help="the motion along which M and gravity are compared (default walking:slow)")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    declare_outputs(p, output=FOLDER)
    p.set_defaults(func=cmd_inspect)


COMMANDS = {"urdf": register_urdf, "inspect": register_inspect}
"""The commands of this module, by name, with the function that registers each."""
