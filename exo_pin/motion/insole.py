"""An instrumented insole's ground reaction, in the foot's sole frame (beyond the paper: the stance leg).

**The CSV.** One header line naming the columns, comma-separated, then one row a sample, SI units:

* required: ``t`` (s, strictly increasing), ``fx``, ``fy``, ``fz`` (N: the force the ground applies to the foot
  through the insole), ``cop_x``, ``cop_y`` (m: the centre of pressure), ``mz`` (N m: the free moment about the
  sole's normal, at the centre of pressure);
* optional (default 0): ``cop_z`` (m; 0 is on the sole), ``mx``, ``my`` (N m).

Columns are found by name (any case, spaces around a name aside), in any order; a column not in these lists, one
given twice or a required one missing is refused by name; so are a cell that is not a finite number (by row and
column), times that do not increase (by row), fewer than two rows and a file over
:data:`~exo_pin.motion.texttables.TEXT_MAX_BYTES`.

**The frame** is the leg model's ``heel``: origin at the back of the sole, the foot's axes, x toward the toes,
y to the foot's left, z up out of the sole when standing flat. :meth:`SoleReaction.wrench` gives the load as
:class:`exo_pin.leg.loads.Wrench` ``("heel", F, P, M, world=False)``: no pelvis or foot pose is needed to apply it.
A left insole is in its own foot's axes; mirroring it onto the exo's right leg (y negated) is the caller's.

**Which CSV.** A CSV is an insole's where its header names ``fz`` (:func:`is_insole_csv`); exo_pin's trajectory CSV
names ``t, q1..q7``. :data:`INSOLE_FORMATS` is the table of the one format. It is not a ground-reaction format
(:data:`exo_pin.motion.grf.GROUND_REACTION_FORMATS`): those are in the ground's frame.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError, TrajectoryFileError
from ..leg.loads import Wrench
from ..util.reading import shown
from .files import _check_times
from .formats import FileFormat, FormatTable
from .texttables import decode, numbers, read_file

__all__ = ["SoleReaction", "read_insole_csv", "is_insole_csv", "INSOLE_COLUMNS", "INSOLE_OPTIONAL", "INSOLE_FORMATS"]

INSOLE_COLUMNS = ("t", "fx", "fy", "fz", "cop_x", "cop_y", "mz")
"""The columns an insole CSV must have."""
INSOLE_OPTIONAL = ("cop_z", "mx", "my")
"""The columns it may have (0 where absent)."""
_SNIFF_BYTES = 1 << 16


@dataclass(frozen=True, eq=False)
class SoleReaction:
    """One foot's ground reaction over a trial, in a frame of the foot (the module docstring).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    force : ndarray, shape (n, 3)
        The force on the foot, N, the frame's axes.
    point : ndarray, shape (n, 3)
        The centre of pressure, m, from the frame's origin.
    moment : ndarray, shape (n, 3)
        The free moment about it, N m.
    frame : str, optional
        The leg model's frame they are in (``heel``).
    source : str, optional
        The file, for messages.
    """

    t: NDArray[np.float64]
    force: NDArray[np.float64]
    point: NDArray[np.float64]
    moment: NDArray[np.float64]
    frame: str = "heel"
    source: str = ""

    def at(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Force, point and moment at ``t``, linear between the samples.

        Parameters
        ----------
        t : float or array_like, shape (m,)
            Times, s, inside the recording.

        Returns
        -------
        force, point, moment : ndarray, shape (3,) or (m, 3)
            N, m, N m, in :attr:`frame`'s axes: ``Wrench(frame, force, point, moment, world=False)``.

        Raises
        ------
        ExoPinError
            A time outside the recording.
        """
        s = np.asarray(t, dtype=float)
        if s.size and (not np.all(np.isfinite(s)) or s.min() < self.t[0] - 1e-9 or s.max() > self.t[-1] + 1e-9):
            raise ExoPinError(f"t: {self.source or 'the insole'} covers {self.t[0]:g}-{self.t[-1]:g} s; asked at "
                              f"{s.min():g}-{s.max():g} s", option="t")
        flat = np.atleast_1d(s)
        out = tuple(np.column_stack([np.interp(flat, self.t, x[:, j]) for j in range(3)])
                    for x in (self.force, self.point, self.moment))
        return out if s.ndim else tuple(x[0] for x in out)

    def wrench(self, t: float) -> Wrench:
        """The load at ``t`` as the leg's :class:`~exo_pin.leg.loads.Wrench` on :attr:`frame`, in its own axes.

        Parameters
        ----------
        t : float
            The time, s, inside the recording.

        Returns
        -------
        Wrench
            ``Wrench(frame, force, point, moment, world=False)``.

        Raises
        ------
        ExoPinError
            A time outside the recording.
        """
        force, point, moment = self.at(float(t))
        return Wrench(self.frame, force, point, moment, world=False)


