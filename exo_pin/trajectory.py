"""Joint trajectories and their CSV files (``docs/conventions.md``).

A CSV has the header ``t,q1,...,q7``; ``t`` in seconds, strictly increasing, uniform or not;
angles in radians; optional ``qd1..qd7`` (rad/s) and ``qdd1..qdd7`` (rad/s^2); extra columns
are ignored. Where velocities or accelerations are absent, positions, velocities and
accelerations all come from one quintic spline per joint (:func:`derive`): the smoothing spline
cross-validated over the whole record, or the interpolating spline where the samples are exact
(:mod:`exo_pin.smoothing`); recordings are noisy and sampled at tens to hundreds of hertz,
and finite differences would amplify the noise. Every derived velocity is held against the
samples' finite differences (:func:`check_derivatives`). UTF-8 with or without a byte-order
mark is read, other 8-bit text too. A malformed file is refused with a message naming the
file, the row (as the file's line number) and the column.

A reference outside the range of motion can be saturated smoothly inside it
(:func:`clip_to_limits`) or measured (:func:`limit_excess`); ``exo-pin track --limits`` chooses.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ExoPinError
from .resources import rom_limits

__all__ = ["Trajectory", "read_csv", "write_csv", "derive", "check_derivatives", "LIMIT_MARGIN_RAD", "CLIP_MARGIN_RAD",
           "TrajectoryFileError", "DerivativeCheckError", "clip_to_limits", "limit_excess"]

N_JOINTS = 7
LIMIT_MARGIN_RAD = math.radians(10.0)
"""How far beyond a joint limit a file's angle may go before the file is refused."""
CLIP_MARGIN_RAD = math.radians(2.0)
"""Width of the band inside each limit where :func:`clip_to_limits` bends the reference."""


class TrajectoryFileError(ExoPinError):
    """A trajectory file that does not follow the conventions."""


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Desired joint positions, velocities and accelerations on a time grid.

    Attributes:
        t: sample times, s, strictly increasing, shape ``(n,)``.
        q, qd, qdd: rad, rad/s, rad/s^2, shape ``(n, 7)`` (``(n, nv)`` for another robot).
        name: a label for reports.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    name: str = ""

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ExoPinError("t: needs at least two samples")
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ExoPinError("t: must be finite and strictly increasing")
        object.__setattr__(self, "t", t)
        for key in ("q", "qd", "qdd"):
            arr = np.asarray(getattr(self, key), dtype=float)
            if arr.ndim != 2 or arr.shape[0] != t.size:
                raise ExoPinError(f"{key}: expected shape ({t.size}, n_joints), got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ExoPinError(f"{key}: must be finite")
            object.__setattr__(self, key, arr)
        if not (self.q.shape == self.qd.shape == self.qdd.shape):
            raise ExoPinError("q, qd, qdd: must have the same shape")

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """Last sample time minus the first, s."""
        return float(self.t[-1] - self.t[0])

    def peak_speed(self) -> NDArray[np.float64]:
        """Largest |qd| per joint, rad/s."""
        return np.abs(self.qd).max(axis=0)

    def resample(self, rate_hz: float) -> Trajectory:
        """The trajectory on a uniform grid at ``rate_hz`` from its first to last sample.

        Piecewise quintic Hermite interpolation through (q, qd, qdd) at the samples: positions,
        velocities and accelerations stay continuous and match the samples exactly.
        """
        if not (rate_hz > 0 and math.isfinite(rate_hz)):
            raise ExoPinError(f"rate_hz: must be positive, got {rate_hz!r}")
        n = int(math.floor(self.duration * rate_hz + 1e-9)) + 1
        t_new = self.t[0] + np.arange(n) / rate_hz
        q, qd, qdd = self.evaluate(t_new)
        return Trajectory(t_new, q, qd, qdd, self.name)

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """(q, qd, qdd) at times ``t`` inside the span, by quintic Hermite interpolation."""
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.n - 2)
        h = (self.t[i + 1] - self.t[i])[:, None]
        s = ((t - self.t[i])[:, None]) / h
        p0, v0, a0 = self.q[i], self.qd[i] * h, self.qdd[i] * h * h
        p1, v1, a1 = self.q[i + 1], self.qd[i + 1] * h, self.qdd[i + 1] * h * h
        # Quintic in s with value, first and second derivative matched at both ends.
        c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
        c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
        c5 = 6 * (p1 - p0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
        c2 = 0.5 * a0
        q = p0 + s * (v0 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        dq = v0 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))
        ddq = 2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))
        return q, dq / h, ddq / (h * h)


