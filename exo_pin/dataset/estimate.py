"""What a data set will take, counted from its configuration before anything is planned or built.

:func:`estimate` counts the runs, rows and control steps of a :class:`~exo_pin.dataset.plan.GenerationConfig`
arithmetically (a motion's length from its duration and the rate, never by building it, so
``states=10**12`` or ``gait_duration_s=1e9`` costs nothing to count), and :func:`check_fits` refuses,
with :class:`~exo_pin.errors.ResourceError` naming the option and the estimate, a data set whose
plan, pieces or store cannot fit the machine's memory or file system.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path

from ..errors import ResourceError
from ..features import LEG
from ..util.budget import check_memory, human_bytes

__all__ = ["Size", "estimate", "check_fits", "CLI_NAMES", "RUN_BYTES", "STEP_BYTES"]

CLI_NAMES = {"states": "--states {}", "gait_motions": "--gait random:{}", "normative_motions": "--gait normative:{}",
             "gait_duration_s": "--gait-duration {}", "normative_duration_s": "--normative-duration {}",
             "walking_duration_s": "walking of {} s", "speeds_deg_s": "--speeds-deg-s {}", "rate_hz": "--control-rate {}"}
"""The ``generate`` option that sets each quantity (``{}``: its value), for messages from the command line."""

RUN_BYTES = 8 * (1 + LEG.n_inputs + LEG.n_outputs) ** 2 + 4 * 2 * LEG.n_outputs + 2 * 8 + 2 * 4 + 2 + 300
"""Memory per run while planning and writing: its tables (``run_moments`` dominates) and its Python records."""
STEP_BYTES = 8 * 3 * LEG.n_outputs * 3 + 8
"""Memory per control step of a trajectory while it is built (q, qd, qdd in float64, with the builders' temporaries)."""
ROW_BYTES = 4 * (LEG.n_inputs + LEG.n_outputs + 1)
"""Bytes per stored row, uncompressed (inputs, torques, run)."""
LABEL_BYTES = 4 * LEG.n_outputs * 3 + 8 * LEG.n_outputs
"""Memory per control step and subject of a batch (the labels and their checks)."""
WRITE_BYTES = 4 * (LEG.n_inputs + 1) * 2
"""Memory per control step and subject of the piece being written (its rows)."""
SAMPLE_BYTES = LABEL_BYTES + WRITE_BYTES
"""Memory per control step and subject of a piece (the labels, their checks and the rows as written)."""
MOTION_BYTES = 8 * 3 * LEG.n_outputs + 4 * 3 * LEG.n_outputs
"""Memory per control step of a motion a worker keeps for its batch (q, qd, qdd and the reference block)."""


@dataclass(frozen=True)
class Size:
    """A data set's counts.

    Parameters
    ----------
    runs : int
        Runs (one motion for one subject, or a states block for one of its subjects).
    rows : int
        Stored rows.
    motions : int
        Motions (states blocks included).
    longest_steps : int
        Control steps of the longest motion.
    longest : str
        The quantity that sets the longest motion (a :data:`CLI_NAMES` key).
    driver : str
        The quantity that makes the data set as big as it is: the count or the length of the
        motions that hold the most rows (a :data:`CLI_NAMES` key).
    """

    runs: int
    rows: int
    motions: int
    longest_steps: int
    longest: str
    driver: str


_COUNTS = {"gait_duration_s": "gait_motions", "normative_duration_s": "normative_motions",
           "walking_duration_s": "walking_duration_s", "speeds_deg_s": "speeds_deg_s"}


def estimate(config) -> Size:
    """Count a configuration's runs, rows and longest motion without listing its motions.

    Parameters
    ----------
    config : GenerationConfig
        The data set.

    Returns
    -------
    Size
    """
    from ..motion.movements import paper_motion_duration

    rate = float(config.rate_hz)
    n_subjects = len(config.subject_pairs) if config.subject_pairs else len(config.heights_in) * len(config.weights_lb)
    ds = int(config.downsample)
    fams = []  # (steps of its longest motion, its motions, its rows, the option setting its length)
    paper = [paper_motion_duration(m, v) * rate + 1 for m in config.modes for v in config.speeds_deg_s]
    if paper:
        fams.append((max(paper), len(paper), sum(math.ceil(n / ds) for n in paper) * n_subjects, "speeds_deg_s"))
    for duration, count, what in ((config.gait_duration_s, config.gait_motions, "gait_duration_s"),
                                  (config.normative_duration_s, config.normative_motions, "normative_duration_s"),
                                  (config.walking_duration_s, len(config.walking), "walking_duration_s")):
        if count:
            steps = duration * rate + 1
            fams.append((steps, count, math.ceil(steps / ds) * count * n_subjects, what))
    runs = sum(f[1] for f in fams) * n_subjects
    blocks = -(-int(config.states) // (config.states_block * config.states_subjects))
    if blocks:
        fams.append((min(config.states_block, config.states), blocks, int(config.states), "states"))
    runs += blocks * config.states_subjects
    longest = max(fams, key=lambda f: f[0])
    big = max(fams, key=lambda f: f[2])
    # The family holding the most rows: too many motions, or motions too long (a length 1,000 times
    # the defaults' 10 s at 1 kHz counts like 1,000 motions).
    driver = big[3]
    if big[3] != "states":
        length_key = "rate_hz" if rate > 1000.0 else big[3]
        driver = length_key if big[0] / 10_000 >= big[1] or big[3] == "speeds_deg_s" else _COUNTS[big[3]]
    return Size(int(runs), int(sum(f[2] for f in fams)), int(sum(f[1] for f in fams)), int(longest[0]), longest[3],
                driver)


def _what(config, size: Size, key: str, names: dict) -> str:
    """The message's subject: the option that sets ``key`` and its value, with the counts."""
    value = min(config.speeds_deg_s, default=0) if key == "speeds_deg_s" else getattr(config, key)
    shown = f"{value:g}" if isinstance(value, float) else str(value)
    name = names.get(key, key + "={}")
    return (f"{name.format(shown)} ({size.rows:.3g} rows in {size.runs:.3g} runs; the longest motion "
            f"{size.longest_steps:.3g} steps)")


def check_fits(config, workers: int = 1, path: str | Path | None = None, names: dict | None = None) -> Size:
    """Refuse a data set that cannot fit the machine: its plan and the pieces in flight in memory, its store on disk.

    Parameters
    ----------
    config : GenerationConfig
        The data set.
    workers : int, optional
        Worker processes computing pieces at once.
    path : str or Path, optional
        Where the store goes: its file system must be able to hold it (uncompressed, an upper bound).
    names : dict, optional
        The option that sets each quantity (default: the configuration's field names; the command
        line passes :data:`CLI_NAMES`).

    Returns
    -------
    Size

    Raises
    ------
    ResourceError
        Memory or disk estimated beyond the machine's.
    """
    from .lockstep import BATCH_SAMPLES
    from .plan import PIECE_SAMPLES

    names = names or {}
    size = estimate(config)
    check_memory(size.runs * RUN_BYTES + size.motions * 2000, _what(config, size, size.driver, names),
                 "ask for fewer rows or runs")
    longest, w = size.longest_steps, max(int(workers), 1)
    piece = max(longest, min(PIECE_SAMPLES, longest * max(size.runs, 1)))  # a piece holds at least one run
    batch = max(piece, min(BATCH_SAMPLES, longest * max(size.runs, 1)))  # a batch holds at least one piece
    key = "rate_hz" if config.rate_hz > 1000.0 and size.longest != "states" else size.longest
    # Each worker builds its batch's motions (one at a time; it keeps them, at most as many steps
    # as the batch's samples) and labels them; the caller builds every motion to plan it, holds
    # the batches that come back and writes them piece by piece.
    motions = min(batch, longest * max(size.motions, 1)) * MOTION_BYTES
    check_memory(longest * STEP_BYTES * (1 + w) + w * motions + batch * LABEL_BYTES * (2 + w) + piece * WRITE_BYTES * 2,
                 _what(config, size, key, names), "make the motions shorter or the rate lower")
    if path is not None:
        where = Path(path).resolve()
        while not where.exists() and where != where.parent:
            where = where.parent
        total = shutil.disk_usage(where).total
        need = size.rows * ROW_BYTES
        if need > total:
            raise ResourceError(f"{_what(config, size, size.driver, names)} needs about {human_bytes(need)} of disk; "
                                f"the file system holding {where} has {human_bytes(total)} in all")
    return size
