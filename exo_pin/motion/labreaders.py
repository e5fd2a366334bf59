"""A gait-lab file's table as the leg's trajectory: :func:`read_storage` (OpenSim Storage) and :func:`read_c3d`.

What they do (the mapping of columns onto joints, the left leg, gaps, units and the checks) is
:mod:`exo_pin.motion.gaitlab`'s docstring; that module is the door (:func:`~exo_pin.motion.gaitlab.read_gaitlab`
chooses between these two by the file's suffix, through :data:`exo_pin.motion.formats.TRAJECTORY_FORMATS`)
and re-exports what is here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError, TrajectoryFileError
from ..util.reading import shown
from ..util.resources import JOINT_NAMES, rom_limits
from .c3dfiles import c3d_table
from .files import MIN_ROWS_DERIVED, _check_angles, _check_duration, _check_times, _derived
from .gaps import GAP_MODES, handle_gaps
from .labfiles import LabTable, storage_table
from .limits import LIMIT_MARGIN_RAD
from .lowpass import lowpass_derive
from .mappings import (
    MODELS,
    Channel,
    angle_points,
    detect_model,
    knee_sign,
    load_mapping,
    model_channels,
    plug_in_gait_channels,
)
from .trajectory import Trajectory

__all__ = ["read_storage", "read_c3d", "GaitLabSource", "RecordedTrajectory", "SIDES", "check_side"]

SIDES = ("right", "left")
"""Which leg of the recording drives the exo's (right) leg."""
_KNEE_HYPEREXTENSION_DEG = 10.0
"""A detected model whose knee reads more hyperextended than this in most samples is a wrong guess."""


@dataclass(frozen=True)
class GaitLabSource:
    """Where a gait-lab trajectory came from and how its columns became the leg's joints.

    Parameters
    ----------
    file : str
        The file's name.
    reading : str
        The format and model, e.g. ``OpenSim gait2392/gait2354`` or ``mapping walk.yaml``.
    side : str
        ``right`` or ``left`` (empty for a user mapping, which names its columns).
    channels : tuple of Channel
        The columns used, in joint order.
    held : tuple of str
        The exo's joints held at zero (the file has no column for them).
    ignored : tuple of str
        The file's columns (C3D: points) not used.
    units : str
        How the angles were read (``inDegrees=yes``, ``degrees assumed``, ...).
    gaps : str, optional
        What ``gaps="fill"`` filled (empty: none).
    notes : str, optional
        Anything else read differently from the header (an ``nRows`` or ``nColumns`` off), or which of a C3D's angle
        sets was taken.
    knee : str, optional
        Which sign the knee's column was read with and why, where the data told it (empty: the model's).
    """

    file: str
    reading: str
    side: str
    channels: tuple[Channel, ...]
    held: tuple[str, ...]
    ignored: tuple[str, ...]
    units: str
    gaps: str = ""
    notes: str = ""
    knee: str = ""

    def describe(self, max_ignored: int = 8) -> str:
        """The one line the command line prints: model, side, each column's joint, what is held and ignored.

        Parameters
        ----------
        max_ignored : int, optional
            The most ignored columns named (the count follows).

        Returns
        -------
        str
        """
        how = ", ".join(x for x in ((f"{self.side} leg" if self.side else ""), self.units, self.notes) if x)
        identity = all(c.column == c.joint and c.sign == 1 and not c.offset_deg for c in self.channels)
        parts = [f"{len(self.channels)} joints by name" if identity and self.channels else
                 ", ".join(c.describe() for c in self.channels) or "no joint"]
        if self.knee:
            parts.append(self.knee)
        if self.held:
            parts.append(f"held at 0: {', '.join(self.held)}")
        if self.ignored:
            names = ", ".join(self.ignored[:max_ignored]) + (", ..." if len(self.ignored) > max_ignored else "")
            parts.append(f"ignored: {names} ({len(self.ignored)} column{'s' if len(self.ignored) != 1 else ''})")
        if self.gaps:
            parts.append(self.gaps)
        return f"trajectory {self.file}: {self.reading} ({how}): " + "; ".join(parts)


