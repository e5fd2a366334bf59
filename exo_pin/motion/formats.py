"""The files exo_pin reads, by suffix: one table per kind of file, each row a suffix, what it is and its reader.

A :class:`FormatTable` is one kind of file's formats (:class:`FileFormat` rows); its
:meth:`~FormatTable.lookup` gives the row for a path by the path's suffix, in any case, and refuses a
suffix the table does not have, naming the path and listing the table's suffixes. The readers, the
messages about suffixes and the command line's help all read the table, so a format is added in one
place.

* :data:`TRAJECTORY_FORMATS` — the trajectory files (:func:`trajectory_format`): exo_pin's CSV
  (:func:`exo_pin.motion.files.read_csv`) and the gait-lab files, OpenSim Storage
  (:func:`exo_pin.motion.gaitlab.read_storage`) and C3D (:func:`exo_pin.motion.gaitlab.read_c3d`).
  :func:`exo_pin.motion.spec.read_trajectory_file` reads a path of any other suffix as a CSV (``otherwise``).

Another kind of file (ground reactions, say) gets its own table the same way: its rows, its readers,
``FormatTable("ground-reaction", ...)``, and a lookup function of its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import PurePath
from typing import Any

from ..errors import ExoPinError
from .files import read_csv
from .labreaders import read_c3d, read_storage

__all__ = ["FileFormat", "FormatTable", "TRAJECTORY_FORMATS", "GAITLAB_SUFFIXES", "trajectory_format", "suffix_of"]


def suffix_of(path) -> str:
    """A path's suffix as the tables match it: the last dot's ending of its name, in lower case.

    Parameters
    ----------
    path : str or PathLike
        The file.

    Returns
    -------
    str
        ``".mot"`` for ``walk.MOT``; empty for a name without one.
    """
    return PurePath(path).suffix.lower()


@dataclass(frozen=True)
class FileFormat:
    """One row of a :class:`FormatTable`: a suffix, what a file of it is, and its reader.

    Parameters
    ----------
    suffix : str
        The file name's ending with its dot, in lower case (``.mot``); a path matches it in any case.
    what : str
        What such a file is, one line (for messages and help).
    reader : callable
        Reads a file of the format: ``reader(path, **options)``.
    gaitlab : bool, optional
        A gait-lab file (a lab's format, read with ``side``, ``mapping`` and ``gaps``), not one of exo_pin's own.
    """

    suffix: str
    what: str
    reader: Callable[..., Any]
    gaitlab: bool = False


@dataclass(frozen=True)
class FormatTable:
    """One kind of file's formats, one row per suffix.

    Parameters
    ----------
    kind : str
        The kind of file, as messages name it (``trajectory``: "not a trajectory file").
    formats : tuple of FileFormat
        The rows, in the order messages and help list them.

    Raises
    ------
    ExoPinError
        A suffix that is not a lower-case ``.name``, or one given twice.
    """

    kind: str
    formats: tuple[FileFormat, ...]

    def __post_init__(self) -> None:
        seen = set()
        for row in self.formats:
            if not row.suffix or suffix_of(f"x{row.suffix}") != row.suffix or row.suffix in seen:
                raise ExoPinError(f"formats: {self.kind} suffix {row.suffix!r} is not a lower-case .name, or is given "
                                  "twice", option="formats")
            seen.add(row.suffix)

    def suffixes(self, gaitlab: bool | None = None) -> tuple[str, ...]:
        """The table's suffixes, in its order; only the gait-lab ones (or only the others) for ``gaitlab``.

        Parameters
        ----------
        gaitlab : bool, optional
            True: the gait-lab formats' suffixes; False: the others'; None (default): all.

        Returns
        -------
        tuple of str
        """
        return tuple(row.suffix for row in self.formats if gaitlab is None or row.gaitlab == gaitlab)

    def find(self, path) -> FileFormat | None:
        """The row for ``path``'s suffix (:func:`suffix_of`), or None.

        Parameters
        ----------
        path : str or PathLike
            The file (it need not exist).

        Returns
        -------
        FileFormat or None
        """
        suffix = suffix_of(path)
        return next((row for row in self.formats if row.suffix == suffix), None)

    def lookup(self, path, otherwise: str | None = None) -> FileFormat:
        """The row for ``path``'s suffix, any case; a suffix the table lacks gets ``otherwise``'s row, or is refused.

        Parameters
        ----------
        path : str or PathLike
            The file (it need not exist).
        otherwise : str, optional
            The suffix (one of the table's) whose row a path of another suffix gets; None: such a path is refused.

        Returns
        -------
        FileFormat

        Raises
        ------
        ExoPinError
            ``path``'s suffix is not in the table and ``otherwise`` is None (the message names the path and lists
            the table's suffixes), or ``otherwise`` is not in the table.
        """
        row = self.find(path)
        if row is None and otherwise is not None:
            row = next((r for r in self.formats if r.suffix == otherwise), None)
            if row is None:
                raise ExoPinError(f"otherwise: {otherwise!r} is not a {self.kind} suffix ({', '.join(self.suffixes())})")
        if row is None:
            raise ExoPinError(f"{path}: not a {self.kind} file ({', '.join(self.suffixes())})", file=path)
        return row

    def metavar(self, stem: str = "FILE") -> str:
        """The table as a command line's metavar: ``FILE.csv|FILE.mot|...``.

        Parameters
        ----------
        stem : str, optional
            What stands for the file's name.

        Returns
        -------
        str
        """
        return "|".join(stem + suffix for suffix in self.suffixes())

    def describe(self) -> str:
        """The rows as one line for help: ``.csv: what it is; .mot: ...``.

        Returns
        -------
        str
        """
        return "; ".join(f"{row.suffix}: {row.what}" for row in self.formats)


TRAJECTORY_FORMATS = FormatTable("trajectory", (
    FileFormat(".csv", "exo_pin's trajectory CSV (time, the right leg's q1..q7; docs/conventions.md)", read_csv),
    FileFormat(".mot", "an OpenSim Storage motion (inverse kinematics' coordinates)", read_storage, gaitlab=True),
    FileFormat(".sto", "an OpenSim Storage file (a tool's or an analysis's results)", read_storage, gaitlab=True),
    FileFormat(".c3d", "a C3D file's Plug-in Gait/CGM angle points (read by ezc3d)", read_c3d, gaitlab=True),
))
"""The trajectory files, by suffix: a CSV (:func:`~exo_pin.motion.files.read_csv`) and the gait-lab files."""

GAITLAB_SUFFIXES = TRAJECTORY_FORMATS.suffixes(gaitlab=True)
"""The suffixes read as gait-lab files (any case): ``.mot``, ``.sto``, ``.c3d``."""


def trajectory_format(path, otherwise: str | None = None) -> FileFormat:
    """The trajectory table's row for ``path`` (:meth:`FormatTable.lookup` on :data:`TRAJECTORY_FORMATS`).

    Parameters
    ----------
    path : str or PathLike
        The file (it need not exist); its suffix, any case, chooses the row.
    otherwise : str, optional
        The suffix whose row a path of another suffix gets (``".csv"``: what
        :func:`exo_pin.motion.spec.read_trajectory_file` does); None: such a path is refused.

    Returns
    -------
    FileFormat
        Its ``reader`` reads the file; ``gaitlab`` says whether it takes ``side``, ``mapping`` and ``gaps``.

    Raises
    ------
    ExoPinError
        Another suffix, ``otherwise`` None: ``PATH: not a trajectory file (.csv, .mot, .sto, .c3d)``.

    Examples
    --------
    >>> from exo_pin.motion.formats import trajectory_format
    >>> row = trajectory_format("walk.MOT")
    >>> row.suffix, row.reader.__name__, row.gaitlab
    ('.mot', 'read_storage', True)
    >>> trajectory_format("notes.txt", otherwise=".csv").reader.__name__
    'read_csv'
    >>> trajectory_format("notes.txt")
    Traceback (most recent call last):
    ...
    exo_pin.errors.ExoPinError: notes.txt: not a trajectory file (.csv, .mot, .sto, .c3d)
    """
    return TRAJECTORY_FORMATS.lookup(path, otherwise)
