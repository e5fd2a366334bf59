"""Reference trajectories named by a short text: a trajectory file (CSV or gait-lab) or a built-in motion.

The forms (what ``exo-pin track --trajectory`` accepts):

* ``paper:MODE:SPEED`` — Fig 10's range-of-motion movement ``MODE`` (``sequential`` or
  ``simultaneous``) at the joint speed ``SPEED`` deg/s (Table 2 has 10 ... 100), by
  :func:`exo_pin.motion.movements.paper_motion`;
* ``random:SEED[:SECONDS]`` — a member of the random family beyond the paper, by
  :func:`exo_pin.motion.movements.random_motion` (default duration that function's);
  ``gait:SEED[:SECONDS]``, the family's former name, is the same;
* ``walking:CLASS_OR_SPEED[:SECONDS]`` — normative walking (real gait data) at a class
  (``slow``, ``fast``) or a speed in m/s, scaled to the subject's leg length, by
  :func:`exo_pin.motion.walking.walking_motion` (default 5 s);
* ``normative:SEED[:SECONDS]`` — a member of the normative walking family (the ``generate
  --gait normative:N`` motions), by :func:`exo_pin.motion.walking.normative_motion` (default 4 s);
* a path ending in ``.mot``, ``.sto`` (OpenSim Storage) or ``.c3d`` (Plug-in Gait/CGM angle points),
  any case — a gait-lab file, by its reader in :data:`exo_pin.motion.formats.TRAJECTORY_FORMATS`
  (:func:`~exo_pin.motion.gaitlab.read_storage`, :func:`~exo_pin.motion.gaitlab.read_c3d`), with ``side``,
  ``mapping`` and ``gaps`` saying which leg, which columns and what a missing sample gets;
* anything else — the path of a trajectory CSV (``docs/conventions.md``), by
  :func:`exo_pin.motion.files.read_csv`; ``side="left"``, a ``mapping`` or ``gaps="fill"`` are refused
  for it (a CSV holds the exo's own q1..q7 and refuses NaN), as for a built-in motion.

A file must be a regular file (a FIFO or a device is refused before it is opened, as one that would block or
never end) of at most its kind's size (:data:`exo_pin.motion.texttables.TEXT_MAX_BYTES`,
:data:`exo_pin.motion.c3dfiles.C3D_MAX_BYTES`), and last at least 0.1 s.

Every file is checked against the leg's range of motion.

What a reference outside the range of motion gets (``exo-pin track --limits``) is
:func:`exo_pin.motion.limits.apply_limits`'s: ``refuse`` (a file more than 10 deg out is refused on reading),
``warn`` (tracked as given, its excess reported) or ``clip`` (saturated smoothly inside by
:func:`exo_pin.motion.limits.clip_to_limits`).
"""

from __future__ import annotations

import inspect
import math
import os

from ..errors import ExoPinError
from ..leg.subject import Subject
from ..util.reading import shown
from .limits import LIMIT_MARGIN_RAD
from .movements import MODES, paper_motion, paper_motion_duration, random_motion
from .trajectory import Trajectory, check_movement, check_rate
from .walking import NOMINAL_LEG_M, leg_length_m, normative_motion, parse_speed, walking_motion

__all__ = ["reference_from_spec", "read_trajectory_file", "BUILTIN_PREFIXES"]

BUILTIN_PREFIXES = ("paper", "random", "gait", "normative", "walking")
"""The spec prefixes (``PREFIX:...``) of the built-in motions."""

_DEFAULT_SECONDS = {name: inspect.signature(build).parameters["duration_s"].default
                    for name, build in (("random", random_motion), ("gait", random_motion), ("normative", normative_motion))}


def _option(name: str, what: str) -> str:
    """How a message names the keyword ``name``: its command-line option where ``what`` is one."""
    return f"--{name}" if what.startswith("--") else name


def _refuse_gaitlab_options(side: str, mapping, gaps: str, what: str, target: str) -> None:
    """Refuse ``side``, ``mapping`` or ``gaps`` given for ``target``, which is not a gait-lab file."""
    from .formats import GAITLAB_SUFFIXES
    from .gaitlab import GAP_MODES
    from .labreaders import check_side

    check_side(side, _option("side", what))
    if gaps not in GAP_MODES:
        raise ExoPinError(f"{_option('gaps', what)}: expected one of {', '.join(GAP_MODES)}, got {shown(gaps)}")
    given = [f"{_option(k, what)} {v}" for k, v, default in (("side", side, "right"), ("gaps", gaps, "refuse"))
             if v != default]
    if mapping is not None:
        given.insert(0, f"{_option('mapping', what)} {mapping if not isinstance(mapping, dict) else '(a dict)'}")
    if given:
        verb = "applies" if len(given) == 1 else "apply"
        raise ExoPinError(f"{given[0].split()[0]}: {', '.join(given)} {verb} only to gait-lab files "
                          f"({', '.join(GAITLAB_SUFFIXES)}), and {target}")