@dataclass(frozen=True, eq=False)
class RecordedTrajectory(Trajectory):
    """A :class:`~exo_pin.motion.trajectory.Trajectory` read from a gait-lab file, with how it was read.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    q, qd, qdd : ndarray, shape (n, 7)
        rad, rad/s, rad/s^2.
    name : str, optional
        The file's stem.
    source : GaitLabSource, optional
        The file, its mapping and what was held, ignored and filled.
    """

    source: GaitLabSource | None = None


# ---------------------------------------------------------------- mapping, the trajectory
def _listed(names, most: int = 12) -> str:
    names = list(names)
    return ", ".join(shown(x, 40).strip("'") for x in names[:most]) + (", ..." if len(names) > most else "")


def _points(table: LabTable) -> list[str]:
    return list(dict.fromkeys(c.rpartition(".")[0] for c in table.columns))


def _c3d_column(table: LabTable, column: str) -> str | None:
    """A mapping's C3D column as the table names it: ``LABEL.X``, the label with or without its subject prefix,
    the axis in either case; None if the file has no such point."""
    label, dot, axis = column.rpartition(".")
    name = f"{label.rpartition(':')[2]}.{axis.upper()}"
    return name if dot and axis.upper() in ("X", "Y", "Z") and name in table.columns else None


def _mapped(table: LabTable, mapping, what: str, c3d: bool) -> tuple[str, tuple[Channel, ...]]:
    """A user mapping's channels, each column found in the table (C3D: :func:`_c3d_column`)."""
    channels = load_mapping(mapping, what=what)
    label = f"mapping {Path(mapping).name}" if not isinstance(mapping, Mapping) else "mapping"
    found = []
    for ch in channels:
        column = ch.column if ch.column in table.columns else _c3d_column(table, ch.column) if c3d else None
        if column is None:
            if c3d:
                angles = angle_points(_points(table))
                has = (f"its angle points: {_listed(angles)}" if angles else f"its points: {_listed(_points(table))}")
                form = "; a C3D column is LABEL.X, LABEL.Y or LABEL.Z" if "." not in ch.column else ""
            else:
                has, form = f"its columns: {_listed(table.columns)}", ""
            raise TrajectoryFileError(f"{table.where}: column {shown(ch.column).strip(chr(39))} (in the {label}) is "
                                      f"not in the file{form}; {has}", file=table.where, column=ch.column)
        found.append(Channel(column, ch.joint, ch.sign, ch.offset_deg))
    return ("C3D, " if c3d else "OpenSim Storage, ") + label, tuple(found)


def _plug_in_gait(table: LabTable, side: str) -> tuple[str, tuple[Channel, ...], str]:
    """A C3D's angle points for the side (any suffix, one set: :func:`plug_in_gait_channels`), or the refusal."""
    s, other = ("R", "L") if side == "right" else ("L", "R")
    points = _points(table)
    channels, note = plug_in_gait_channels(points, s)
    if channels:
        return "C3D Plug-in Gait angles", channels, note
    hint = (f"; the file has the {'left' if other == 'L' else 'right'} side's: use --side "
            f"{'left' if other == 'L' else 'right'}" if plug_in_gait_channels(points, other)[0] else "")
    angles = angle_points(points)
    has = f"its angle points: {_listed(angles)}" if angles else f"no angle points; its points: {_listed(points) or 'none'}"
    raise TrajectoryFileError(f"{table.where}: no Plug-in Gait/CGM angle points for the {side} side ({s}HipAngles, "
                              f"{s}KneeAngles, {s}AnkleAngles, with or without a suffix){hint}; {has}; or give "
                              "--mapping naming its columns LABEL.X|Y|Z", file=table.where, column=f"{s}HipAngles")


