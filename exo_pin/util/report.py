"""Markdown tables for every report of the package: one builder, one number format.

The comparison (Tables 6-7 beside the paper's), the ANOVA (Tables 4-5 and the two-way table),
the stability section (eq 48, Table 3) and the benchmark all print their tables through
:func:`markdown_table`, so a number reads the same wherever it appears.

Number format (:func:`fmt`), ``digits`` significant digits (default 4):

* ``int`` (and NumPy integers): in full, ``1996``, ``43560880``;
* ``float``: Python's ``"g"`` format at ``digits`` significant digits, i.e. fixed notation for
  ``1e-4 <= |x| < 10**digits`` and scientific notation outside, trailing zeros dropped:
  ``0.01642``, ``0.0558``, ``1234`` (1234.5), ``1.235e+04`` (12345.6), ``4e-06``; a non-zero
  value never prints as ``0.0000``, and an integral float below ``10**digits`` prints without
  a decimal point (``3000``). ``-0.0`` prints as ``0``, NaN as ``n/a``, infinities as
  ``inf``/``-inf``;
* ``bool``: ``True``/``False``; ``None``: an empty cell; a string: as is.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np

from ..errors import ExoPinError

__all__ = ["fmt", "markdown_table", "exact_number", "exact_numbers"]


def fmt(x: object, digits: int = 4) -> str:
    """``x`` as a table cell, numbers at ``digits`` significant digits (rule in the module docstring).

    Parameters
    ----------
    x : object
        A number, bool, string or ``None``; anything else as ``str(x)``.
    digits : int, optional
        Significant digits of a float.

    Returns
    -------
    str

    Raises
    ------
    ExoPinError
        (a ``ValueError``) ``digits`` below 1.
    """
    if digits < 1:
        raise ExoPinError(f"digits: must be at least 1, got {digits!r}")
    if x is None:
        return ""
    if isinstance(x, str):
        return x
    if isinstance(x, bool) or type(x).__name__ == "bool_":  # before int: bool is an int subclass
        return str(bool(x))
    if isinstance(x, numbers.Integral):
        return str(int(x))
    if isinstance(x, numbers.Real):
        v = float(x)
        if math.isnan(v):
            return "n/a"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if v == 0.0:
            return "0"
        return format(v, f".{digits}g")
    return str(x)


def _line(cells: Sequence[object], digits: int) -> str:
    """``| a | b |``; an empty cell is one space wide (``| a | |``)."""
    text = (fmt(x, digits).replace("|", "\\|").replace("\n", " ") for x in cells)
    return "|" + "|".join(f" {c} " if c else " " for c in text) + "|"


def markdown_table(header: Sequence[object], rows: Sequence[Sequence[object]], digits: int = 4) -> str:
    """A GitHub-flavoured Markdown table: a header row, a ``|---|`` rule, one line per row.

    Cells go through :func:`fmt` (numbers at ``digits`` significant digits; strings as is, a
    ``|`` in them escaped so it does not split the cell, a newline made a space; ``None`` an
    empty cell).

    Parameters
    ----------
    header : sequence
        The column titles, at least one.
    rows : sequence of sequence
        The rows, each with as many cells as ``header``.
    digits : int, optional
        Significant digits of a float (:func:`fmt`).

    Returns
    -------
    str
        The table, without a trailing newline.

    Raises
    ------
    ExoPinError
        (a ``ValueError``) An empty header, a row with another number of cells than the header,
        or ``digits`` below 1.
    """
    header = list(header)
    if not header:
        raise ExoPinError("header: needs at least one column")
    lines = [_line(header, digits), "|" + "---|" * len(header)]
    for i, row in enumerate(rows):
        row = list(row)
        if len(row) != len(header):
            raise ExoPinError(f"rows[{i}]: has {len(row)} cells, the header {len(header)}")
        lines.append(_line(row, digits))
    return "\n".join(lines)


def exact_number(x: float) -> str:
    """The shortest text that reads back to the same double (``repr``), ``0`` for zero and without a trailing ``.0``:
    the numbers of an exported model (MJCF, ``.osim``), exact by construction.

    Parameters
    ----------
    x : float

    Returns
    -------
    str

    Examples
    --------
    >>> exact_number(2.0), exact_number(-0.0), exact_number(0.1)
    ('2', '0', '0.1')
    """
    x = float(x)
    if x == 0.0:
        return "0"
    s = repr(x)
    return s[:-2] if s.endswith(".0") else s


def exact_numbers(values) -> str:
    """:func:`exact_number` of each value (flattened), space-separated.

    Parameters
    ----------
    values : array_like

    Returns
    -------
    str
    """
    return " ".join(exact_number(v) for v in np.asarray(values, dtype=float).ravel())
