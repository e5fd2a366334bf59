"""The numbers of a text table (a trajectory CSV, an OpenSim Storage file's rows), read in bounded time and memory.

A trajectory file is read whole (:func:`exo_pin.util.reading.read_bytes`: a regular file of at most the cap of its kind,
:data:`TEXT_MAX_BYTES`), and its data lines are parsed by numpy's C reader (:func:`numpy.loadtxt`) straight from
those bytes, so the peak memory is the file's bytes plus the array of its numbers, about twice the file: a
Python list of cells, as a line-by-line parse builds, takes some 20 times the file (a 42 MiB ``.mot``: 580 MiB).
Where numpy refuses a line (a cell that is not a number, a ragged row) the lines are walked one at a time, to
name the first bad row and column as the file numbers them; an infinite value is refused by row and column too.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import TrajectoryFileError
from ..util.reading import MiB, read_bytes, shown

__all__ = ["TEXT_MAX_BYTES", "read_file", "decode", "split_lines", "numbers"]

TEXT_MAX_BYTES = 512 * MiB
"""The largest trajectory CSV or OpenSim Storage file read. A 10-minute recording at 1 kHz of the 22 columns
``write_csv`` writes (17 digits each) is about 300 MB; an OpenSim IK ``.mot`` of 40 coordinates at 200 Hz for 10
minutes about 60 MB. Parsing one at the cap peaks near 1 GB."""


_ANY = re.compile(rb"\S")


def read_file(path, option: str, where: str, max_bytes: int = TEXT_MAX_BYTES) -> bytes:
    """The bytes of a trajectory file, refused before reading unless it is a regular file of at most ``max_bytes``.

    Parameters
    ----------
    path : str or Path
        The file.
    option : str
        The option or parameter that named it (``--trajectory``), for the message.
    where : str
        The file as messages name it.
    max_bytes : int, optional
        The cap of the file's kind.

    Returns
    -------
    bytes
        The file, its line ends made ``\\n`` where it uses a lone ``\\r`` (old Mac text).

    Raises
    ------
    TrajectoryFileError
        No such file, a FIFO, a device, a folder or a file past the cap (:func:`exo_pin.util.reading.regular_file`).
    """
    import os

    if not os.path.lexists(path):
        raise TrajectoryFileError(f"{where}: cannot read: no such file", file=where, option=option)
    try:
        raw = read_bytes(path, option, max_bytes)
    except TrajectoryFileError:
        raise
    except ValueError as exc:  # ExoPinError: not a regular file, too large, unreadable
        raise TrajectoryFileError(str(exc), file=where, option=option) from None
    if b"\r" in raw and raw.count(b"\r") != raw.count(b"\r\n"):
        raw = raw.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return raw


def decode(raw: bytes) -> str:
    """Text of a file's header: UTF-8 (a byte-order mark dropped), else Latin-1 (numbers are ASCII in either).

    Parameters
    ----------
    raw : bytes

    Returns
    -------
    str
    """
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def split_lines(text: str) -> list[str]:
    """``text``'s lines as numpy's reader counts them: split at ``\\n``, a trailing ``\\r`` dropped.

    Parameters
    ----------
    text : str

    Returns
    -------
    list of str
    """
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [x[:-1] if x.endswith("\r") else x for x in lines]


def _lines(raw: bytes, start: int) -> Iterator[str]:
    """The lines of ``raw[start:]`` one at a time (Latin-1: every byte is a character), without a copy of the file."""
    stream = io.BytesIO(raw)
    stream.seek(start)
    for line in stream:
        yield line.rstrip(b"\r\n").decode("latin-1")


def _blank(line: str, csv_mode: bool) -> bool:
    """A line numpy's reader skips: empty (CSV), or white space only (white-space separated)."""
    return line == "" if csv_mode else not line.strip()


def _line_numbers(raw: bytes, start: int, first_line: int, n: int, csv_mode: bool) -> NDArray:
    """The file's line number of each of the ``n`` data rows read from ``raw[start:]`` (the first on ``first_line``)."""
    total = raw.count(b"\n", start) + (1 if len(raw) > start and not raw.endswith(b"\n") else 0)
    if total == n:
        return first_line + np.arange(n)
    numbers = [first_line + i for i, line in enumerate(_lines(raw, start)) if not _blank(line, csv_mode)]
    return np.asarray(numbers[:n] + list(range(first_line + total, first_line + total + n - len(numbers[:n]))))


