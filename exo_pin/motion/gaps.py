"""A gait-lab file's missing samples: refused, filled or trimmed away (``gaps=``, ``exo-pin track --gaps``).

A sample is missing from a used column where it is NaN (a C3D point flagged invalid, residual < 0, or a
``nan`` cell in a Storage file). :func:`handle_gaps`, by mode:

* ``refuse`` (the default): the first gap is refused, naming its row or frame and its column;
* ``fill``: each gap is filled with the cubic not-a-knot spline through the column's valid samples,
  and how many gaps and the longest are said once; a gap at either end (nothing to interpolate from)
  or spanning more than :data:`MAX_GAP_S` between its valid neighbours is refused even then;
* ``trim``: the recording is cut to its longest span in which no used column misses a sample (Vicon
  Nexus's angle outputs often start late, where the markers were not yet all seen), and what was cut,
  in frames (rows) and seconds, is said once; refused where that span is shorter than a movement
  (:data:`exo_pin.motion.trajectory.MIN_MOVEMENT_S`) or has too few samples to derive velocities from.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import TrajectoryFileError
from .files import MIN_ROWS_DERIVED
from .labfiles import LabTable
from .trajectory import MIN_MOVEMENT_S

__all__ = ["GAP_MODES", "MAX_GAP_S", "handle_gaps"]

GAP_MODES = ("refuse", "fill", "trim")
"""What a missing sample in a used column gets."""
MAX_GAP_S = 0.1
"""The longest span ``gaps="fill"`` bridges between a gap's valid neighbours, s: a tenth of a second,
under a tenth of a walking stride (9 missing frames at 100 Hz); longer, the curve across it is a
guess, not the recording."""

_TRIM_HINT = "--gaps trim keeps the longest span without a gap"


def _runs(mask: NDArray) -> list[tuple[int, int]]:
    """The runs of True in ``mask`` as (first, last) indices."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def _span(table: LabTable, a: int, b: int) -> str:
    word, rows = table.row_word, table.rows
    return f"{word}s {rows[a]}-{rows[b]}" if b > a else f"{word} {rows[a]}"


def _trim(table: LabTable, columns: list[str], missing: NDArray, first: tuple[int, int, int]) -> tuple[slice, str]:
    """The longest span with no missing sample, and what was cut; refused if too short to be a movement."""
    t, where = table.t, table.where
    spans = _runs(~missing.any(axis=1))
    k, a0, b0 = first
    gap = f"the first gap: {_span(table, a0, b0)}, column {columns[k]}"
    if not spans:
        raise TrajectoryFileError(f"{where}: --gaps trim: no {table.row_word} has every used column ({gap}); nothing "
                                  "is left", file=where, row=int(table.rows[a0]), column=columns[k])
    a, b = max(spans, key=lambda r: (r[1] - r[0], -r[0]))
    length = float(t[b] - t[a])
    if b - a + 1 < MIN_ROWS_DERIVED or length < MIN_MOVEMENT_S:
        raise TrajectoryFileError(f"{where}: --gaps trim: the longest span without a gap, {_span(table, a, b)} "
                                  f"({length:.3g} s, {b - a + 1} samples), is too short: a movement takes at least "
                                  f"{MIN_MOVEMENT_S:g} s and {MIN_ROWS_DERIVED} samples ({gap})", file=where,
                                  row=int(table.rows[a0]), column=columns[k])
    n = t.size
    cuts = []
    if a > 0:
        cuts.append(f"{_span(table, 0, a - 1)} ({float(t[a] - t[0]):.3g} s) at the start")
    if b < n - 1:
        cuts.append(f"{_span(table, b + 1, n - 1)} ({float(t[-1] - t[b]):.3g} s) at the end")
    dropped = int(missing.any(axis=1).sum())
    return slice(a, b + 1), (f"gaps trimmed: cut {' and '.join(cuts)}, kept {_span(table, a, b)} ({length:.3g} s), "
                             f"the longest span without a gap ({dropped} {table.row_word}s with one)")