def read_trajectory_file(path: str | os.PathLike, side: str = "right", mapping=None, gaps: str = "refuse",
                         check_limits: bool = True, what: str = "trajectory") -> Trajectory:
    """A trajectory file by its extension (:func:`exo_pin.motion.formats.trajectory_format`): a gait-lab file
    (``.mot``, ``.sto``, ``.c3d``, any case) or a CSV (``.csv``, and any other suffix).

    Parameters
    ----------
    path : str or PathLike
        The file.
    side : {"right", "left"}, optional
        Gait-lab files: which leg drives the exo's (:func:`exo_pin.motion.gaitlab.read_gaitlab`).
    mapping : str, Path or dict, optional
        Gait-lab files: a user mapping (:func:`exo_pin.motion.gaitlab.load_mapping`).
    gaps : {"refuse", "fill", "trim"}, optional
        Gait-lab files: what a missing sample of a used column gets (:func:`exo_pin.motion.gaps.handle_gaps`).
    check_limits : bool, optional
        Refuse an angle more than 10 deg beyond the range of motion (the default).
    what : str, optional
        Prefixes the messages about ``side``, ``mapping``, ``gaps`` (``--trajectory``: they name the
        options ``--side``, ``--mapping``, ``--gaps``).

    Returns
    -------
    Trajectory
        A :class:`~exo_pin.motion.gaitlab.RecordedTrajectory` (with its ``source``) for a gait-lab file.

    Raises
    ------
    ExoPinError
        ``side``, ``mapping`` or ``gaps`` given for a CSV, or what the reader raises.
    """
    from .formats import trajectory_format

    path = os.fspath(path)
    margin = LIMIT_MARGIN_RAD if check_limits else None
    row = trajectory_format(path, otherwise=".csv")
    if row.gaitlab:
        return row.reader(path, side=side, mapping=mapping, gaps=gaps, limits_margin_rad=margin,
                          what=_option("mapping", what), option=what)
    _refuse_gaitlab_options(side, mapping, gaps, what, f"{path} is a trajectory CSV (exo_pin's right-leg q1..q7, no gaps)")
    return row.reader(path, limits_margin_rad=margin, option=what)