def _resolve(table: LabTable, side: str, mapping, what: str, c3d: bool) -> tuple[str, str, tuple[Channel, ...], str]:
    """(reading, side shown, channels present, how): the user mapping's, or the model's for the side; ``how`` is
    ``mapping``, ``fixed`` (the columns tell the model), ``knee`` (the knee's sign is the data's to tell) or a
    C3D's note on its angle set."""
    if mapping is not None:
        if side != "right":
            option = "--side" if what.startswith("--") else "side"
            raise ExoPinError(f"{option}: {side} with a mapping, which names the file's columns itself (the left leg's, "
                              f"if those are the ones it maps): leave {option} out", option=option)
        reading, channels = _mapped(table, mapping, what, c3d)
        return reading, "", channels, "mapping"
    if c3d:
        reading, channels, note = _plug_in_gait(table, side)
        return reading, side, channels, note
    model = detect_model(table.columns)
    if model is None:
        raise TrajectoryFileError(f"{table.where}: columns of no known model (gait2392/2354, Rajagopal 2015, "
                                  f"gait10dof18musc: hip_flexion_r ...; or exo_pin's joint names): "
                                  f"{_listed(table.columns)}; give --mapping FILE.yaml", file=table.where)
    title, spec = MODELS[model]
    if model == "exo_pin":
        if side != "right":
            raise ExoPinError(f"{table.where}: holds exo_pin's joints, which are the right leg's; --side {side} does "
                              "not apply", file=table.where, option="--side")
        return title, "", tuple(ch for ch in model_channels(spec) if ch.column in table.columns), "mapping"
    s = side[0]
    if f"hip_flexion_{s}" not in table.columns:
        other = "left" if s == "r" else "right"
        raise TrajectoryFileError(f"{table.where}: no column hip_flexion_{s} for the {side} leg (the file has the "
                                  f"{other} leg's hip_flexion_{other[0]}: use --side {other})", file=table.where,
                                  column=f"hip_flexion_{s}")
    present = tuple(ch for ch in model_channels(spec, s=s) if ch.column in table.columns)
    return title, side, present, ("fixed" if model == "rajagopal2015" else "knee")


def check_side(side: str, option: str = "side") -> str:
    """``side`` if it is one of :data:`SIDES`, else an :class:`~exo_pin.errors.ExoPinError` naming ``option``.

    Parameters
    ----------
    side : str
        The leg of a recording (``right``, ``left``).
    option : str, optional
        Who gave it, for the message.

    Returns
    -------
    str
    """
    if side not in SIDES:
        raise ExoPinError(f"{option}: expected one of {', '.join(SIDES)}, got {shown(side)}", option=option)
    return side


def _check_side_gaps(side: str, gaps: str) -> None:
    check_side(side)
    if gaps not in GAP_MODES:
        raise ExoPinError(f"gaps: expected one of {', '.join(GAP_MODES)}, got {shown(gaps)}")


def _knee(channels: tuple[Channel, ...], values: NDArray, how: str, reading: str) -> tuple[tuple[Channel, ...], str, str]:
    """Where the columns cannot tell the model's knee sign, the data's (:func:`knee_sign`): the channels, the
    reading's title and the line's reason."""
    k = next((i for i, ch in enumerate(channels) if ch.joint == "knee_flexion"), None)
    if how != "knee" or k is None:
        return channels, reading, ""
    ch = channels[k]
    sign, reason = knee_sign(np.degrees(values[:, k]), ch.column, ch.sign)
    if sign != ch.sign:
        channels = channels[:k] + (Channel(ch.column, ch.joint, sign, ch.offset_deg),) + channels[k + 1:]
        reading += ", its knee as Rajagopal 2015's" if sign > 0 else ", its knee as gait2392's"
    return channels, reading, reason


def _hyperextended(q: NDArray, knee: Channel | None, how: str, reading: str, where: str) -> None:
    """Refuse a model found from the columns whose knee reads hyperextended in most samples: a wrong guess."""
    if how != "fixed" or knee is None:
        return
    hyper = float(np.mean(q[:, JOINT_NAMES.index("knee_flexion")] < -math.radians(_KNEE_HYPEREXTENSION_DEG)))
    if hyper > 0.5:
        sense = "negative" if knee.sign < 0 else "positive"
        raise TrajectoryFileError(
            f"{where}: column {knee.column}: read as {reading} (knee {sense} in flexion), the knee is hyperextended "
            f"beyond {_KNEE_HYPEREXTENSION_DEG:g} deg in {100 * hyper:.0f} % of the samples: the file's model is "
            "probably another (Rajagopal 2015's knee is positive in flexion, gait2392's negative); give --mapping "
            "FILE.yaml", file=where, column=knee.column)


