"""Gait-lab file formats as tables of columns: OpenSim Storage (``.mot``, ``.sto``), and the Storage writer (C3D
points: :mod:`exo_pin.motion.c3dfiles`). Which column is which joint is :mod:`exo_pin.motion.mappings`'; the
trajectory, :mod:`exo_pin.motion.gaitlab`'s.

**OpenSim Storage** (:func:`storage_table`), as OpenSim's tools write it (inverse kinematics' ``.mot``,
analyses' ``.sto``): header lines ending in ``endheader`` (the name first, then ``key=value`` lines
such as ``version=1``, ``nRows``, ``nColumns``, ``inDegrees=yes|no`` in any order; SIMM's ``datarows
N``/``datacolumns N``, comments and free text too), a line of column labels, then one line per
sample; tab- or space-separated, any line end (CRLF or a lone CR included), any number of columns, the time
column ``time``. The rows are those the file holds, whatever ``nRows``/``datarows`` says, as OpenSim's
``Storage`` and ``TimeSeriesTable`` read them (measured with opensim 4.6: OpenSim's Hamner running example's
ground reaction says ``datarows 901`` over 601 rows, and OpenSim reads 601); the difference is noted.
``nColumns`` may be off by one (OpenSim sometimes writes that): the labels are used and the difference is
noted; a larger mismatch (OpenSim then warns of inconsistent headers and misreads the rows), a ragged row or
a cell that is not a number (``nan`` is a gap, not an error here) is refused naming the file, the
row (the file's line number) and the column. A label named twice is refused only where it is used
(OpenSim's own IK output names ``ground_force_vx`` twice).

*Units.* Where a Storage file has no ``inDegrees`` line, its angles are taken as OpenSim's own reader
takes them (opensim-core, ``OpenSim/Common/Storage.cpp``: ``Storage::setNull`` starts at radians,
and the file constructor switches to degrees only for a ``.mot`` without a ``version`` line, SIMM's
motion files, or a version-0 header saying ``Angles are in degrees.``; the OpenSim documentation,
"Storage (.sto) Files": "OpenSim would assume that old sto files are in radians"). OpenSim's
inverse kinematics writes ``inDegrees=yes`` itself. What was assumed is kept in the table's
``units`` and ``radians_assumed``.

**C3D**: :mod:`exo_pin.motion.c3dfiles` (``c3d_table``, by ``ezc3d``) makes the same table of a C3D
file's points.

*Size.* A Storage file must be a regular file of at most :data:`~exo_pin.motion.texttables.TEXT_MAX_BYTES`
(a FIFO, a device or a folder is refused before it is opened); its rows are parsed by numpy's reader from the
file's bytes (:mod:`exo_pin.motion.texttables`), in about twice the file's size of memory.

:func:`write_mot` writes a version-1 Storage file with ``time`` and the exo's joint names
(degrees by default) that OpenSim opens and :func:`storage_table` reads back.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError, TrajectoryFileError
from ..util.reading import shown
from ..util.resources import JOINT_NAMES
from ..util.writing import replacing
from .texttables import decode, numbers, read_file, split_lines

__all__ = ["LabTable", "storage_table", "write_mot", "STORAGE_MAX_BYTES"]

STORAGE_MAX_BYTES = 512 << 20
"""The largest Storage file read (:data:`exo_pin.motion.texttables.TEXT_MAX_BYTES`): an IK ``.mot`` of 40
coordinates at 200 Hz for 10 minutes is about 60 MB, an analysis ``.sto`` of 100 columns at 1 kHz for 5 minutes
about 400 MB."""
_ENDHEADER = re.compile(rb"(?im)^[ \t\f\v]*endheader[ \t\f\v\r]*$")


@dataclass
class LabTable:
    """A gait-lab file's samples as named columns, before any mapping.

    Parameters
    ----------
    where : str
        The file, for messages.
    t : ndarray, shape (n,)
        Sample times, s, finite.
    rows : ndarray, shape (n,)
        Each sample's row (a Storage file's line number) or frame (C3D), for messages.
    row_word : str
        ``row`` or ``frame``.
    columns : list of str
        Every column but time, in the file's order (C3D: ``LABEL.X`` ...).
    read : callable
        ``read(column)``: its samples, shape (n,), NaN where missing, in the file's units.
    in_degrees : bool
        The angles are in degrees.
    units : str
        How the units were found (``inDegrees=yes``, ``no inDegrees: radians assumed, ...``).
    radians_assumed : bool, optional
        Radians were assumed for want of an ``inDegrees`` line.
    notes : str, optional
        What was read differently from the header (an ``nRows`` or ``nColumns`` off).
    twice : dict, optional
        Labels the file names more than once, each with the row of the labels.
    """

    where: str
    t: NDArray
    rows: NDArray
    row_word: str
    columns: list[str]
    read: Callable[[str], NDArray]
    in_degrees: bool
    units: str
    radians_assumed: bool = False
    notes: str = ""
    twice: dict[str, int] = field(default_factory=dict)


# ---------------------------------------------------------------- OpenSim Storage
def _count(key: str, value: str, where: str, line: int) -> int:
    try:
        return int(value.split()[0])
    except (ValueError, IndexError):
        raise TrajectoryFileError(f"{where}: row {line}, column {key}: expected a whole number, got {shown(value)}",
                                  file=where, row=line, column=key) from None


def _header(lines: list[str], where: str) -> tuple[int, bool | None, dict[str, tuple[int, int]]]:
    """(version, inDegrees or None, {nRows|nColumns: (count, line)}) from the header lines; other lines
    (the name, SIMM's range, comments, free text, other keys) are kept by OpenSim and unused here."""
    version, in_degrees, counts = 0, None, {}
    for i, raw in enumerate(lines):
        line = raw.strip()
        key, sep, value = line.partition("=")
        if not sep:
            key, _, value = line.partition(" ")
        key, value, low = key.strip(), value.strip(), key.strip().lower()
        if low in ("nrows", "datarows", "nr"):
            counts.setdefault("nRows", (_count(key, value, where, i + 1), i + 1))
        elif low in ("ncolumns", "datacolumns", "nc"):
            counts.setdefault("nColumns", (_count(key, value, where, i + 1), i + 1))
        elif low == "version":
            version = _count(key, value, where, i + 1)
        elif low == "indegrees":
            if value.lower() not in ("yes", "y", "no", "n"):
                raise TrajectoryFileError(f"{where}: row {i + 1}, column inDegrees: expected yes or no, got {shown(value)}",
                                          file=where, row=i + 1, column="inDegrees")
            in_degrees = value.lower().startswith("y")
        elif in_degrees is None and version == 0 and line in ("Angles are in degrees.", "Angles are in radians."):
            in_degrees = line.endswith("degrees.")
    return version, in_degrees, counts


def _labels(raw: bytes, pos: int, line: int, where: str) -> tuple[list[str], int, int]:
    """(labels, their line, the offset after them): the first line that is not blank from ``pos`` (on ``line``)."""
    while pos < len(raw):
        end = raw.find(b"\n", pos)
        end = len(raw) if end < 0 else end
        text = decode(raw[pos:end])
        if text.strip():
            labels = text.split()
            low = [x.lower() for x in labels]
            if low.count("time") != 1:
                why = "no 'time' column" if "time" not in low else "'time' appears more than once"
                raise TrajectoryFileError(f"{where}: row {line} (labels): {why}", file=where, row=line, column="time")
            return labels, line, end + 1
        pos, line = end + 1, line + 1
    raise TrajectoryFileError(f"{where}: no column labels after 'endheader'", file=where, row=line)


def _check_counts(counts: dict[str, tuple[int, int]], real: dict[str, int], where: str) -> str:
    """Refuse an ``nColumns`` off by more than one (the module docstring); what differed, or ''."""
    notes = []
    for key, n in real.items():
        if key not in counts:
            continue
        said, line = counts[key]
        if key == "nColumns" and abs(said - n) > 1:
            what = "columns on the label line" if key == "nColumns" else "data rows"
            raise TrajectoryFileError(f"{where}: row {line}, column {key}: says {said}, the file has {n} {what}",
                                      file=where, row=line, column=key)
        if said != n:
            notes.append(f"{key}={said} in the header, {n} read")
    return "; ".join(notes)


def storage_table(path: str | Path, option: str = "path") -> LabTable:
    """Parse an OpenSim Storage file (the module docstring) into a :class:`LabTable`.

    Parameters
    ----------
    path : str or Path
        The file.
    option : str, optional
        Who named it (``--trajectory``), for the messages.

    Returns
    -------
    LabTable

    Raises
    ------
    TrajectoryFileError
        A missing file or one that is not a regular file or is larger than :data:`STORAGE_MAX_BYTES`, no
        ``endheader``, no (or two) ``time`` columns, a ragged row, an ``nColumns`` off by more than one, a bad
        ``inDegrees``, a cell that is not a number, or a time that is not finite; ``file``, ``row`` and
        ``column`` say where.
    """
    path = Path(path)
    where = str(path)
    raw = read_file(path, option, where, STORAGE_MAX_BYTES)
    found = _ENDHEADER.search(raw)
    if found is None:
        raise TrajectoryFileError(f"{where}: no 'endheader' line: not an OpenSim Storage (.mot/.sto) file", file=where)
    head = split_lines(decode(raw[:found.start()]))
    version, in_degrees, counts = _header(head, where)
    labels, label_row, start = _labels(raw, found.end() + 1, len(head) + 2, where)
    data, rows = numbers(raw, start, label_row + 1, labels, where, allow_nan=True)
    del raw
    notes = _check_counts(counts, {"nColumns": len(labels), "nRows": data.shape[0]}, where)
    ti = [x.lower() for x in labels].index("time")
    bad = np.flatnonzero(~np.isfinite(data[:, ti]))
    if bad.size:
        raise TrajectoryFileError(f"{where}: row {rows[bad[0]]}, column {labels[ti]}: {data[bad[0], ti]} is not a "
                                  "time", file=where, row=int(rows[bad[0]]), column=labels[ti])
    if in_degrees is None:
        in_degrees = version < 1 and path.suffix.lower() == ".mot"
        units = ("no inDegrees: degrees assumed, as OpenSim reads a version-0 (SIMM) .mot" if in_degrees else
                 f"no inDegrees: radians assumed, as OpenSim reads a version-{version} file")
        assumed = not in_degrees
    else:
        units, assumed = f"inDegrees={'yes' if in_degrees else 'no'}", False
    columns = [c for k, c in enumerate(labels) if k != ti]
    index = {c: k for k, c in enumerate(labels)}
    twice = {c: label_row for c, k in Counter(columns).items() if k > 1}
    return LabTable(where, data[:, ti], rows, "row", columns, lambda c: data[:, index[c]], in_degrees,
                    units, assumed, notes, twice)


# ---------------------------------------------------------------- out
def write_mot(t: ArrayLike, q: ArrayLike, path: str | Path, names: Sequence[str] = JOINT_NAMES,
              in_degrees: bool = True) -> Path:
    """Write a version-1 OpenSim Storage file: ``time`` and one column per joint.

    The header is OpenSim's (the file's stem as its name, ``version=1``, ``nRows``, ``nColumns``
    counting ``time``, ``inDegrees``), tab-separated, so OpenSim and
    :func:`exo_pin.motion.gaitlab.read_storage` (its ``exo_pin`` mapping, for the default names) read it back.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times, s.
    q : array_like, shape (n, len(names))
        Joint angles, rad.
    path : str or Path
        The file (its folder is created).
    names : sequence of str, optional
        Column labels (default the exo's joint names).
    in_degrees : bool, optional
        Write degrees (``inDegrees=yes``, OpenSim's usual) or radians.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ExoPinError
        Mismatched shapes, a label that is empty or holds white space, or values that are not finite.
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    names = [str(x) for x in names]
    if t.ndim != 1 or q.ndim != 2 or q.shape != (t.size, len(names)):
        raise ExoPinError(f"write_mot: expected t (n,) and q (n, {len(names)}), got {t.shape} and {q.shape}")
    if any(not x or any(c.isspace() for c in x) for x in names):
        raise ExoPinError(f"write_mot: column labels may not be empty or hold white space: {shown(names)}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise ExoPinError("write_mot: t and q must be finite")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    values = np.degrees(q) if in_degrees else q
    header = "\n".join([path.stem, "version=1", f"nRows={t.size}", f"nColumns={len(names) + 1}",
                        f"inDegrees={'yes' if in_degrees else 'no'}", "endheader", "\t".join(["time", *names])])
    with replacing(path) as tmp:
        np.savetxt(tmp, np.column_stack([t, values]), delimiter="\t", header=header, comments="", fmt="%.17g")
    return path
