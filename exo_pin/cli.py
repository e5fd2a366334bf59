"""The ``exo-pin`` command line (see ``shared/conventions.md``).

Bad input exits with status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .resources import COEFFICIENT_SETS
from .subject import Subject

__all__ = ["main", "build_parser"]


class UsageError(Exception):
    """Bad input from the command line: reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise UsageError(f"{self.prog}: error: {message}")


def add_subject_options(p: argparse.ArgumentParser) -> None:
    """``--height-in/--height-m`` and ``--weight-lb/--mass-kg`` (default 70 in, 170 lb)."""
    g = p.add_argument_group("subject (default 70 in, 170 lb)")
    h = g.add_mutually_exclusive_group()
    h.add_argument("--height-in", type=float, metavar="IN", help="height, inches (paper units)")
    h.add_argument("--height-m", type=float, metavar="M", help="height, metres")
    w = g.add_mutually_exclusive_group()
    w.add_argument("--weight-lb", type=float, metavar="LB", help="weight, pounds (paper units)")
    w.add_argument("--mass-kg", type=float, metavar="KG", help="body mass, kilograms")
    g.add_argument("--coefficients", default="paper", metavar="SET",
                   help=f"anthropometric coefficient set: {', '.join(COEFFICIENT_SETS)} or a .yaml path (default paper)")


def subject_from_args(args: argparse.Namespace) -> Subject:
    """The subject the options describe; ``ValueError`` names the offending option."""
    return Subject.from_options(args.height_in, args.weight_lb, args.height_m, args.mass_kg)


def _armature(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(x) for x in text.replace(",", " ").split()]
    except ValueError:
        raise ValueError(f"--armature: expected one number or seven, got {text!r}") from None


def cmd_urdf(args: argparse.Namespace) -> int:
    from .template import render_urdf

    subject = subject_from_args(args)
    urdf = render_urdf(subject, args.coefficients, _armature(args.armature))
    if args.output in (None, "-"):
        sys.stdout.write(urdf)
    else:
        out = Path(args.output)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(urdf, encoding="utf-8")
        print(f"wrote {out} ({subject}, coefficients {args.coefficients})", file=sys.stderr)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    run_demo(subject_from_args(args), args.coefficients, Path(args.output))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="exo-pin", description="Subject-parametric lower-limb exoskeleton models and controllers.")
    parser.add_argument("--version", action="version", version=f"exo_pin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser, required=True)

    p = sub.add_parser("urdf", help="write a subject's URDF", description="Render the subject's leg URDF from urdf/exo_leg.urdf.xacro.")
    add_subject_options(p)
    p.add_argument("--armature", metavar="KGM2", help="reflected rotor inertia, kg m^2: one value or seven (default leg.yaml: 0.01)")
    p.add_argument("--output", "-o", metavar="FILE", help="output file (default stdout)")
    p.set_defaults(func=cmd_urdf)

    p = sub.add_parser("demo", help="the main job on the default subject",
                       description="Build the default subject's model and report its anthropometry and dynamics.")
    add_subject_options(p)
    p.add_argument("--output", "-o", default="exo-pin-demo", metavar="DIR", help="output folder (default exo-pin-demo)")
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``exo-pin`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"exo-pin: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("exo-pin: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
