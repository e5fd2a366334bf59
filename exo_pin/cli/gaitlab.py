"""A gait-lab trajectory file's options, shared by ``track``, ``compare`` and ``view``: ``--side``, ``--mapping``,
``--gaps`` (:mod:`exo_pin.motion.gaitlab`), and the one line that says how the file was read."""

from __future__ import annotations

import argparse
import sys


def add_gaitlab_options(p) -> None:
    """``--side``, ``--mapping``, ``--gaps`` on ``p``: how a ``.mot``, ``.sto`` or ``.c3d`` file maps onto the leg."""
    from ..motion.gaitlab import GAP_MODES, MAX_GAP_S, SIDES

    g = p.add_argument_group("gait-lab files: OpenSim .mot/.sto, C3D (docs/guide.md, gait-lab files)")
    g.add_argument("--side", choices=SIDES, default="right",
                   help="which leg of the recording drives the exo's right leg (default right; left: its _l columns "
                        "or L... points, mirrored onto the right leg with the same anatomical signs)")
    g.add_argument("--mapping", metavar="FILE.yaml", default=None,
                   help="the file's columns as the exo's joints, instead of the model found from the columns: "
                        "COLUMN: {joint: NAME, sign: 1|-1, offset_deg: DEG} per line (a C3D's columns: its point "
                        "labels as LABEL.X, .Y, .Z, e.g. RKneeAnglesV.X; docs/conventions.md)")
    g.add_argument("--gaps", choices=GAP_MODES, default="refuse",
                   help="a missing sample in a used column (a C3D residual < 0, a nan cell): refuse (default); fill "
                        f"it by the cubic spline through the valid samples (spans up to {MAX_GAP_S:g} s, not at either "
                        "end; how many and the longest are said); or trim the recording to its longest span without a "
                        "gap (what is cut is said, in frames and seconds)")


def gaitlab_from_args(args: argparse.Namespace) -> dict:
    """``--side``, ``--mapping``, ``--gaps`` as :func:`exo_pin.motion.spec.reference_from_spec`'s keywords."""
    return {"side": args.side, "mapping": args.mapping, "gaps": args.gaps}


def gaitlab_given(args: argparse.Namespace) -> str | None:
    """The first of ``--mapping``, ``--side``, ``--gaps`` given other than its default, or None."""
    given = {"--mapping": args.mapping is not None, "--side": args.side != "right", "--gaps": args.gaps != "refuse"}
    return next((option for option, on in given.items() if on), None)


def announce_source(traj) -> None:
    """Print, once, how a gait-lab trajectory was read (model, side, columns, held, ignored, gaps) on stderr."""
    source = getattr(traj, "source", None)
    if source is not None:
        print(source.describe(), file=sys.stderr)