def _trajectory(path: Path, table: LabTable, side: str, mapping, gaps: str, limits, limits_margin_rad: float | None,
                progress: bool, what: str, c3d: bool, lowpass_hz: float | None = None) -> RecordedTrajectory:
    """The leg's trajectory from a parsed table: mapping, gaps, units, the checks and the derivatives (the
    cross-validated spline, or OpenSim's low-pass and interpolating spline: :mod:`exo_pin.motion.lowpass`)."""
    where = table.where
    reading, shown_side, channels, how = _resolve(table, side, mapping, what, c3d)
    used = [ch.column for ch in channels]
    for col in used:
        if col in table.twice:
            raise TrajectoryFileError(f"{where}: row {table.twice[col]} (labels): column {col} appears more than once",
                                      file=where, row=table.twice[col], column=col)
    n = table.t.size
    if n < MIN_ROWS_DERIVED:
        raise TrajectoryFileError(f"{where}: needs at least {MIN_ROWS_DERIVED} samples (velocities and accelerations are "
                                  f"derived by a quintic spline), has {n}", file=where)
    _check_times(table.t, where, rows=table.rows, row_word=table.row_word,
                 column="time" if not c3d else "time (POINT:RATE)")
    values = np.column_stack([table.read(c) for c in used]) if used else np.empty((n, 0))
    values, keep, filled = handle_gaps(table, used, values, gaps)
    t, rows = table.t[keep], table.rows[keep]
    _check_duration(t, where)
    if table.in_degrees:
        values = np.radians(values)
    elif table.radians_assumed and values.size and np.abs(values).max() > 2 * math.pi:
        i, k = map(int, np.argwhere(np.abs(values) > 2 * math.pi)[0])
        raise TrajectoryFileError(f"{where}: {table.row_word} {rows[i]}, column {used[k]}: {values[i, k]:.4g} is "
                                  f"beyond 2 pi: the header has no inDegrees line and OpenSim reads this file as radians, "
                                  "but its angles look like degrees; add inDegrees=yes to the header", file=where,
                                  row=int(rows[i]), column=used[k])
    channels, reading, knee_note = _knee(channels, values, how, reading)
    q = np.zeros((t.size, len(JOINT_NAMES)))
    labels = list(JOINT_NAMES)
    for k, ch in enumerate(channels):
        j = JOINT_NAMES.index(ch.joint)
        q[:, j] = ch.sign * values[:, k] + math.radians(ch.offset_deg)
        labels[j] = f"{ch.column} ({ch.joint})"
    _hyperextended(q, next((ch for ch in channels if ch.joint == "knee_flexion"), None), how, reading, where)
    if limits is None and limits_margin_rad is not None:
        limits = rom_limits()
    if limits_margin_rad is not None:
        _check_angles(q, limits, limits_margin_rad, where, rows=rows, columns=labels, row_word=table.row_word)
    if lowpass_hz is None:
        q, qd, qdd = _derived(t, q, None, None, where, progress, rows=rows, columns=labels, row_word=table.row_word)
    else:
        q, qd, qdd = lowpass_derive(t, q, lowpass_hz)
    held = tuple(j for j in JOINT_NAMES if j not in {ch.joint for ch in channels})
    ignored = tuple(_ignored(table.columns, used, c3d))
    low = f"low-pass {lowpass_hz:g} Hz (OpenSim's Inverse Dynamics filter)" if lowpass_hz is not None else ""
    notes = "; ".join(x for x in (table.notes, how if how not in ("mapping", "fixed", "knee") else "", low) if x)
    source = GaitLabSource(path.name, reading, shown_side, channels, held, ignored, table.units, filled, notes, knee_note)
    return RecordedTrajectory(t, q, qd, qdd, name=path.stem, source=source)


def _ignored(columns: list[str], used: list[str], c3d: bool) -> list[str]:
    if not c3d:
        return [c for c in dict.fromkeys(columns) if c not in used]
    used_points = {c.rpartition(".")[0] for c in used}
    return [p for p in dict.fromkeys(c.rpartition(".")[0] for c in columns) if p not in used_points]


