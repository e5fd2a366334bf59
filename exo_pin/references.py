"""Reference trajectories named by a short text: a CSV file or a built-in motion.

The forms (what ``exo-pin track --trajectory`` accepts):

* ``paper:MODE:SPEED`` — Fig 10's range-of-motion movement ``MODE`` (``sequential`` or
  ``simultaneous``) at the joint speed ``SPEED`` deg/s (Table 2 has 10 ... 100), by
  :func:`exo_pin.motions.paper_motion`;
* ``gait:SEED[:SECONDS]`` — a gait-speed motion beyond the paper, by
  :func:`exo_pin.motions.gait_motion` (default duration that function's);
* anything else — the path of a trajectory CSV (``docs/conventions.md``), by
  :func:`exo_pin.trajectory.read_csv`, checked against the leg's range of motion.
"""

from __future__ import annotations

import math

from .errors import ExoPinError
from .motions import MODES, gait_motion, paper_motion
from .trajectory import Trajectory, read_csv

__all__ = ["reference_from_spec"]


def reference_from_spec(spec: str, rate_hz: float = 1000.0, what: str = "trajectory") -> Trajectory:
    """The trajectory ``spec`` names (forms in the module docstring), built-in motions sampled at ``rate_hz``.

    ``what`` prefixes the error messages (the CLI passes its option, ``--trajectory``). A CSV is
    read at its own samples (``rate_hz`` does not resample it).

    Raises:
        ValueError: a malformed ``paper:`` or ``gait:`` spec, an unknown mode, a non-positive
            speed or rate; :class:`~exo_pin.trajectory.TrajectoryFileError` (a ``ValueError``)
            for an unreadable or malformed file.
    """
    if spec.startswith("paper:"):
        parts = spec.split(":")
        if len(parts) != 3:
            raise ExoPinError(f"{what}: expected paper:MODE:SPEED_DEG_S, got {spec!r}")
        try:
            speed = float(parts[2])
        except ValueError:
            raise ExoPinError(f"{what}: bad speed in {spec!r}") from None
        if parts[1] not in MODES:
            raise ExoPinError(f"{what}: unknown mode {parts[1]!r} in {spec!r}; expected {' or '.join(MODES)}")
        if not (math.isfinite(speed) and speed > 0):
            raise ExoPinError(f"{what}: the speed in {spec!r} must be a positive finite number of deg/s")
        return paper_motion(parts[1], speed, rate_hz)
    if spec.startswith("gait:"):
        parts = spec.split(":")
        try:
            if len(parts) not in (2, 3):
                raise ValueError
            seed = int(parts[1])
            duration = {"duration_s": float(parts[2])} if len(parts) > 2 else {}
        except ValueError:
            raise ExoPinError(f"{what}: expected gait:SEED[:SECONDS], got {spec!r}") from None
        if seed < 0:
            raise ExoPinError(f"{what}: the seed in {spec!r} must be a whole number >= 0")
        if duration and not (math.isfinite(duration["duration_s"]) and duration["duration_s"] > 0):
            raise ExoPinError(f"{what}: the duration in {spec!r} must be a positive finite number of seconds")
        return gait_motion(seed, rate_hz=rate_hz, **duration)
    return read_csv(spec)
