"""``exo-pin view``: meshcat replay of a run folder or a trajectory file, and its motion as an OpenSim ``.mot``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..errors import ExoPinError
from ..leg.subject import Subject
from .footprints import DATA_FILE, PAGE, declare_outputs, view_page
from .gaitlab import add_gaitlab_options, announce_source, gaitlab_from_args, gaitlab_given
from .options import add_subject_options, subject_from_args, subject_given
from .types import positive


def cmd_view(args: argparse.Namespace) -> int:
    """The replay as a self-contained HTML page (``--html``), or the live viewer (``--open``); ``--mot``
    writes the motion as an OpenSim Storage file (alone, no page is built)."""
    from ..motion.formats import TRAJECTORY_FORMATS
    from ..motion.spec import read_trajectory_file
    from ..sim.results import SimResult

    src = Path(args.source)
    gaitlab = gaitlab_from_args(args)
    if src.is_dir():
        if option := gaitlab_given(args):
            raise ExoPinError(f"{option}: applies to a gait-lab trajectory file, not to the run folder {src}",
                              option=option)
        t, q, q_ref, subj = SimResult.read(src)
    elif src.is_file() or TRAJECTORY_FORMATS.find(src) is not None:
        traj = read_trajectory_file(src, what="--trajectory", **gaitlab)
        announce_source(traj)
        t, q, q_ref, subj = traj.t, traj.q, None, None
    else:
        raise ExoPinError(f"view: {src}: not a run folder or a trajectory file")
    if args.mot:
        from ..motion.gaitlab import write_mot

        print(f"wrote {write_mot(t, q, args.mot)} (OpenSim Storage, the exo's joints, degrees)", file=sys.stderr)
        if args.html is None and not args.open:
            return 0  # only the motion was asked for: no model, no page
    from ..leg.model import load_subject
    from ..studies.view import frame_rate, replay

    subject = (Subject(height_m=subj["height_m"], mass_kg=subj["mass_kg"]) if subj and not subject_given(args)
               else subject_from_args(args))
    robot = load_subject(subject, args.coefficients)
    html = view_page(args)  # the page the output check checked
    fps = frame_rate(np.asarray(t, dtype=float), args.fps)
    if fps < args.fps:
        print(f"view: --fps {args.fps:g} is above the run's sampling rate: {fps:g} frames/s", file=sys.stderr)
    out = replay(robot, t, q, q_ref, html=html, fps=fps, open_browser=args.open, wait=args.open)
    if out is not None:
        print(f"wrote {out} (self-contained; opens offline)", file=sys.stderr)
    return 0


def register_view(sub) -> None:
    from ..motion.formats import TRAJECTORY_FORMATS

    p = sub.add_parser("view", help="meshcat replay of a run or a trajectory; self-contained HTML export; .mot export",
                       description="Replay an `exo-pin track` output folder (actual leg and the reference as a "
                                   "translucent ghost) or a trajectory file (CSV, OpenSim .mot/.sto, C3D) in meshcat, "
                                   "and export a self-contained HTML page; --mot writes the motion as an OpenSim "
                                   "Storage file with the exo's joint names.")
    p.add_argument("source", metavar="RUN_DIR|" + TRAJECTORY_FORMATS.metavar(),
                   help="an `exo-pin track` output folder, or a trajectory file: " + TRAJECTORY_FORMATS.describe())
    add_subject_options(p)
    p.add_argument("--html", metavar="FILE", help="HTML export (default RUN_DIR/replay.html or FILE.html)")
    p.add_argument("--open", action="store_true", help="open the live viewer in a browser and wait (Ctrl-C ends)")
    p.add_argument("--fps", type=positive, default=30.0)
    p.add_argument("--mot", metavar="FILE.mot", default=None,
                   help="write the motion (a run's actual angles, or the trajectory file's) as an OpenSim Storage file "
                        "with the exo's joint names, in degrees; given alone, no page is built")
    add_gaitlab_options(p)
    declare_outputs(p, html=PAGE, mot=DATA_FILE)
    p.set_defaults(func=cmd_view)


COMMANDS = {"view": register_view}
"""The commands of this module, by name, with the function that registers each."""