def reference_from_spec(spec: str, rate_hz: float = 1000.0, what: str = "trajectory",
                        subject: Subject | None = None, check_limits: bool = True, rate_what: str = "rate_hz",
                        side: str = "right", mapping=None, gaps: str = "refuse") -> Trajectory:
    """The trajectory ``spec`` names (forms in the module docstring), built-in motions sampled at ``rate_hz``.

    Parameters
    ----------
    spec : str
        ``paper:MODE:SPEED``, ``random:SEED[:SECONDS]`` (or ``gait:``), ``walking:CLASS_OR_SPEED[:SECONDS]``,
        ``normative:SEED[:SECONDS]`` or the path of a trajectory CSV.
    rate_hz : float, optional
        The built-in motions' sampling rate, Hz. A CSV is read at its own samples (``rate_hz``
        does not resample it).
    what : str, optional
        Prefixes the error messages (the CLI passes its option, ``--trajectory``).
    subject : Subject, optional
        Sets the leg length that scales a ``walking:`` or ``normative:`` reference (default: a
        0.9 m leg).
    check_limits : bool, optional
        A file with an angle more than 10 deg beyond the range of motion is refused (the
        default); false: it is read as it is, for :func:`exo_pin.motion.limits.apply_limits` to
        clip or report.
    rate_what : str, optional
        How the messages name the rate (the CLI: ``--control-rate``).
    side : {"right", "left"}, optional
        A gait-lab file's leg that drives the exo's (``--side``); only for ``.mot``, ``.sto``, ``.c3d``.
    mapping : str, Path or dict, optional
        A gait-lab file's user mapping (``--mapping``, :func:`exo_pin.motion.gaitlab.load_mapping`).
    gaps : {"refuse", "fill", "trim"}, optional
        What a gait-lab file's missing sample gets (``--gaps``).

    Returns
    -------
    Trajectory
        For a gait-lab file a :class:`~exo_pin.motion.gaitlab.RecordedTrajectory`, whose ``source``
        describes the reading (``source.describe()``: the line the command line prints).

    Raises
    ------
    ExoPinError
        (a ``ValueError``) Not a string, a malformed ``paper:``, ``gait:``, ``walking:`` or
        ``normative:`` spec, an unknown mode or class, a non-positive speed, duration or rate, or
        a motion too short to be one movement (:func:`~exo_pin.motion.trajectory.check_movement`).
    ResourceError
        A built-in motion too long for the machine's memory at ``rate_hz``.
    TrajectoryFileError
        (an ``ExoPinError``) An unreadable or malformed file, or one far outside the range of motion.
        ``side``, ``mapping`` or ``gaps`` given for a built-in motion or a CSV is an ``ExoPinError`` too.

    Examples
    --------
    >>> from exo_pin.motion.spec import reference_from_spec
    >>> tr = reference_from_spec("paper:sequential:100", rate_hz=100.0)
    >>> tr.name, tr.q.shape, round(tr.duration, 2)
    ('sequential_100deg_s', (2364, 7), 23.63)
    >>> walk = reference_from_spec("walking:slow:2", rate_hz=200.0)
    >>> walk.name, walk.n, walk.duration
    ('walking_slow', 401, 2.0)
    >>> reference_from_spec("paper:sequential:100", rate_hz=0, rate_what="--control-rate")
    Traceback (most recent call last):
    ...
    exo_pin.errors.ExoPinError: --control-rate: must be > 0, got 0
    """
    if not isinstance(spec, (str, os.PathLike)):
        raise ExoPinError(f"{what}: expected a motion spec or a file path, got {type(spec).__name__} {spec!r}")
    check_rate(rate_hz, rate_what)
    spec = os.fspath(spec)
    if spec.partition(":")[0] in BUILTIN_PREFIXES and ":" in spec:
        _refuse_gaitlab_options(side, mapping, gaps, what, f"{spec} is a built-in motion of exo_pin's right leg")

    def checked(duration_s: float) -> None:
        check_movement(duration_s, rate_hz, motion=f"{what} {spec}", rate=rate_what)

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
        checked(paper_motion_duration(parts[1], speed))
        return paper_motion(parts[1], speed, rate_hz)
    leg = NOMINAL_LEG_M if subject is None else leg_length_m(subject.height_m)  # scales walking references
    for prefix, build in (("random", random_motion), ("gait", random_motion), ("normative", normative_motion)):
        if not spec.startswith(prefix + ":"):
            continue
        parts = spec.split(":")
        try:
            if len(parts) not in (2, 3):
                raise ValueError
            seed = int(parts[1])
            duration = {"duration_s": float(parts[2])} if len(parts) > 2 else {}
        except ValueError:
            raise ExoPinError(f"{what}: expected {prefix}:SEED[:SECONDS], got {spec!r}") from None
        if seed < 0:
            raise ExoPinError(f"{what}: the seed in {spec!r} must be a whole number >= 0")
        if duration and not (math.isfinite(duration["duration_s"]) and duration["duration_s"] > 0):
            raise ExoPinError(f"{what}: the duration in {spec!r} must be a positive finite number of seconds")
        checked(duration.get("duration_s", _DEFAULT_SECONDS[prefix]))
        return build(seed, rate_hz=rate_hz, **duration, **({} if build is random_motion else {"leg_m": leg}))
    if spec.startswith("walking:"):
        parts = spec.split(":")
        if len(parts) not in (2, 3) or not parts[1]:
            raise ExoPinError(f"{what}: expected walking:CLASS_OR_SPEED[:SECONDS], got {spec!r}")
        try:
            speed = parse_speed(parts[1])
            seconds = float(parts[2]) if len(parts) > 2 else 5.0
        except (ExoPinError, ValueError):
            raise ExoPinError(f"{what}: expected walking:CLASS_OR_SPEED[:SECONDS] with a class (slow, fast, cgm23_spont) or "
                              f"a speed in m/s, got {spec!r}") from None
        if not (math.isfinite(seconds) and seconds > 0):
            raise ExoPinError(f"{what}: the duration in {spec!r} must be a positive finite number of seconds")
        checked(seconds)
        try:
            return walking_motion(speed, seconds, rate_hz, leg)
        except ExoPinError as exc:
            raise ExoPinError(f"{what}: {exc}") from None
    traj = read_trajectory_file(spec, side=side, mapping=mapping, gaps=gaps, check_limits=check_limits, what=what)
    checked(traj.duration)  # a file is read at its own samples: its length, and the run's rate
    return traj