def _header(raw: bytes) -> tuple[list[str], int]:
    end = raw.find(b"\n")
    end = len(raw) if end < 0 else end
    line = decode(raw[:end]).rstrip("\r")
    return [h.strip().lower() for h in next(csv.reader([line]), [])] if line.strip() else [], end


def is_insole_csv(path: str | Path) -> bool:
    """Whether a file is an insole CSV: a ``.csv`` whose header names ``t`` and ``fz``; read no further than its first
    64 KiB.

    Parameters
    ----------
    path : str or Path
        The file (a regular file; anything else is not an insole CSV).

    Returns
    -------
    bool
    """
    p = Path(path)
    if p.suffix.lower() != ".csv":  # a C3D, an .xml or a .mot is never one, whatever its first bytes
        return False
    try:
        if not p.is_file():
            return False
        with open(p, "rb") as f:
            head, _ = _header(f.read(_SNIFF_BYTES))
    except (OSError, ValueError):  # unreadable, or not text
        return False
    return "fz" in head and "t" in head


def read_insole_csv(path: str | Path, option: str = "--insole") -> SoleReaction:
    """An insole's ground reaction from its CSV (the module docstring), in the ``heel`` frame.

    Parameters
    ----------
    path : str or Path
        The file.
    option : str, optional
        Who named it, for the messages.

    Returns
    -------
    SoleReaction

    Raises
    ------
    TrajectoryFileError
        No such or not a regular file, or one over the cap; an empty header, a column missing, unknown or twice
        (named); a cell that is not a finite number (row and column); times that do not increase; under two rows.
    """
    where = str(path)
    raw = read_file(path, option, where)
    head, end = _header(raw)
    if not head:
        raise TrajectoryFileError(f"{where}: empty file, expected a header {', '.join(INSOLE_COLUMNS)}", option=option,
                                  file=where, row=1)
    known = INSOLE_COLUMNS + INSOLE_OPTIONAL
    for problem, names in (("unknown", [h for h in head if h not in known]),
                           ("given twice", sorted({h for h in head if head.count(h) > 1})),
                           ("missing", [c for c in INSOLE_COLUMNS if c not in head])):
        if names:
            hint = f" (an insole CSV has {', '.join(INSOLE_COLUMNS)}; optional {', '.join(INSOLE_OPTIONAL)})"
            raise TrajectoryFileError(f"{where}: row 1 (header): column {shown(names[0], 30)} {problem}{hint}",
                                      option=option, file=where, row=1, column=names[0])
    use = [c for c in known if c in head]
    try:
        data, rows = numbers(raw, end + 1, 2, use, where, delimiter=",", usecols=[head.index(c) for c in use])
        if data.shape[0] < 2:
            raise TrajectoryFileError(f"{where}: {data.shape[0]} rows; an insole recording needs at least 2", file=where)
        _check_times(data[:, 0], where, rows=rows)
    except TrajectoryFileError as exc:
        exc.option = exc.option or option  # the table's readers name the file, not who named it
        raise
    col = {c: data[:, use.index(c)] if c in use else np.zeros(data.shape[0]) for c in known}
    stack = [np.column_stack([col[c] for c in names])
             for names in (("fx", "fy", "fz"), ("cop_x", "cop_y", "cop_z"), ("mx", "my", "mz"))]
    return SoleReaction(col["t"], *stack, frame="heel", source=where)


INSOLE_FORMATS = FormatTable("insole", (
    FileFormat(".csv", "an instrumented insole's CSV (t, fx, fy, fz, cop_x, cop_y, mz; the heel frame)", read_insole_csv),
))
"""The insole files read, by suffix (one: a CSV with an insole's header, :func:`is_insole_csv`)."""