MIN_ROWS_DERIVED = 6
"""Samples a file needs when velocities or accelerations are derived (a quintic spline)."""
DERIVATIVE_CHECK_FACTOR = 2.0
"""How far (a ratio either way) a derived velocity's RMS may stand from the finite differences'
before :func:`check_derivatives` calls the reader wrong."""
DERIVATIVE_CHECK_SPAN_S = 0.01
"""Span of the finite differences :func:`check_derivatives` compares with (at least one step)."""


class DerivativeCheckError(TrajectoryFileError):
    """Derived velocities that disagree with the samples' finite differences: a reader failure."""


def derive(t: NDArray, y: NDArray, progress: bool = False) -> tuple[NDArray, NDArray, NDArray, list]:
    """Positions, velocities and accelerations of every column of ``y`` from one quintic spline each.

    Each column gets the quintic smoothing spline cross-validated over the whole record, or the
    interpolating spline where cross-validation finds the samples exact
    (:func:`exo_pin.smoothing.fit_joint`); all three outputs are that curve and its derivatives at
    the sample times, so the quintic Hermite of :meth:`Trajectory.resample` reproduces the curve
    between the samples.

    Returns:
        ``(y_fit, dy, ddy, fits)``: the curve, its first and second derivatives at ``t`` (each
        ``y.shape``) and the per-column :class:`~exo_pin.smoothing.SplineFit`.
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


def check_derivatives(t: NDArray, q: NDArray, qd: NDArray, where: str = "", name: str = "q",
                      factor: float = DERIVATIVE_CHECK_FACTOR, span_s: float = DERIVATIVE_CHECK_SPAN_S) -> dict[str, dict]:
    """Hold derived velocities against the samples' own finite differences, per joint.

    The finite differences span about ``span_s`` (at least one step), so noise does not swamp
    them, and their noise share (the third-difference noise level through the difference) is
    taken out of their RMS. A joint that moves above that noise must have a derived velocity RMS
    within ``factor`` of theirs either way; a joint that does not must not move faster than
    ``factor`` times its noise. Either failure means the differentiation is wrong, not the file.

    Returns:
        Per joint, keyed ``q1``..: ``derived_rms``, ``finite_difference_rms`` (noise removed),
        ``noise_rms`` (rad/s) and ``moving``.

    Raises:
        DerivativeCheckError: naming the first joint that fails, with both RMS values in deg/s.
    """
    dt = float(np.median(np.diff(t)))
    k = max(1, min(int(round(span_s / dt)), t.size - 1))
    fd = (q[k:] - q[:-k]) / (t[k:] - t[:-k])[:, None]
    noise = _noise_std(q) * math.sqrt(2.0) / (k * dt) if t.size > 3 else np.zeros(q.shape[1])
    raw = np.sqrt(np.mean(fd ** 2, axis=0))
    signal = np.sqrt(np.maximum(raw ** 2 - noise ** 2, 0.0))
    derived = np.sqrt(np.mean(qd ** 2, axis=0))
    what, unit = ("acceleration", "deg/s^2") if name == "qd" else ("velocity", "deg/s")
    report = {}
    for j in range(q.shape[1]):
        moving = bool(signal[j] > 3.0 * noise[j] and signal[j] > 1e-6)
        report[f"{name}{j + 1}"] = {"derived_rms": float(derived[j]), "finite_difference_rms": float(signal[j]),
                               "noise_rms": float(noise[j]), "moving": moving}
        ok = (signal[j] / factor <= derived[j] <= factor * signal[j]) if moving else derived[j] <= factor * max(raw[j], 1e-6)
        if not ok:
            raise DerivativeCheckError(
                f"{where}: column {name}{j + 1}: the derived {what}'s RMS, {math.degrees(derived[j]):.4g} {unit}, is not "
                f"within a factor {factor:g} of the finite differences' ({math.degrees(signal[j] if moving else raw[j]):.4g} "
                f"{unit} over {k * dt * 1e3:.3g} ms): exo_pin's differentiation failed on this file; please report it")
    return report


def _fast_cells(rows: list[list[str]], columns: list[int]) -> NDArray | None:
    """The cells of ``columns`` as floats, converted by numpy; None where a row is short or a cell is
    not a finite number (the cell-by-cell loop then finds it and says where)."""
    try:
        data = np.array([[row[i] for i in columns] for row in rows[1:]], dtype=str).astype(float)
    except (IndexError, ValueError):
        return None
    if data.ndim != 2 or data.shape[1] != len(columns) or not np.all(np.isfinite(data)):
        return None
    return data


def _cells(rows: list[list[str]], use: list[str], index: dict[str, int], where: str) -> NDArray:
    """The cells cell by cell, refusing the first that is not a finite number by row and column."""
    data = np.empty((len(rows) - 1, len(use)))
    for r, row in enumerate(rows[1:], start=2):
        for k, col in enumerate(use):
            try:
                value = float(row[index[col]])
            except (IndexError, ValueError):
                cell = row[index[col]] if index[col] < len(row) else ""
                raise TrajectoryFileError(f"{where}: row {r}, column {col}: not a number: {cell!r}") from None
            if not math.isfinite(value):
                raise TrajectoryFileError(f"{where}: row {r}, column {col}: {value} is not finite")
            data[r - 2, k] = value
    return data


def read_csv(path: str | Path, limits: tuple[ArrayLike, ArrayLike] | None = None,
             n_joints: int = N_JOINTS, progress: bool = True,
             limits_margin_rad: float | None = LIMIT_MARGIN_RAD) -> Trajectory:
    """Read a trajectory CSV per the conventions.

    Args:
        path: the file.
        limits: (lower, upper) joint limits, rad; angles more than ``limits_margin_rad`` beyond
            them are refused. Defaults to the leg's range of motion
            (:func:`exo_pin.resources.rom_limits`) when ``n_joints`` is 7.
        n_joints: number of joint columns.
        limits_margin_rad: how far beyond ``limits`` an angle may go (default
            :data:`LIMIT_MARGIN_RAD`, 10 deg); None: angles are not checked against the limits
            (``exo-pin track --limits clip|warn``, which handle them after reading).
        progress: a progress bar on stderr while a long recording is smoothed.

    Raises:
        TrajectoryFileError: missing or unreadable file, missing or duplicated column, too few
            rows, non-numeric or NaN value, non-increasing or degenerate time steps, angle far
            outside the limits.
    """
    path = Path(path)
    where = str(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise TrajectoryFileError(f"{where}: cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")  # a byte-order mark (Excel's UTF-8 CSV) is not part of "t"
    except UnicodeDecodeError:
        text = raw.decode("latin-1")  # numbers are ASCII in any 8-bit encoding; the header says the rest
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise TrajectoryFileError(f"{where}: empty file, expected a header t,q1,...,q{n_joints}")
    header = [h.strip() for h in rows[0]]
    dupes = sorted({h for h in header if h and header.count(h) > 1})
    if dupes:
        raise TrajectoryFileError(f"{where}: row 1 (header): column(s) {', '.join(dupes)} appear more than once")
    need = ["t"] + [f"q{j}" for j in range(1, n_joints + 1)]
    missing = [c for c in need if c not in header]
    if missing:
        raise TrajectoryFileError(f"{where}: row 1 (header): missing column(s) {', '.join(missing)}")
    optional = {p: [f"{p}{j}" for j in range(1, n_joints + 1)] for p in ("qd", "qdd")}
    present = {p: all(c in header for c in cols) for p, cols in optional.items()}
    use = need + [c for p, cols in optional.items() if present[p] for c in cols]
    index = {c: header.index(c) for c in use}
    data = _fast_cells(rows, [index[c] for c in use])
    if data is None:
        data = _cells(rows, use, index, where)
    derived = not (present["qd"] and present["qdd"])
    need_rows = MIN_ROWS_DERIVED if derived else 2
    if data.shape[0] < need_rows:
        why = " (velocities or accelerations are derived by a quintic spline)" if derived else ""
        raise TrajectoryFileError(f"{where}: needs at least {need_rows} samples{why}, has {data.shape[0]}")
    t = data[:, 0]
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        r = int(bad[0]) + 3
        raise TrajectoryFileError(f"{where}: row {r}, column t: time {float(t[bad[0] + 1])!r} does not increase "
                                  f"(previous {float(t[bad[0]])!r})")
    huge = np.flatnonzero(dt > 1e4 * np.median(dt))
    if huge.size:
        r = int(huge[0]) + 3
        raise TrajectoryFileError(f"{where}: row {r}, column t: a gap of {float(dt[huge[0]]):.3g} s, over 10,000 times "
                                  f"the median step {float(np.median(dt)):.3g} s (a wrong time stamp?)")
    tiny = np.flatnonzero(dt < 1e-3 * np.median(dt))
    if tiny.size:
        r = int(tiny[0]) + 3
        raise TrajectoryFileError(f"{where}: row {r}, column t: a time step of {float(dt[tiny[0]]):.3g} s, under "
                                  f"1/1000 of the median step {float(np.median(dt)):.3g} s (a duplicated sample?)")
    q = data[:, 1:1 + n_joints]
    if limits is None and n_joints == N_JOINTS and limits_margin_rad is not None:
        limits = rom_limits()
    if limits is not None and limits_margin_rad is not None:
        lo, hi = (np.asarray(x, dtype=float) for x in limits)
        out = (q < lo - limits_margin_rad) | (q > hi + limits_margin_rad)
        if out.any():
            r, j = map(int, np.argwhere(out)[0])
            raise TrajectoryFileError(
                f"{where}: row {r + 2}, column q{j + 1}: {q[r, j]:.4g} rad is far outside the joint limits "
                f"[{lo[j]:.4g}, {hi[j]:.4g}] rad"
            )
    col = 1 + n_joints
    qd = qdd = None
    if present["qd"]:
        qd = data[:, col:col + n_joints]
        col += n_joints
    if present["qdd"]:
        qdd = data[:, col:col + n_joints]
    if derived:
        # Absent derivatives come from one curve per joint; positions-only files take their
        # positions from that curve too, so q, qd and qdd agree (see derive()).
        source, name = (q, "q") if qd is None else (qd, "qd")
        try:
            fit, d1, d2, _ = derive(t, source, progress=progress and t.size > 50_000)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:  # numerics on odd samples
            raise TrajectoryFileError(f"{where}: cannot derive velocities from its {name} columns "
                                      f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None
        if not (np.all(np.isfinite(d1)) and np.all(np.isfinite(d2))):
            raise TrajectoryFileError(f"{where}: cannot derive velocities from its {name} columns (non-finite fit)")
        check_derivatives(t, source, d1, where=where, name=name)
        if qd is None:
            q, qd, qdd = fit, d1, (d2 if qdd is None else qdd)
        else:
            qdd = d1
    return Trajectory(t, q, qd, qdd, name=path.stem)


def write_csv(trajectory: Trajectory, path: str | Path, derivatives: bool = True) -> Path:
    """Write a trajectory CSV (``t,q1..,qd1..,qdd1..``; positions only if ``derivatives`` is false)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = trajectory.q.shape[1]
    cols = ["t"] + [f"q{j}" for j in range(1, n + 1)]
    blocks = [trajectory.t[:, None], trajectory.q]
    if derivatives:
        cols += [f"qd{j}" for j in range(1, n + 1)] + [f"qdd{j}" for j in range(1, n + 1)]
        blocks += [trajectory.qd, trajectory.qdd]
    np.savetxt(path, np.hstack(blocks), delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
    return path


def _sample_durations(t: NDArray) -> NDArray:
    """Each sample's share of the time span (half the steps on either side): they add up to it."""
    dt = np.diff(t)
    return np.concatenate([[0.0], dt / 2]) + np.concatenate([dt / 2, [0.0]])


def _samples_report(t: NDArray, mask: NDArray) -> dict:
    """How many samples ``mask`` marks, their fraction and the time they cover."""
    return {"samples": int(mask.sum()), "fraction": float(mask.mean()),
            "duration_s": float(_sample_durations(t)[mask].sum())}


def _bounds(traj: Trajectory, lo: ArrayLike, hi: ArrayLike) -> tuple[NDArray, NDArray]:
    n = traj.q.shape[1]
    lo, hi = (np.broadcast_to(np.asarray(x, dtype=float), (n,)) for x in (lo, hi))
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
        raise ExoPinError("limits: need finite lower limits below the upper ones")
    return lo, hi


def limit_excess(traj: Trajectory, lo: ArrayLike, hi: ArrayLike) -> dict[str, dict]:
    """How far and how long each joint of ``traj`` lies outside ``[lo, hi]``.

    Args:
        traj: the trajectory.
        lo, hi: lower and upper limits per joint, rad.

    Returns:
        For each joint with a sample outside, keyed ``q1``, ``q2``, ...: ``max_excess_deg`` (the
        largest distance beyond a limit, deg), ``limit`` (``lower``, ``upper`` or ``both``: which
        limits it crosses), ``samples``, ``fraction`` (of all samples) and ``duration_s`` (the
        time those samples cover). Empty where the trajectory is inside.
    """
    lo, hi = _bounds(traj, lo, hi)
    below, above = np.maximum(lo - traj.q, 0.0), np.maximum(traj.q - hi, 0.0)
    out = {}
    for j in range(traj.q.shape[1]):
        b, a = below[:, j].max() > 0, above[:, j].max() > 0
        if b or a:
            out[f"q{j + 1}"] = {"max_excess_deg": math.degrees(max(below[:, j].max(), above[:, j].max())),
                                "limit": "both" if (a and b) else ("upper" if a else "lower"),
                                **_samples_report(traj.t, (below[:, j] > 0) | (above[:, j] > 0))}
    return out


def _soft_side(x: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """g(x) = 1 - tanh(x), -g'(x) = sech^2(x) and g''(x) = 2 tanh(x) sech^2(x) for x >= 0, without overflow."""
    e = np.exp(-2.0 * x)  # in (0, 1]: tanh(x) = (1 - e) / (1 + e)
    g = 2.0 * e / (1.0 + e)
    sech2 = 4.0 * e / (1.0 + e) ** 2
    return g, sech2, 2.0 * (1.0 - e) / (1.0 + e) * sech2


def clip_to_limits(traj: Trajectory, lo: ArrayLike, hi: ArrayLike,
                   margin_rad: float = CLIP_MARGIN_RAD) -> tuple[Trajectory, dict]:
    """Saturate a trajectory smoothly inside joint limits, its derivatives by the chain rule.

    Smooth, not a hard clip: a hard clip has a kink where the reference meets the limit, an
    infinite acceleration there, which inverse-dynamics-based controllers turn into torque spikes.

    Each angle goes through ``f``, the identity on ``[lo + m, hi - m]`` (``m = margin_rad``) and
    beyond ``c = hi - m`` the soft saturation ``f(q) = c + m tanh((q - c) / m)`` (mirrored at the
    lower limit). ``f`` is strictly increasing, twice continuously differentiable where the
    identity ends (value, slope 1 and curvature 0 match), tends to the limit and never passes
    it: however far out the reference goes, it is saturated. Velocities and accelerations follow
    by the chain rule, ``qd' = f'(q) qd`` and ``qdd' = f''(q) qd^2 + f'(q) qdd``, so the result
    stays consistent (its derivatives are the derivatives of its positions).

    Only a limit that the trajectory passes is bent: a joint side that stays within its limit,
    even one that reaches it (Fig 10's movements end at the range of motion), is left as it is,
    and a trajectory inside the limits comes back unchanged (the same values, bit for bit).

    Args:
        traj: the reference.
        lo, hi: lower and upper limits per joint, rad (``exo_pin.resources.rom_limits()`` for the leg).
        margin_rad: width of the band inside each limit where the reference is bent, rad
            (default :data:`CLIP_MARGIN_RAD`, 2 deg); under half of every joint's range.

    Returns:
        ``(clipped, report)``: the saturated trajectory (``traj`` itself where nothing is
        outside), and a report ``{"margin_deg": ..., "joints": {...}}`` whose joints, keyed
        ``q1``, ``q2``, ..., are those changed: ``max_cut_deg`` (the largest ``|q - q_clipped|``,
        deg), ``max_excess_deg`` (how far the reference went beyond the limit, deg), ``limit``
        (``lower``, ``upper`` or ``both``), and the changed samples' ``samples``, ``fraction`` and
        ``duration_s``.

    Raises:
        ExoPinError: limits not finite or not increasing, or a margin that is not positive or
            not under half a joint's range.
    """
    lo, hi = _bounds(traj, lo, hi)
    m = float(margin_rad)
    if not (math.isfinite(m) and m > 0 and np.all(2 * m < hi - lo)):
        raise ExoPinError(f"margin_rad: must be positive and under half of every joint's range, got {margin_rad!r}")
    report: dict = {"margin_deg": math.degrees(m), "joints": {}}
    excess = limit_excess(traj, lo, hi)
    if not excess:
        return traj, report
    q, qd, qdd = traj.q.copy(), traj.qd.copy(), traj.qdd.copy()
    for key, ex in excess.items():
        j = int(key[1:]) - 1
        changed = np.zeros(traj.n, dtype=bool)
        for side in ("upper", "lower"):
            if ex["limit"] not in (side, "both"):
                continue
            sign = 1.0 if side == "upper" else -1.0
            limit = hi[j] if side == "upper" else lo[j]
            x = sign * (traj.q[:, j] - limit) / m + 1.0  # distance past the band's inner edge, in margins
            band = x > 0
            g, d1, d2 = _soft_side(x[band])
            v, a = traj.qd[band, j], traj.qdd[band, j]
            q[band, j] = limit - sign * m * g  # never beyond the limit: g >= 0
            qd[band, j] = d1 * v
            qdd[band, j] = -sign * d2 / m * v * v + d1 * a
            changed |= band
        report["joints"][key] = {"max_cut_deg": math.degrees(float(np.abs(traj.q[:, j] - q[:, j]).max())),
                                 "max_excess_deg": ex["max_excess_deg"], "limit": ex["limit"],
                                 **_samples_report(traj.t, changed)}
    return Trajectory(traj.t, q, qd, qdd, traj.name), report
