"""Trajectory CSV files (``docs/conventions.md``): reading, with derivatives where a file has none, and writing.

A CSV has the header ``t,q1,...,q7``; ``t`` in seconds, strictly increasing, uniform or not;
angles in radians; optional ``qd1..qd7`` (rad/s) and ``qdd1..qdd7`` (rad/s^2); extra columns
are ignored. Where velocities or accelerations are absent, positions, velocities and
accelerations all come from one quintic spline per joint (:func:`derive`): the smoothing spline
cross-validated over the whole record, or the interpolating spline where the samples are exact
(:mod:`exo_pin.motion.smoothing`); recordings are noisy and sampled at tens to hundreds of hertz,
and finite differences would amplify the noise. Every derived velocity is held against the
samples' finite differences (:func:`check_derivatives`), and a curve that passes far from the samples
(:func:`check_departure`) is refused. UTF-8 with or without a byte-order
mark is read, other 8-bit text too. A malformed file is refused with a
:class:`~exo_pin.errors.TrajectoryFileError` naming the file, the row (as the file's line
number) and the column, which it also carries as attributes.
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import DerivativeCheckError, TrajectoryFileError
from ..util.reading import shown
from ..util.resources import rom_limits
from ..util.writing import replacing
from .limits import LIMIT_MARGIN_RAD
from .texttables import decode, numbers, read_file
from .trajectory import MIN_MOVEMENT_S, N_JOINTS, Trajectory

__all__ = ["read_csv", "write_csv", "derive", "check_derivatives", "check_departure", "MIN_ROWS_DERIVED",
           "MAX_DEPARTURE_DEG"]

MIN_ROWS_DERIVED = 6
"""Samples a file needs when velocities or accelerations are derived (a quintic spline)."""
DERIVATIVE_CHECK_FACTOR = 2.0
"""How far (a ratio either way) a derived velocity's RMS may stand from the finite differences'
before :func:`check_derivatives` calls the reader wrong."""
DERIVATIVE_CHECK_SPAN_S = 0.01
"""Span of the finite differences :func:`check_derivatives` compares with (at least one step)."""
MAX_DEPARTURE_DEG = 15.0
"""How far (deg) the curve a positions-only file is read as may pass from one of its samples before
:func:`check_departure` refuses the file. Measured (issue 33): the readers' largest departure on real
recordings is 2.63 deg (OpenSim's subject02_running_ik.mot, hip flexion, 60 Hz), 0.24 deg on its walking
trial and the normative tables; with 0.5 deg of Gaussian noise added, 2.37 deg on the walking classes at
30-1000 Hz and 3.08 deg on the running trial; 5.7 deg on the running trial decimated to 20 Hz, under-sampled.
The bound is about 5 times the 3.08 deg (2.6 times the 20 Hz case); a joint whose samples alternate by
+-143 deg departs by 143 deg."""


def derive(t: NDArray, y: NDArray, progress: bool = False) -> tuple[NDArray, NDArray, NDArray, list]:
    """Positions, velocities and accelerations of every column of ``y`` from one quintic spline each.

    Each column gets the quintic smoothing spline cross-validated over the whole record, or the
    interpolating spline where cross-validation finds the samples exact
    (:func:`exo_pin.motion.smoothing.fit_joint`); all three outputs are that curve and its derivatives at
    the sample times, so the quintic Hermite of :meth:`~exo_pin.motion.trajectory.Trajectory.resample`
    reproduces the curve between the samples.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s, strictly increasing, at least 6.
    y : ndarray, shape (n, m)
        The samples, one column per joint.
    progress : bool, optional
        A progress bar on stderr, one step per column.

    Returns
    -------
    y_fit, dy, ddy : ndarray, shape (n, m)
        The curve and its first and second derivatives at ``t`` (per second, per second squared).
    fits : list of SplineFit
        Per column (:class:`~exo_pin.motion.smoothing.SplineFit`).
    """
    import os
    from concurrent.futures import ThreadPoolExecutor

    from .smoothing import SmoothingProblem, fit_joint

    problem = SmoothingProblem(t)
    workers = max(1, min(os.cpu_count() or 1, y.shape[1], 8))
    with ThreadPoolExecutor(workers) as pool:  # the compiled kernels release the GIL
        fits = pool.map(lambda j: fit_joint(t, y[:, j], problem), range(y.shape[1]))
        if progress:
            from tqdm import tqdm

            fits = tqdm(fits, total=y.shape[1], desc=f"smoothing {t.size:,} samples", unit="joint", leave=False)
        fits = list(fits)
    out = [np.column_stack([f.spline(t, k) for f in fits]) for k in (0, 1, 2)]
    return out[0], out[1], out[2], fits


def _noise_std(y: NDArray) -> NDArray:
    """Each column's white-noise level from its third differences (robust: median absolute value;
    var(diff3) = 20 sigma^2 for white noise). A smooth signal adds to it, so it errs high."""
    d3 = np.diff(y, n=3, axis=0)
    return 1.4826 * np.median(np.abs(d3 - np.median(d3, axis=0)), axis=0) / math.sqrt(20.0)


def _failure(t: NDArray, y: NDArray, j: int, derived: float, ref: float, span_ms: float, column: str, where: str,
             name: str, rows: NDArray, row_word: str, given: bool) -> str:
    """What is wrong with a file whose derivative and finite differences disagree (:func:`check_derivatives`)."""
    what, unit, unit0 = ("acceleration", "deg/s^2", "deg/s") if name == "qd" else ("velocity", "deg/s", "deg")
    dy = np.diff(y[:, j])
    i = int(np.argmax(np.abs(dy)))
    jump, share = math.degrees(abs(float(dy[i]))), float(dy[i] ** 2 / max(float(np.sum(dy ** 2)), 1e-300))
    step = (f"{jump:.3g} {unit0} between {row_word}s {rows[i]} and {rows[i + 1]} "
            f"({jump / float(t[i + 1] - t[i]):.3g} {unit0}/s)")
    rms = (f"{math.degrees(derived):.4g} {unit} RMS against the finite differences' {math.degrees(ref):.4g} {unit} "
           f"over {span_ms:.3g} ms")
    if given:
        plural = "accelerations" if name == "qd" else "velocities"
        source = "velocities" if name == "qd" else "angles"
        return (f"{where}: column {column}: the file's {plural} are not its {source}' derivative ({rms}): another unit "
                f"or another motion? Give the {'q and qd' if name == 'q' else 'qd and qdd'} columns of one motion, or "
                "positions only")
    if share > 0.25 and jump > 0:
        return (f"{where}: column {column}: a step: it jumps by {step}, {100 * share:.0f} % of its motion in one sample, "
                f"which no smooth curve through the samples follows ({what} {rms}); smooth the step or cut it out")
    if derived > ref:
        return (f"{where}: column {column}: the samples change faster than a joint moves: the curve through them has a "
                f"{what} of {rms} (jitter, steps or an oscillation faster than {1e3 / span_ms:.3g} Hz; the largest "
                f"step: {step}); smooth or resample the file")
    return (f"{where}: column {column}: the derived {what}'s RMS, {rms}, is under 1/{DERIVATIVE_CHECK_FACTOR:g} of "
            "theirs: exo_pin's differentiation failed on this file; please report it")


def check_derivatives(t: NDArray, q: NDArray, qd: NDArray, where: str = "", name: str = "q",
                      factor: float = DERIVATIVE_CHECK_FACTOR, span_s: float = DERIVATIVE_CHECK_SPAN_S,
                      columns: list[str] | None = None, rows: NDArray | None = None, row_word: str = "row",
                      given: bool = False) -> dict[str, dict]:
    """Hold derived velocities against the samples' own finite differences, per joint.

    The finite differences span about ``span_s`` (at least one step), so noise does not swamp
    them, and their noise share (the third-difference noise level through the difference) is
    taken out of their RMS. A joint that moves above that noise must have a derived velocity RMS
    within ``factor`` of theirs either way; a joint that does not must not move faster than
    ``factor`` times its noise. A failure says what is wrong with the file where it can tell: a
    step (one sample's change holds over a quarter of the column's squared changes), or samples
    that change faster than ``span_s`` resolves (the derived velocity above the finite
    differences': jitter, an oscillation); a derived velocity far below theirs is a reader failure.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    q : ndarray, shape (n, m)
        The samples differentiated (positions, rad; or velocities, rad/s, with ``name="qd"``).
    qd : ndarray, shape (n, m)
        Their derived derivative (or, with ``given``, the file's own).
    where : str, optional
        The file, for the message.
    name : {"q", "qd"}, optional
        The samples' column prefix.
    factor : float, optional
        The ratio either way the RMS values may differ by.
    span_s : float, optional
        Span of the finite differences, s (at least one step).
    columns : list of str, optional
        Each joint's column as the message names it (default ``q1``..; a gait-lab file's own).
    rows : ndarray, optional
        Each sample's row (default a CSV's line numbers: sample 0 on row 2), and ``row_word`` how it is named.
    row_word : str, optional
        ``row`` or ``frame``.
    given : bool, optional
        ``qd`` is the file's own column (a CSV's ``qd1``..), not derived: a failure is the file's.

    Returns
    -------
    dict of str to dict
        Per joint, keyed ``q1``.. (or ``qd1``..): ``derived_rms``, ``finite_difference_rms``
        (noise removed), ``noise_rms`` (rad/s; rad/s^2 for ``qd``) and ``moving``.

    Raises
    ------
    DerivativeCheckError
        Naming the first joint that fails, with both RMS values in deg/s (deg/s^2) and what is wrong.
    """
    dt = float(np.median(np.diff(t)))
    k = max(1, min(int(round(span_s / dt)), t.size - 1))
    fd = (q[k:] - q[:-k]) / (t[k:] - t[:-k])[:, None]
    noise = _noise_std(q) * math.sqrt(2.0) / (k * dt) if t.size > 3 else np.zeros(q.shape[1])
    raw = np.sqrt(np.mean(fd ** 2, axis=0))
    signal = np.sqrt(np.maximum(raw ** 2 - noise ** 2, 0.0))
    scale = np.maximum(np.abs(qd).max(axis=0), 1e-300)  # the RMS of values past 1e154 without an overflow
    derived = scale * np.sqrt(np.mean((qd / scale) ** 2, axis=0))
    # The rounding of the samples themselves (64 ulps of the column's largest value a step): a constant 1e10 rad
    # column's spline "moves" at 1e-4 rad/s from rounding alone, and is a limits question, not a speed one.
    floor = np.maximum(1e-6, 64.0 * np.finfo(float).eps * np.abs(q).max(axis=0) / dt)
    report = {}
    for j in range(q.shape[1]):
        moving = bool(signal[j] > 3.0 * noise[j] and signal[j] > floor[j])
        report[f"{name}{j + 1}"] = {"derived_rms": float(derived[j]), "finite_difference_rms": float(signal[j]),
                                    "noise_rms": float(noise[j]), "moving": moving}
        ok = (signal[j] / factor <= derived[j] <= factor * signal[j]) if moving else derived[j] <= factor * max(raw[j], floor[j])
        if not ok:
            column = columns[j] if columns is not None else f"{name}{j + 1}"
            rows_ = np.arange(t.size) + 2 if rows is None else rows
            raise DerivativeCheckError(
                _failure(t, q, j, float(derived[j]), float(signal[j] if moving else raw[j]), k * dt * 1e3, column,
                         where, name, rows_, row_word, given), file=where or None, column=column)
    return report


def check_departure(q: NDArray, fit: NDArray, where: str = "", columns: list[str] | None = None,
                    rows: NDArray | None = None, row_word: str = "row", bound_deg: float = MAX_DEPARTURE_DEG) -> None:
    """Refuse samples that the curve read from them passes far from: no smooth curve follows them.

    The curve is the cross-validated smoothing spline (:func:`derive`), which takes what it leaves
    out for measurement noise. Samples that alternate from one to the next, whatever their rate and
    size, look like noise to it and are smoothed away (a joint at +-143 deg every sample read as a
    joint near 0): the file's motion is not the one read. A departure beyond ``bound_deg``
    (:data:`MAX_DEPARTURE_DEG`, about five times the largest measured on real recordings) is refused.

    Parameters
    ----------
    q : ndarray, shape (n, m)
        The file's positions, rad.
    fit : ndarray, shape (n, m)
        The curve at the samples, rad.
    where : str, optional
        The file, for the message.
    columns : list of str, optional
        Each joint's column as the message names it (default ``q1``..).
    rows : ndarray, optional
        Each sample's row (default a CSV's line numbers: sample 0 on row 2), and ``row_word`` how it is named.
    row_word : str, optional
        ``row`` or ``frame``.
    bound_deg : float, optional
        The largest departure accepted, deg.

    Raises
    ------
    TrajectoryFileError
        Naming the column that departs most, its three rows that depart most and by how much (deg),
        and whether the samples alternate (up and down from one sample to the next).
    """
    dep = np.degrees(np.asarray(fit, dtype=float) - np.asarray(q, dtype=float))
    worst = np.abs(dep).max(axis=0, initial=0.0)
    if not worst.size or worst.max() <= bound_deg:
        return
    j = int(np.argmax(worst))
    column = columns[j] if columns is not None else f"q{j + 1}"
    rows_ = np.arange(q.shape[0]) + 2 if rows is None else np.asarray(rows)
    d = dep[:, j]
    top = np.argsort(-np.abs(d), kind="stable")[:3]
    at = ", ".join(f"{abs(float(d[i])):.3g} deg at {row_word} {int(rows_[i])}" for i in top)
    far = np.abs(d) > bound_deg
    flips = np.sign(d[1:]) != np.sign(d[:-1])
    alternate = float(np.mean(flips[far[1:] & far[:-1]])) > 0.5 if np.any(far[1:] & far[:-1]) else False
    what = ("the samples alternate faster than a joint moves (up and down from one sample to the next: interleaved "
            "channels, or noise far above a measurement's)" if alternate else
            "the samples change faster than a joint moves (a spike, a step, or an oscillation over a few samples)")
    raise TrajectoryFileError(
        f"{where}: column {column}: no smooth curve follows the samples: the curve read from them departs from them by "
        f"{at} (measurement noise: under {bound_deg:g} deg): {what}; smooth or resample the file",
        file=where or None, row=int(rows_[top[0]]), column=column)


def read_csv(path: str | Path, limits: tuple[ArrayLike, ArrayLike] | None = None,
             n_joints: int = N_JOINTS, progress: bool = True,
             limits_margin_rad: float | None = LIMIT_MARGIN_RAD, option: str = "path",
             min_duration_s: float = MIN_MOVEMENT_S) -> Trajectory:
    """Read a trajectory CSV per the conventions (``docs/conventions.md``).

    Parameters
    ----------
    path : str or Path
        The file: a regular file of at most :data:`~exo_pin.motion.texttables.TEXT_MAX_BYTES`.
    limits : (array, array), optional
        (lower, upper) joint limits, rad; angles more than ``limits_margin_rad`` beyond them are
        refused. Defaults to the leg's range of motion (:func:`exo_pin.util.resources.rom_limits`)
        when ``n_joints`` is 7.
    n_joints : int, optional
        Number of joint columns.
    progress : bool, optional
        A progress bar on stderr while a long recording is smoothed.
    limits_margin_rad : float or None, optional
        How far beyond ``limits`` an angle may go (default :data:`LIMIT_MARGIN_RAD`, 10 deg);
        None: angles are not checked against the limits (``exo-pin track --limits clip|warn``,
        which handle them after reading).
    option : str, optional
        How messages about the file itself name it (the command line: ``--trajectory``).
    min_duration_s : float, optional
        The shortest recording read (default :data:`~exo_pin.motion.trajectory.MIN_MOVEMENT_S`, 0.1 s),
        checked before anything is derived.

    Returns
    -------
    Trajectory
        Named after the file's stem; where velocities or accelerations are absent, q, qd and qdd
        all come from one quintic spline per joint (:func:`derive`).

    Raises
    ------
    TrajectoryFileError
        Missing or unreadable file, a FIFO, device or folder, a file over the cap, missing or
        duplicated column, too few rows, a recording shorter than ``min_duration_s``, non-numeric or
        NaN value, non-increasing or degenerate time steps, angle far outside the limits, or given
        velocities or accelerations that are not the positions' derivatives; its ``file``, ``row``
        and ``column`` say where.
    DerivativeCheckError
        Samples no smooth curve follows (a step, jitter), said as such; or derived velocities far
        below the samples' (a reader failure: please report it). Samples that the curve read from
        them passes more than :data:`MAX_DEPARTURE_DEG` from (samples that alternate faster than a
        joint moves) are a :class:`~exo_pin.errors.TrajectoryFileError` (:func:`check_departure`).
    """
    path = Path(path)
    where = str(path)
    data, present, rows = _read_table(path, n_joints, option)
    derived = not (present["qd"] and present["qdd"])
    need_rows = MIN_ROWS_DERIVED if derived else 2
    if data.shape[0] < need_rows:
        why = " (velocities or accelerations are derived by a quintic spline)" if derived else ""
        raise TrajectoryFileError(f"{where}: needs at least {need_rows} samples{why}, has {data.shape[0]}", file=where)
    t = data[:, 0]
    _check_times(t, where, rows=rows)
    _check_duration(t, where, min_duration_s)
    q = data[:, 1:1 + n_joints]
    if limits is None and n_joints == N_JOINTS and limits_margin_rad is not None:
        limits = rom_limits()
    if limits is not None and limits_margin_rad is not None:
        _check_angles(q, limits, limits_margin_rad, where, rows=rows)
    col = 1 + n_joints
    qd = qdd = None
    names = {p: [f"{p}{j}" for j in range(1, n_joints + 1)] for p in ("qd", "qdd")}
    if present["qd"]:
        qd = data[:, col:col + n_joints]
        col += n_joints
        if t.size > 3:
            check_derivatives(t, q, qd, where, columns=names["qd"], rows=rows, given=True)
    if present["qdd"]:
        qdd = data[:, col:col + n_joints]
        if qd is not None and t.size > 3:
            check_derivatives(t, qd, qdd, where, name="qd", columns=names["qdd"], rows=rows, given=True)
    if derived:
        q, qd, qdd = _derived(t, q, qd, qdd, where, progress, rows=rows)
    return Trajectory(t, q, qd, qdd, name=path.stem)


def _read_table(path: Path, n_joints: int, option: str) -> tuple[NDArray[np.float64], dict[str, bool], NDArray]:
    """The file's numbers, columns t, q, then qd and qdd where the header has them all, which of qd and qdd it
    has, and each row's line number; refuses an unreadable file, a bad header or a bad cell."""
    where = str(path)
    raw = read_file(path, option, where)
    end = raw.find(b"\n")
    end = len(raw) if end < 0 else end
    head = next(csv.reader([decode(raw[:end]).rstrip("\r")]), []) if raw[:end].strip() else []
    if not head:
        raise TrajectoryFileError(f"{where}: empty file, expected a header t,q1,...,q{n_joints}", file=where, row=1)
    header = [h.strip() for h in head]
    dupes = sorted({h for h, k in Counter(header).items() if h and k > 1})
    if dupes:
        raise TrajectoryFileError(f"{where}: row 1 (header): column(s) {_names(dupes)} appear more than once",
                                  file=where, row=1, column=dupes[0])
    need = ["t"] + [f"q{j}" for j in range(1, n_joints + 1)]
    missing = [c for c in need if c not in header]
    if missing:
        raise TrajectoryFileError(f"{where}: row 1 (header): missing column(s) {_names(missing)}", file=where, row=1,
                                  column=missing[0])
    optional = {p: [f"{p}{j}" for j in range(1, n_joints + 1)] for p in ("qd", "qdd")}
    present = {p: all(c in header for c in cols) for p, cols in optional.items()}
    use = need + [c for p, cols in optional.items() if present[p] for c in cols]
    index = {c: header.index(c) for c in use}
    data, rows = numbers(raw, end + 1, 2, use, where, delimiter=",", usecols=[index[c] for c in use])
    return data, present, rows