def read_storage(path: str | Path, side: str = "right", mapping: str | Path | Mapping | None = None,
                 gaps: str = "refuse", limits: tuple[ArrayLike, ArrayLike] | None = None,
                 limits_margin_rad: float | None = LIMIT_MARGIN_RAD, progress: bool = True,
                 what: str = "mapping", option: str = "path", lowpass_hz: float | None = None) -> RecordedTrajectory:
    """Read an OpenSim Storage file (``.mot``, ``.sto``) as the leg's trajectory (:mod:`exo_pin.motion.gaitlab`).

    Parameters
    ----------
    path : str or Path
        The file.
    side : {"right", "left"}, optional
        Which leg's columns (``_r`` or ``_l``) drive the exo's leg.
    mapping : str, Path or mapping, optional
        A user mapping (:func:`load_mapping`) instead of the model found from the columns.
    gaps : {"refuse", "fill", "trim"}, optional
        What a ``nan`` cell in a used column gets (:func:`exo_pin.motion.gaps.handle_gaps`).
    limits : (array, array), optional
        (lower, upper) joint limits, rad (default the leg's range of motion).
    limits_margin_rad : float or None, optional
        How far beyond ``limits`` an angle may go; None: not checked.
    progress : bool, optional
        A progress bar while a long recording is smoothed.
    what : str, optional
        How messages about the mapping name it (the command line: ``--mapping``).
    option : str, optional
        How messages about the file itself name it (the command line: ``--trajectory``).
    lowpass_hz : float, optional
        OpenSim's coordinate low-pass at this cut-off instead of the cross-validated spline (``exo-pin moments``).

    Returns
    -------
    RecordedTrajectory
        Named after the file's stem; ``source`` says how it was read.

    Raises
    ------
    TrajectoryFileError
        A malformed file (no ``endheader``, no ``time``, a ragged row, a cell that is not a number,
        an ``nColumns`` off by more than one), a FIFO, device or folder, a file over
        :data:`~exo_pin.motion.labfiles.STORAGE_MAX_BYTES`, columns of no known model, a mapped column
        missing or named twice, a gap (unless filled or trimmed), degrees read as radians, a Rajagopal
        2015 knee that reads hyperextended, too few samples or less than 0.1 s, angles far outside the
        range of motion, or samples no smooth curve follows (a step); ``file``, ``row`` and ``column`` say
        where.
    ExoPinError
        A bad ``side``, ``gaps`` or mapping file.

    Examples
    --------
    Inverse kinematics' output of OpenSim's gait2392 model, eight samples of the right leg (its knee negative in
    flexion, the other joints held at zero):

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from exo_pin.motion.gaitlab import read_storage
    >>> lines = ["ik", "version=1", "inDegrees=yes", "endheader",
    ...          "time hip_flexion_r hip_adduction_r knee_angle_r ankle_angle_r"]
    >>> lines += [f"{0.02 * i:.2f} {10 + i} 2 {-20 - 2 * i} {5 - i}" for i in range(8)]
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = Path(folder) / "ik.mot"
    ...     _ = path.write_text("\\n".join(lines) + "\\n")
    ...     tr = read_storage(path)
    >>> tr.name, tr.q.shape, np.degrees(tr.q[-1]).round(3).tolist()
    ('ik', (8, 7), [2.0, 17.0, 0.0, 34.0, 0.0, -2.0, 0.0])
    >>> print(tr.source.describe())  # doctest: +NORMALIZE_WHITESPACE
    trajectory ik.mot: OpenSim gait2392/gait2354 (right leg, inDegrees=yes): hip_adduction_r -> hip_adduction,
    hip_flexion_r -> hip_flexion, knee_angle_r -> knee_flexion (x -1), ankle_angle_r -> ankle_dorsiflexion; knee
    negative in flexion from the data (knee_angle_r spans -34 .. -20 deg; the other sign would hyperextend the knee
    beyond 10 deg in 100 % of the samples); held at 0: hip_rotation, knee_rotation, ankle_inversion
    """
    _check_side_gaps(side, gaps)
    path = Path(path)
    return _trajectory(path, storage_table(path, option), side, mapping, gaps, limits, limits_margin_rad, progress,
                       what, False, lowpass_hz)