def _fill(table: LabTable, columns: list[str], values: NDArray, missing: NDArray,
          runs: list[tuple[int, int, int]]) -> str:
    """Fill ``values`` in place; how many gaps, the longest; refused at an end or past :data:`MAX_GAP_S`."""
    where, n = table.where, values.shape[0]
    longest = (0.0, "")
    for k, a, b in runs:
        span = _span(table, a, b)
        if a == 0 or b == n - 1:
            end = "start" if a == 0 else "end"
            raise TrajectoryFileError(f"{where}: {span}, column {columns[k]}: missing at the {end} of the recording, "
                                      f"where no curve can be drawn from both sides; {_TRIM_HINT}", file=where,
                                      row=int(table.rows[a]), column=columns[k])
        length = float(table.t[b + 1] - table.t[a - 1])
        if length > MAX_GAP_S + 1e-9:
            raise TrajectoryFileError(f"{where}: {span}, column {columns[k]}: a gap of {length:.3g} s, longer than the "
                                      f"{MAX_GAP_S:g} s --gaps fill bridges; {_TRIM_HINT}", file=where,
                                      row=int(table.rows[a]), column=columns[k])
        if length > longest[0]:
            longest = (length, f"{columns[k]} {span}")
    from scipy.interpolate import CubicSpline

    for k in range(values.shape[1]):
        ok = ~missing[:, k]
        if ok.all():
            continue
        if ok.sum() < 4:
            raise TrajectoryFileError(f"{where}: column {columns[k]}: too few valid samples to fill its gaps",
                                      file=where, column=columns[k])
        values[~ok, k] = CubicSpline(table.t[ok], values[ok, k], bc_type="not-a-knot")(table.t[~ok])
    count = len(runs)
    return (f"gaps filled: {count} gap{'s' if count != 1 else ''}, {int(missing.sum())} samples, the longest "
            f"{longest[0]:.3g} s ({longest[1]})")


def handle_gaps(table: LabTable, columns: list[str], values: NDArray, gaps: str) -> tuple[NDArray, slice, str]:
    """Refuse, fill or trim the missing samples of the used columns (the module docstring).

    Parameters
    ----------
    table : LabTable
        The file's table (times, rows, how rows are named).
    columns : list of str
        The used columns, one per column of ``values``.
    values : ndarray, shape (n, k)
        Their samples, NaN where missing (filled in place by ``fill``).
    gaps : {"refuse", "fill", "trim"}
        The mode.

    Returns
    -------
    values : ndarray, shape (m, k)
        The samples kept, gap-free.
    keep : slice
        The samples of the table kept (all but with ``trim``).
    note : str
        What was filled or cut, for the reading's line ('' where nothing was missing).

    Raises
    ------
    TrajectoryFileError
        A gap (``refuse``); one at an end or longer than :data:`MAX_GAP_S` (``fill``); a longest gap-free span
        too short for a movement (``trim``); naming the row or frame and the column.
    """
    where = table.where
    missing = ~np.isfinite(values)
    if not missing.any():
        return values, slice(None), ""
    runs = [(k, a, b) for k in range(values.shape[1]) for a, b in _runs(missing[:, k])]
    k, a, b = min(runs, key=lambda r: (r[1], r[0]))
    if gaps == "trim":
        keep, note = _trim(table, columns, missing, (k, a, b))
        return values[keep], keep, note
    if gaps == "fill":
        return values, slice(None), _fill(table, columns, values, missing, runs)
    more = f" ({len(runs) - 1} more gap{'s' if len(runs) > 2 else ''} after it)" if len(runs) > 1 else ""
    raise TrajectoryFileError(f"{where}: {_span(table, a, b)}, column {columns[k]}: missing (a gap of {b - a + 1} sample"
                              f"{'s' if b > a else ''}){more}; --gaps fill interpolates gaps up to {MAX_GAP_S:g} s, "
                              f"{_TRIM_HINT}", file=where, row=int(table.rows[a]), column=columns[k])