def _names(names: list[str], most: int = 8) -> str:
    return ", ".join(shown(x, 30).strip("'") for x in names[:most]) + (", ..." if len(names) > most else "")


def _check_duration(t: NDArray, where: str, min_duration_s: float = MIN_MOVEMENT_S) -> None:
    """Refuse a recording shorter than a movement, before anything is derived from it."""
    if t.size and float(t[-1] - t[0]) < min_duration_s:
        raise TrajectoryFileError(f"{where}: lasts {float(t[-1] - t[0]):.3g} s ({t.size} samples); a movement takes at "
                                  f"least {min_duration_s:g} s", file=where)


def _check_times(t: NDArray, where: str, rows: NDArray | None = None, row_word: str = "row",
                 column: str = "t") -> None:
    """Refuse times that do not increase, a gap of over 10,000 median steps, a step under 1/1000 of one.

    ``rows`` holds each sample's row (line number; default a CSV's: sample 0 on row 2), ``row_word``
    and ``column`` how the message names the row and the time column (a gait-lab file's ``time``)."""
    rows = np.arange(t.size) + 2 if rows is None else rows
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        r = int(rows[bad[0] + 1])
        raise TrajectoryFileError(f"{where}: {row_word} {r}, column {column}: time {float(t[bad[0] + 1])!r} does not "
                                  f"increase (previous {float(t[bad[0]])!r})", file=where, row=r, column=column)
    huge = np.flatnonzero(dt > 1e4 * np.median(dt))
    if huge.size:
        r = int(rows[huge[0] + 1])
        raise TrajectoryFileError(f"{where}: {row_word} {r}, column {column}: a gap of {float(dt[huge[0]]):.3g} s, over "
                                  f"10,000 times the median step {float(np.median(dt)):.3g} s (a wrong time stamp?)",
                                  file=where, row=r, column=column)
    tiny = np.flatnonzero(dt < 1e-3 * np.median(dt))
    if tiny.size:
        r = int(rows[tiny[0] + 1])
        raise TrajectoryFileError(f"{where}: {row_word} {r}, column {column}: a time step of {float(dt[tiny[0]]):.3g} s, "
                                  f"under 1/1000 of the median step {float(np.median(dt)):.3g} s (a duplicated sample?)",
                                  file=where, row=r, column=column)


