"""C3D files as tables of points (by ``ezc3d``), their frame counts checked before ``ezc3d`` reads them.

:func:`c3d_table` turns each point into three columns, ``LABEL.X``, ``.Y``, ``.Z``, the label without a
subject prefix (``Name:RHipAngles`` is ``RHipAngles``; one label for two subjects is refused). An
invalid sample (residual < 0, which ``ezc3d`` reads as NaN, or any NaN component) is NaN in all three.
Angles are in degrees unless ``POINT:ANGLE_UNITS`` says ``rad``. Times are ``(first + i) / POINT:RATE``,
``first`` the header's first frame as ``ezc3d`` reports it (0 for a file whose first frame is 1); rows
are the file's frame numbers (from 1).

**Before ``ezc3d`` opens the file** (it reads every point and analog sample into memory, about
:data:`EZC3D_BYTES_PER_BYTE` bytes for each byte of the file, and would block on a FIFO), it must be a
regular file of at most :data:`C3D_MAX_BYTES` whose reading fits the memory
(:func:`exo_pin.util.budget.check_memory`), and the frame counts it states must agree with the data it holds
(C3D format, c3d.org, "The C3D File Format User Guide": the header's first and last frame words, the
``POINT:FRAMES`` parameter, the data section from the header's data block on, each frame ``4 * points +
analog samples`` words of 2 bytes, or 4 where the header's scale factor is negative). ``ezc3d`` reads
``POINT:FRAMES`` frames, as many as the file's bytes hold, and takes the zeros that pad the last
512-byte block as frames: a hip at 40 deg would drop to 0 in one frame. So a file is refused when
``POINT:FRAMES`` and its header disagree, or when it holds fewer frames than they say (truncated).
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import TrajectoryFileError
from ..util.reading import MiB, regular_file, shown
from .labfiles import LabTable

__all__ = ["c3d_table", "c3d_layout", "C3D_MAX_BYTES", "EZC3D_BYTES_PER_BYTE"]

C3D_MAX_BYTES = 512 * MiB
"""The largest C3D file read: a 10-minute trial at 100 Hz with 200 points is 77 MB, with 64 analog channels
at 1 kHz another 150 MB."""
EZC3D_BYTES_PER_BYTE = 16
"""What reading a C3D costs in memory per byte of the file, ``ezc3d``'s objects and the arrays taken from
them: measured 13 (260 MiB for a 20 MB file of 100 points by 13,000 frames), rounded up."""


def _c3d_units(point: dict, where: str) -> tuple[bool, str]:
    """(in degrees, how it was found) from ``POINT:ANGLE_UNITS`` (absent: degrees)."""
    values = point.get("ANGLE_UNITS", {}).get("value", [])
    unit = str(values[0]).strip().lower() if len(values) else ""
    if unit in ("", "deg", "degree", "degrees"):
        return True, ("degrees (no POINT:ANGLE_UNITS)" if not unit else f"POINT:ANGLE_UNITS {unit}")
    if unit in ("rad", "radian", "radians"):
        return False, f"POINT:ANGLE_UNITS {unit}"
    raise TrajectoryFileError(f"{where}: POINT:ANGLE_UNITS is {shown(unit)}; expected deg or rad", file=where,
                              column="POINT:ANGLE_UNITS")


def _parameter(section: bytes, order: str, dec: bool, group: str, name: str) -> float | None:
    """The first value of the parameter ``group:name`` in a parameter section (None: absent or unreadable)."""
    groups, found, pos = {}, {}, 4
    while pos + 2 < len(section):
        nchar, gid = struct.unpack_from("bb", section, pos)
        if nchar == 0:
            break
        label = section[pos + 2:pos + 2 + abs(nchar)].decode("latin-1").upper()
        at = pos + 2 + abs(nchar)
        if at + 2 > len(section):
            break
        (step,) = struct.unpack_from(order + "h", section, at)
        if gid < 0:
            groups[-gid] = label
        else:
            found[(gid, label)] = at + 2
        if step <= 0:
            break
        pos = at + step
    gid = next((k for k, v in groups.items() if v == group), None)
    at = found.get((gid, name))
    if at is None or at + 2 > len(section):
        return None
    kind, ndims = struct.unpack_from("bB", section, at)
    at += 2 + ndims
    size = {1: 1, 2: 2, 4: 4}.get(abs(kind))
    if size is None or kind < 0 or at + size > len(section):
        return None
    raw = section[at:at + size]
    if kind == 4:
        if dec:  # DEC F-float: IEEE single with its 16-bit words swapped, times 4
            raw = raw[2:4] + raw[0:2]
            return struct.unpack("<f", raw)[0] / 4.0
        return struct.unpack(order + "f", raw)[0]
    value = struct.unpack(order + ("b" if kind == 1 else "h"), raw)[0]
    return value + (65536 if kind == 2 and value < 0 else 0)  # counts past 32767 are written as negative words


def c3d_layout(path: str | Path) -> dict | None:
    """What a C3D file says of its frames, from its header and parameter section (read without ``ezc3d``).

    Parameters
    ----------
    path : str or Path
        The file (a regular file).

    Returns
    -------
    dict or None
        ``header_frames`` (the first and last frame words' count; None past 65535 frames, where the header holds
        none), ``first``, ``last``, ``point_frames`` (``POINT:FRAMES``, None if absent) and ``held`` (the frames
        the data section's bytes hold, the last block's padding included); None where the file is not one
        (no C3D key byte).
    """
    with open(path, "rb") as f:
        head = f.read(512)
        if len(head) < 24 or head[1] != 0x50 or head[0] < 1:
            return None
        f.seek((head[0] - 1) * 512)
        start = f.read(4)
        if len(start) < 4:
            return None
        section = start + f.read(max(start[2], 1) * 512 - 4)
        size = f.seek(0, 2)
    processor = start[3] - 83  # 1 Intel, 2 DEC, 3 MIPS (big-endian)
    order = ">" if processor == 3 else "<"
    points, analog, first, last = struct.unpack_from(order + "HHHH", head, 2)
    sign_byte = {1: 15, 2: 13, 3: 12}.get(processor, 15)
    word = 4 if head[sign_byte] & 0x80 else 2  # a negative scale factor: floating-point data
    (data_block,) = struct.unpack_from(order + "H", head, 16)
    frame_bytes = (4 * points + analog) * word
    held = max(size - (data_block - 1) * 512, 0) // frame_bytes if frame_bytes and data_block >= 1 else None
    frames = _parameter(section, order, processor == 2, "POINT", "FRAMES")
    point_frames = int(frames) if frames is not None and math.isfinite(frames) and frames >= 0 else None
    return {"header_frames": last - first + 1 if 1 <= first <= last < 65535 else None, "first": first, "last": last,
            "point_frames": point_frames, "held": held}


def _check_frames(layout: dict | None, where: str) -> int | None:
    """Refuse frame counts that disagree or that the file does not hold; the count stated, for the data ``ezc3d``
    reads to match (None: the header holds none)."""
    if layout is None:
        return None
    header, frames, held = layout["header_frames"], layout["point_frames"], layout["held"]
    if header is not None and frames is not None and header != frames:
        raise TrajectoryFileError(f"{where}: POINT:FRAMES says {frames} frames, its header {header} (frames "
                                  f"{layout['first']}-{layout['last']}); the file holds data for {held}: which count "
                                  "is right cannot be told", file=where, column="POINT:FRAMES")
    said = frames if frames is not None else header
    if said is not None and held is not None and held < said:
        who = ("POINT:FRAMES says" if header is None else "its header says" if frames is None
               else "its header and POINT:FRAMES say")
        raise TrajectoryFileError(f"{where}: truncated: {who} {said} frames, the file holds {held}", file=where,
                                  column="POINT:FRAMES" if frames is not None else None)
    return said if header is not None else None  # past 65535 frames, ezc3d counts them from TRIAL:ACTUAL_*_FIELD


def c3d_table(path: str | Path, option: str = "path") -> LabTable:
    """Read a C3D file's points (the module docstring) into a :class:`~exo_pin.motion.labfiles.LabTable` of
    ``LABEL.X|Y|Z`` columns.

    Parameters
    ----------
    path : str or Path
        The file.
    option : str, optional
        Who named it (``--trajectory``), for the messages.

    Returns
    -------
    LabTable
        Its ``read`` takes a column's samples out of the points on demand.

    Raises
    ------
    TrajectoryFileError
        A missing file, one that is not a regular file or is larger than :data:`C3D_MAX_BYTES`, one ``ezc3d``
        cannot read, frame counts that disagree or that the file does not hold, a ``POINT:RATE`` that is not
        positive, a ``POINT:ANGLE_UNITS`` neither degrees nor radians, or one label for two subjects.
    ResourceError
        Reading it would take more memory than the machine has to spare.
    """
    import os

    from ..util.budget import check_memory

    path = Path(path)
    where = str(path)
    if not os.path.lexists(path):
        raise TrajectoryFileError(f"{where}: cannot read: no such file", file=where, option=option)
    try:
        regular_file(path, option, C3D_MAX_BYTES)
    except ValueError as exc:
        raise TrajectoryFileError(str(exc), file=where, option=option) from None
    size = path.stat().st_size
    check_memory(size * EZC3D_BYTES_PER_BYTE, f"{option} {where} ({size / MiB:.0f} MiB of C3D, read whole by ezc3d)")
    said = _check_frames(c3d_layout(path), where)
    try:
        import ezc3d

        c3d = ezc3d.c3d(str(path))
    except (RuntimeError, ValueError, OSError, IndexError, MemoryError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise TrajectoryFileError(f"{where}: not a C3D file ezc3d can read ({shown(first, 80)})", file=where) from None
    point = c3d["parameters"].get("POINT", {})
    labels = [str(x).strip() for x in point.get("LABELS", {}).get("value", [])]
    rate = point.get("RATE", {}).get("value", [])
    rate = float(rate[0]) if len(rate) else float(c3d["header"]["points"]["frame_rate"])
    if not (math.isfinite(rate) and rate > 0):
        raise TrajectoryFileError(f"{where}: POINT:RATE is {rate!r}, not a positive rate", file=where, column="POINT:RATE")
    in_degrees, units = _c3d_units(point, where)
    points = np.asarray(c3d["data"]["points"], dtype=float)
    residuals = c3d["data"].get("meta_points", {}).get("residuals")
    residuals = np.asarray(residuals) if residuals is not None and np.ndim(residuals) == 3 else None
    n = points.shape[2] if points.ndim == 3 else 0
    if said is not None and n != said:
        raise TrajectoryFileError(f"{where}: truncated: it says {said} frames, ezc3d read {n}", file=where)
    first = int(c3d["header"]["points"]["first_frame"])  # 0-based in ezc3d: the file's frame 1 is t = 0
    index: dict[str, int] = {}
    for k, label in enumerate(labels):
        base = label.rpartition(":")[2]
        if base in index and labels[index[base]] != label:
            raise TrajectoryFileError(f"{where}: points {shown(labels[index[base]])} and {shown(label)} are both "
                                      f"{base[:60]} (two subjects?): keep one subject's points", file=where,
                                      column=base)
        index.setdefault(base, k)

    def read(column: str) -> NDArray:
        label, _, axis = column.rpartition(".")
        k = index[label]
        y = points["XYZ".index(axis), k, :].copy()
        invalid = ~np.all(np.isfinite(points[:3, k, :]), axis=0)
        if residuals is not None:
            invalid |= residuals[0, k, :] < 0
        y[invalid] = np.nan
        return y

    columns = [f"{b}.{a}" for b in index for a in "XYZ"]
    return LabTable(where, (first + np.arange(n)) / rate, first + 1 + np.arange(n), "frame", columns, read,
                    in_degrees, units)
