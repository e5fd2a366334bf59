"""``exo-pin view``: meshcat replay of a run folder or a trajectory CSV."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..errors import ExoPinError
from ..subject import Subject
from .options import PAGE, add_subject_options, declare_outputs, positive, subject_from_args, subject_given


def cmd_view(args: argparse.Namespace) -> int:
    """The replay as a self-contained HTML page (``--html``), or the live viewer (``--open``)."""
    from ..model import load_subject
    from ..motion.files import read_csv
    from ..results import SimResult
    from ..view import frame_rate, replay

    src = Path(args.source)
    if src.is_dir():
        t, q, q_ref, subj = SimResult.read(src)
        subject = (Subject(height_m=subj["height_m"], mass_kg=subj["mass_kg"]) if subj and not subject_given(args)
                   else subject_from_args(args))
        default_html = src / "replay.html"
    elif src.is_file() or src.suffix == ".csv":
        traj = read_csv(src)
        t, q, q_ref = traj.t, traj.q, None
        subject = subject_from_args(args)
        default_html = Path(src.stem + ".html")
    else:
        raise ExoPinError(f"view: {src}: not a run folder or a trajectory file")
    robot = load_subject(subject, args.coefficients)
    html = None if (args.open and args.html is None) else Path(args.html or default_html)
    fps = frame_rate(np.asarray(t, dtype=float), args.fps)
    if fps < args.fps:
        print(f"view: --fps {args.fps:g} is above the run's sampling rate: {fps:g} frames/s", file=sys.stderr)
    out = replay(robot, t, q, q_ref, html=html, fps=fps, open_browser=args.open, wait=args.open)
    if out is not None:
        print(f"wrote {out} (self-contained; opens offline)", file=sys.stderr)
    return 0


def register_view(sub) -> None:
    p = sub.add_parser("view", help="meshcat replay of a run or a trajectory; self-contained HTML export",
                       description="Replay an `exo-pin track` output folder (actual leg and the reference as a "
                                   "translucent ghost) or a trajectory CSV in meshcat, and export a self-contained HTML page.")
    p.add_argument("source", metavar="RUN_DIR|FILE.csv")
    add_subject_options(p)
    p.add_argument("--html", metavar="FILE", help="HTML export (default RUN_DIR/replay.html or FILE.html)")
    p.add_argument("--open", action="store_true", help="open the live viewer in a browser and wait (Ctrl-C ends)")
    p.add_argument("--fps", type=positive, default=30.0)
    declare_outputs(p, html=PAGE)
    p.set_defaults(func=cmd_view)


COMMANDS = {"view": register_view}
"""The commands of this module, by name, with the function that registers each."""