def read_c3d(path: str | Path, side: str = "right", mapping: str | Path | Mapping | None = None, gaps: str = "refuse",
             limits: tuple[ArrayLike, ArrayLike] | None = None, limits_margin_rad: float | None = LIMIT_MARGIN_RAD,
             progress: bool = True, what: str = "mapping", option: str = "path",
             lowpass_hz: float | None = None) -> RecordedTrajectory:
    """Read a C3D file's Plug-in Gait/CGM angle points as the leg's trajectory (:mod:`exo_pin.motion.gaitlab`).

    Times are ``(first + i) / POINT:RATE``, ``first`` the header's first frame as ``ezc3d`` reports it
    (0 for a file whose first frame is 1); messages number frames as the file does (from 1).

    Parameters
    ----------
    path : str or Path
        The file.
    side : {"right", "left"}, optional
        Which side's points (``R...`` or ``L...``, with or without a suffix) drive the exo's leg.
    mapping : str, Path or mapping, optional
        A user mapping (:func:`load_mapping`) whose columns are ``LABEL.X``, ``LABEL.Y``, ``LABEL.Z`` (the
        label with or without its subject prefix).
    gaps : {"refuse", "fill", "trim"}, optional
        What an invalid sample (residual < 0, NaN) of a used point gets.
    limits : (array, array), optional
        (lower, upper) joint limits, rad (default the leg's range of motion).
    limits_margin_rad : float or None, optional
        How far beyond ``limits`` an angle may go; None: not checked.
    progress : bool, optional
        A progress bar while a long recording is smoothed.
    what : str, optional
        How messages about the mapping name it (the command line: ``--mapping``).
    option : str, optional
        How messages about the file itself name it (the command line: ``--trajectory``).
    lowpass_hz : float, optional
        OpenSim's coordinate low-pass at this cut-off instead of the cross-validated spline (``exo-pin moments``).

    Returns
    -------
    RecordedTrajectory

    Raises
    ------
    TrajectoryFileError
        What :func:`exo_pin.motion.c3dfiles.c3d_table` refuses (not a regular file, too large, frame counts
        that disagree, a file ``ezc3d`` cannot read, ...), no angle points for the side, a gap (unless filled
        or trimmed; :func:`exo_pin.motion.gaps.handle_gaps`), too few frames or less than 0.1 s, angles far
        outside the range of motion, or samples no smooth curve follows.
    ExoPinError
        A bad ``side``, ``gaps`` or mapping file.

    Examples
    --------
    A C3D of 21 frames at 100 Hz with Plug-in Gait's three angle points of the right side (X: flexion or
    dorsiflexion, the other components zero), written by ``ezc3d``:

    >>> import tempfile
    >>> from pathlib import Path
    >>> import ezc3d
    >>> import numpy as np
    >>> from exo_pin.motion.gaitlab import read_c3d
    >>> t = np.arange(21) / 100.0
    >>> c3d = ezc3d.c3d()
    >>> c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    >>> c3d["parameters"]["POINT"]["LABELS"]["value"] = ("RHipAngles", "RKneeAngles", "RAnkleAngles")
    >>> points = np.zeros((4, 3, t.size))                       # X, Y, Z and 1 per point and frame
    >>> points[0] = [20 + 50 * t, 10 + 100 * t, 5 - 20 * t]       # deg
    >>> points[3] = 1.0
    >>> c3d["data"]["points"] = points
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     c3d.write(str(Path(folder) / "walk.c3d"))
    ...     tr = read_c3d(Path(folder) / "walk.c3d")
    >>> tr.q.shape, float(tr.t[-1]), np.degrees(tr.q[-1]).round(3).tolist()
    ((21, 7), 0.2, [0.0, 30.0, 0.0, 30.0, 0.0, 1.0, 0.0])
    >>> tr.source.reading, tr.source.held
    ('C3D Plug-in Gait angles', ('ankle_inversion',))
    """
    _check_side_gaps(side, gaps)
    path = Path(path)
    return _trajectory(path, c3d_table(path, option), side, mapping, gaps, limits, limits_margin_rad, progress, what,
                       True, lowpass_hz)