def _check_angles(q: NDArray, limits: tuple[ArrayLike, ArrayLike], margin_rad: float, where: str,
                  rows: NDArray | None = None, columns: list[str] | None = None, row_word: str = "row") -> None:
    """Refuse the first angle more than ``margin_rad`` beyond ``limits``, naming its row and column.

    ``rows`` holds each sample's row (default a CSV's: sample 0 on row 2) and ``columns`` each joint's
    column (default ``q1``..); ``row_word`` names the rows (a C3D file's ``frame``)."""
    lo, hi = (np.asarray(x, dtype=float) for x in limits)
    out = (q < lo - margin_rad) | (q > hi + margin_rad)
    if out.any():
        i, j = map(int, np.argwhere(out)[0])
        r = i + 2 if rows is None else int(rows[i])
        col = f"q{j + 1}" if columns is None else columns[j]
        raise TrajectoryFileError(
            f"{where}: {row_word} {r}, column {col}: {q[i, j]:.4g} rad is far outside the joint limits "
            f"[{lo[j]:.4g}, {hi[j]:.4g}] rad", file=where, row=r, column=col)


def _derived(t: NDArray, q: NDArray, qd: NDArray | None, qdd: NDArray | None, where: str, progress: bool,
             rows: NDArray | None = None, columns: list[str] | None = None,
             row_word: str = "row") -> tuple[NDArray, NDArray, NDArray]:
    """(q, qd, qdd) completed from one curve per joint (:func:`derive`), checked (:func:`check_derivatives`).

    Positions-only files take their positions from that curve too, so q, qd and qdd agree; a file
    with velocities but no accelerations gets them from a curve through the velocities; a curve that passes far
    from the positions is refused (:func:`check_departure`). ``rows``, ``columns``
    and ``row_word`` name the samples and joints as the file does, for the check's message."""
    source, name = (q, "q") if qd is None else (qd, "qd")
    try:
        fit, d1, d2, _ = derive(t, source, progress=progress and t.size > 50_000)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:  # numerics on odd samples
        raise TrajectoryFileError(f"{where}: cannot derive velocities from its {name} columns "
                                  f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})",
                                  file=where) from None
    if not (np.all(np.isfinite(d1)) and np.all(np.isfinite(d2))):
        raise TrajectoryFileError(f"{where}: cannot derive velocities from its {name} columns (non-finite fit)",
                                  file=where)
    if qd is not None and columns is None:
        columns = [f"qd{j + 1}" for j in range(q.shape[1])]
    check_derivatives(t, source, d1, where=where, name=name, columns=columns, rows=rows, row_word=row_word)
    if qd is None:
        check_departure(q, fit, where, columns=columns, rows=rows, row_word=row_word)
        return fit, d1, (d2 if qdd is None else qdd)
    return q, qd, d1


def write_csv(trajectory: Trajectory, path: str | Path, derivatives: bool = True) -> Path:
    """Write a trajectory CSV (``t,q1..,qd1..,qdd1..``; positions only if ``derivatives`` is false).

    Parameters
    ----------
    trajectory : Trajectory
        The trajectory.
    path : str or Path
        The file (its folder is created).
    derivatives : bool, optional
        Write the velocity and acceleration columns too.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = trajectory.q.shape[1]
    cols = ["t"] + [f"q{j}" for j in range(1, n + 1)]
    blocks = [trajectory.t[:, None], trajectory.q]
    if derivatives:
        cols += [f"qd{j}" for j in range(1, n + 1)] + [f"qdd{j}" for j in range(1, n + 1)]
        blocks += [trajectory.qd, trajectory.qdd]
    with replacing(path) as tmp:
        np.savetxt(tmp, np.hstack(blocks), delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
    return path