def _first_bad(raw: bytes, start: int, first_line: int, labels: Sequence[str], csv_mode: bool,
               usecols: Sequence[int] | None, where: str) -> None:
    """Walk the lines and raise for the first that is ragged or holds a cell that is not a number."""
    lines = (line for line in _lines(raw, start))
    rows = csv.reader(lines) if csv_mode else (line.split() for line in lines)
    count = 0
    for offset, cells in enumerate(rows):
        line = first_line + offset
        if not cells:
            continue
        count += 1
        if usecols is None and len(cells) != len(labels):
            col = labels[len(cells)] if len(cells) < len(labels) else f"(extra value {shown(cells[len(labels)], 30)})"
            raise TrajectoryFileError(f"{where}: row {line}, column {col}: {len(cells)} values, the labels on row "
                                      f"{first_line - 1} name {len(labels)} columns", file=where, row=line, column=col)
        for k, index in enumerate(range(len(labels)) if usecols is None else usecols):
            cell = cells[index] if index < len(cells) else ""
            try:
                if "_" in cell:  # Python's float reads 1_0, numpy's reader does not
                    raise ValueError
                float(cell)
            except ValueError:
                raise TrajectoryFileError(f"{where}: row {line}, column {labels[k]}: not a number: {shown(cell, 40)}",
                                          file=where, row=line, column=labels[k]) from None
    raise TrajectoryFileError(f"{where}: rows {first_line}-{first_line + count}: not a table of numbers numpy can "
                              "read", file=where)


def numbers(raw: bytes, start: int, first_line: int, labels: Sequence[str], where: str, delimiter: str | None = None,
            usecols: Sequence[int] | None = None, allow_nan: bool = False) -> tuple[NDArray, NDArray]:
    """The numbers of the data lines of ``raw[start:]`` and each row's line number in the file.

    Parameters
    ----------
    raw : bytes
        The whole file.
    start : int
        The offset of the first data line.
    first_line : int
        Its line number (1-based).
    labels : sequence of str
        The names of the columns read (all of a line's, or those of ``usecols``), for the messages.
    where : str
        The file, for the messages.
    delimiter : str, optional
        ``","`` for a CSV (quoted cells allowed, other columns may hold anything); None: white space, every line
        exactly ``len(labels)`` cells.
    usecols : sequence of int, optional
        The columns read (a CSV's), by index.
    allow_nan : bool, optional
        ``nan`` cells are kept (a gait-lab file's gaps); otherwise refused as not finite.

    Returns
    -------
    values : ndarray, shape (n, len(labels))
    rows : ndarray of int, shape (n,)
        The file's line number of each row (blank lines are skipped).

    Raises
    ------
    TrajectoryFileError
        A ragged row, a cell that is not a number, or one that is not finite (``nan`` unless ``allow_nan``),
        named by row and column.
    """
    csv_mode = delimiter is not None
    stream = io.BytesIO(raw)  # shares the bytes: no copy
    stream.seek(start)
    data = np.empty((0, len(labels)))
    if _ANY.search(raw, start):  # numpy warns of a table without rows
        try:
            data = np.loadtxt(stream, delimiter=delimiter, usecols=usecols, comments=None, ndmin=2,
                              encoding="latin-1", quotechar='"' if csv_mode else None)
        except ValueError:
            data = None
    if data is None or (data.size and data.shape[1] != len(labels)):
        _first_bad(raw, start, first_line, labels, csv_mode, usecols, where)
    if data.size == 0:
        data = np.empty((0, len(labels)))
    rows = _line_numbers(raw, start, first_line, data.shape[0], csv_mode)
    bad = np.isinf(data) if allow_nan else ~np.isfinite(data)
    if bad.any():
        i, k = map(int, np.argwhere(bad)[0])
        value = float(data[i, k])
        raise TrajectoryFileError(f"{where}: row {rows[i]}, column {labels[k]}: {value} is not finite", file=where,
                                  row=int(rows[i]), column=labels[k])
    return data, rows
