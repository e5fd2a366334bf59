"""A closed-loop run's result, and its run folder: ``metrics.json`` and ``timeseries.csv``.

:class:`SimResult` is what :func:`exo_pin.sim.simulator.simulate` returns: the sampled motion, the
reference, the torques (with the feedforward/feedback split where the controller has one), the
ideal inverse-dynamics torques of the reference, and the metrics of ``docs/conventions.md``.
:meth:`SimResult.write` writes a run folder and :meth:`SimResult.read` reads one back (``exo-pin view``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..features import SUBJECT_NAMES
from ..motion.trajectory import check_movement
from ..util.reading import read_json, regular_file, shown
from ..util.writing import incomplete, replacing, write_text

if TYPE_CHECKING:  # annotations only
    from ..controllers.base import RunRecord

__all__ = ["SimResult", "bytes_per_tick", "check_run", "RUN_FILES", "TIME_FORMAT", "VALUE_FORMAT"]

Vector = NDArray[np.float64]

RUN_FILES = ("timeseries.csv", "metrics.json")
"""The files a run folder holds (:meth:`SimResult.write`), in the order they are written."""
TIME_FORMAT = "%.17g"
"""``timeseries.csv``'s ``t``: every digit of the float64 (a recording's Unix-epoch times, 1.7e9 s, keep their
milliseconds; the value read back is the value written)."""
VALUE_FORMAT = "%.10g"
"""``timeseries.csv``'s other columns: ten significant digits (angles, torques, estimates)."""
TIMESERIES_MAX_BYTES = 1 << 34
"""The largest ``timeseries.csv`` read (16 GiB, far beyond a run this machine can simulate; a FIFO or a device is
refused whatever its size)."""


def _colmax(x: NDArray) -> list:
    """max |x| per column; None per column for a run of no samples (one that diverged at its first)."""
    x = np.asarray(x)
    return np.abs(x).max(axis=0).tolist() if x.shape[0] else [None] * x.shape[1]


def _rms(x: NDArray) -> list:
    """RMS per column; None per column for a run of no samples."""
    x = np.asarray(x)
    return np.sqrt((x ** 2).mean(axis=0)).tolist() if x.shape[0] else [None] * x.shape[1]


def _share(part: NDArray, total: NDArray) -> list[float]:
    """RMS of ``part`` over RMS of ``total`` per joint (how much of the torque the feedback supplies)."""
    if not np.asarray(part).shape[0]:
        return [None] * np.asarray(part).shape[1]
    num = np.sqrt((np.asarray(part) ** 2).mean(axis=0))
    den = np.sqrt((np.asarray(total) ** 2).mean(axis=0))
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan).tolist()


@dataclass(eq=False)
class SimResult:
    """A simulated run; arrays are sampled at the control rate.

    Parameters
    ----------
    controller : str
        The controller's name (``ctc``, ``hybrid`` ...).
    scheme : str
        The integration scheme (:data:`exo_pin.sim.simulator.SCHEMES`).
    control_rate_hz : float
        The control (and sampling) rate, Hz.
    t : ndarray, shape (n,)
        Sample times, s.
    q_ref, qd_ref, qdd_ref : ndarray, shape (n, nv)
        The reference, rad, rad/s and rad/s^2.
    q, v : ndarray, shape (n, nv)
        The plant's true positions and velocities, rad and rad/s.
    tau : ndarray, shape (n, nv)
        The applied torque (after the limits), N m.
    tau_ff, tau_fb : ndarray, shape (n, nv), or None
        Its feedforward and feedback parts, N m, for controllers that have the split.
    tau_ideal : ndarray, shape (n, nv)
        rnea(q_d, qd_d, qdd_d) + friction(qd_d) on the plant (eq 40), N m: the ideal labels.
    tick_us : ndarray, shape (n,)
        Wall time of each controller call, microseconds.
    diverged : bool
        Whether the run stopped (or the solver failed) on divergence.
    message : str
        ``completed``, or why and when it diverged.
    subject : dict, optional
        The plant's subject (``height_m``, ``mass_kg``), None for a robot without one.
    record : RunRecord, optional
        What the controller recorded of itself (:meth:`exo_pin.controllers.base.Controller.run_record`: an adaptive
        controller's estimate at each sample, its metrics and columns), else None.
    reference_ideal_peak : ndarray, shape (nv,), optional
        Peak |rnea + friction| of the whole reference on the plant per joint, N m (``tau_ideal``'s, if None).
    v_est : ndarray, shape (n, nv), optional
        The digital loop's velocity estimate, rad/s (:mod:`exo_pin.sampling`).
    digital : dict, optional
        The digital loop's setting, as ``metrics.json`` records it.
    actuators : dict, optional
        The plant's actuator set, as ``metrics.json`` records it.
    tau_command : ndarray, shape (n, nv), optional
        The commands before the torque limits and the drives (``saturated_s``, ``unmet_torque_nm``).
    """

    controller: str
    scheme: str
    control_rate_hz: float
    t: Vector
    q_ref: Vector
    qd_ref: Vector
    qdd_ref: Vector
    q: Vector
    v: Vector
    tau: Vector
    tau_ff: Vector | None
    tau_fb: Vector | None
    tau_ideal: Vector
    tick_us: Vector
    diverged: bool
    message: str
    subject: dict | None = None
    record: RunRecord | None = None
    """What the controller recorded of itself over the run, else None."""
    reference_ideal_peak: Vector | None = None
    """Peak |rnea + friction| of the whole reference on the plant, per joint (``tau_ideal``'s, if None)."""
    v_est: Vector | None = None
    """The digital loop's velocity estimate at each sample (n, nv), rad/s, else None (:mod:`exo_pin.sampling`)."""
    digital: dict | None = None
    """The digital loop's setting (:meth:`exo_pin.sampling.DigitalLoop.summary`), else None."""
    actuators: dict | None = None
    """The plant's actuator set (:meth:`exo_pin.leg.actuators.ActuatorSet.summary`), else None."""
    tau_command: Vector | None = None
    """What the controller asked at each sample (n, nv), N m, before the torque limits and the drives; None for a run
    read back (not written to ``timeseries.csv``: ``metrics.json`` keeps its summary)."""

    @property
    def error(self) -> Vector:
        """q_ref - q, rad."""
        return self.q_ref - self.q

    def metrics(self) -> dict:
        """The conventions' ``metrics.json`` content (degrees and N m, as the paper reports)."""
        err = np.degrees(self.error)
        dtau = self.tau - self.tau_ideal
        return {
            "controller": self.controller,
            "subject": self.subject,
            "duration_s": float(self.t[-1] - self.t[0]) if self.t.size else 0.0,
            "control_rate_hz": self.control_rate_hz,
            "scheme": self.scheme,
            "n_samples": int(self.t.size),
            "max_abs_error_deg": _colmax(err),
            "rms_error_deg": _rms(err),
            "peak_abs_torque_nm": _colmax(self.tau),
            "reference_ideal_peak_nm": (_colmax(self.tau_ideal) if self.reference_ideal_peak is None
                                        else np.asarray(self.reference_ideal_peak).tolist()),
            "torque_minus_ideal_rms_nm": _rms(dtau),
            "torque_minus_ideal_max_nm": _colmax(dtau),
            "mean_tick_us": float(self.tick_us.mean()) if self.tick_us.size else 0.0,
            "diverged": bool(self.diverged),
            "message": self.message,
            **({"feedback_rms_share": _share(self.tau_fb, self.tau)} if self.tau_fb is not None else {}),
            **(self.record.metrics if self.record is not None else {}),
            **({"actuators": self.actuators} if self.actuators is not None else {}),
            **({"digital": self.digital} if self.digital is not None else {}),
            **(self._velocity_metrics() if self.v_est is not None else {}),
            **(self._saturation_metrics() if self.tau_command is not None else {}),
        }

    def _saturation_metrics(self) -> dict:
        """Per joint: the time spent at a limit (the plant got less than the command: the drives' envelope or the
        torque limits) and the largest shortfall, N m; zeros for ideal torque sources."""
        short = np.abs(self.tau_command - self.tau)
        at_envelope = short > 1e-9 * np.maximum(1.0, np.abs(self.tau_command))
        return {"saturated_s": (at_envelope.sum(axis=0) / self.control_rate_hz).tolist(), "unmet_torque_nm": _colmax(short)}

    def _velocity_metrics(self) -> dict:
        dv = self.v_est - self.v
        return {"velocity_estimate_rms_error_rad_s": _rms(dv), "velocity_estimate_max_error_rad_s": _colmax(dv)}

    @property
    def estimate(self) -> Vector | None:
        """What the controller recorded at each sample (an adaptive controller: its parameter estimate, 10 per
        link), else None."""
        return None if self.record is None else self.record.values

    @property
    def estimate_true(self) -> Vector | None:
        """What :attr:`estimate` is compared with on the plant (the plant's own parameters), else None."""
        return None if self.record is None else self.record.reference

    def parameter_error(self) -> Vector | None:
        """The distance of :attr:`estimate` from :attr:`estimate_true` at each sample
        (:func:`~exo_pin.controllers.adaptive.parameter_distance` for an adaptive controller), else None."""
        return None if self.record is None else self.record.error

    def feedback_share(self) -> NDArray[np.float64] | None:
        """RMS of the feedback torque over RMS of the total, per joint (None without a split)."""
        return None if self.tau_fb is None else np.asarray(_share(self.tau_fb, self.tau))

    def write(self, output: str | Path, extra: dict | None = None) -> Path:
        """Write ``timeseries.csv`` (``t`` with every digit, :data:`TIME_FORMAT`; the rest :data:`VALUE_FORMAT`)
        and then ``metrics.json`` (with ``extra``'s keys added) into the folder ``output``.

        Parameters
        ----------
        output : str or Path
            The run folder (created).
        extra : dict, optional
            Keys added to (or replacing) :meth:`metrics`' in ``metrics.json``.

        Returns
        -------
        Path
            The folder.
        """

        out = Path(output)
        out.mkdir(parents=True, exist_ok=True)
        n = self.q.shape[1]
        cols = ["t"] + [f"{p}{j}" for p in ("q_ref", "q", "tau") for j in range(1, n + 1)]
        blocks = [self.t[:, None], self.q_ref, self.q, self.tau]
        if self.tau_ff is not None:
            cols += [f"{p}{j}" for p in ("tau_ff", "tau_fb") for j in range(1, n + 1)]
            blocks += [self.tau_ff, self.tau_fb]
        if self.v_est is not None:
            cols += [f"{p}{j}" for p in ("v", "v_est") for j in range(1, n + 1)]
            blocks += [self.v, self.v_est]
        if self.record is not None and self.record.columns:  # the controller's own columns (an estimate's)
            cols += list(self.record.columns)
            blocks += [self.record.table]
        with replacing(out / "timeseries.csv") as tmp:
            np.savetxt(tmp, np.hstack(blocks), delimiter=",", header=",".join(cols),
                       comments="", fmt=[TIME_FORMAT] + [VALUE_FORMAT] * (len(cols) - 1))
        write_text(out / "metrics.json", json.dumps({**self.metrics(), **(extra or {})}, indent=2))  # last: the run is whole
        return out

    @staticmethod
    def read(folder: str | Path) -> tuple[Vector, Vector, Vector, dict | None]:
        """What :meth:`write` wrote into ``folder`` (an ``exo-pin track`` run) that a replay needs.

        Parameters
        ----------
        folder : str or Path
            The run's folder: ``timeseries.csv`` and, if there, ``metrics.json``.

        Returns
        -------
        t, q, q_ref, subject
            Times (s), joint angles and reference angles (n x 7, rad), and ``metrics.json``'s
            ``subject`` (``height_m``, ``mass_kg``; None without the file).

        Raises
        ------
        ExoPinError
            No ``timeseries.csv``, no samples, a value that is not a number, or a missing column.
        """

        folder = Path(folder)
        ts, metrics = (folder / name for name in RUN_FILES)
        marker = incomplete(folder)
        if marker is not None:
            raise ExoPinError(f"view: {folder}: its folder {marker.parent} was being written when its process stopped "
                              f"({marker.name} is there); write it again", file=marker)
        if not os.path.lexists(ts):
            raise ExoPinError(f"view: {folder}: no timeseries.csv (expected an `exo-pin track` output folder)")
        header, data, lines = _read_table(ts)
        col = {name: i for i, name in enumerate(header)}
        try:
            t = data[:, col["t"]]
            q, q_ref = (data[:, [col[f"{p}{j}"] for j in range(1, 8)]] for p in ("q", "q_ref"))
        except KeyError as exc:
            raise ExoPinError(f"view: {ts}: missing column {exc.args[0]}", file=ts) from None
        bad = np.flatnonzero(~np.isfinite(np.column_stack([t, q, q_ref])).all(axis=1))
        if bad.size:
            more = f" (and {bad.size - 1} more)" if bad.size > 1 else ""
            raise ExoPinError(f"view: {ts}: line {lines[bad[0]]}{more} holds values that are not finite", file=ts,
                              row=int(lines[bad[0]]))
        if t.size < 2 or not np.all(np.diff(t) > 0):
            at = "" if t.size < 2 else f" (line {lines[int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1]})"
            raise ExoPinError(f"view: {ts}: t must hold at least two strictly increasing times{at}", file=ts)
        return t, q, q_ref, _run_subject(metrics)


def _read_table(ts: Path) -> tuple[list[str], NDArray[np.float64], NDArray[np.int64]]:
    """``timeseries.csv``: its header's names, its numbers (rows, columns) and each row's line in the file (1-based,
    the header is line 1; blank lines are skipped)."""
    import warnings
    from array import array

    regular_file(ts, "view", TIMESERIES_MAX_BYTES)
    numbers = array("q")
    with open(ts, encoding="utf-8-sig", newline=None) as f:
        header = f.readline().rstrip("\n").split(",")

        def body():
            for no, line in enumerate(f, start=2):
                if line.strip():
                    numbers.append(no)
                    yield line

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "input contained no data": said below
                data = np.loadtxt(body(), delimiter=",", ndmin=2, comments=None, dtype=np.float64)
        except ValueError as exc:
            raise ExoPinError(f"view: {ts}: {_bad_line(ts, len(header)) or str(exc).splitlines()[0]}", file=ts) from None
    if not numbers:
        raise ExoPinError(f"view: {ts}: holds no samples (a header only)", file=ts)
    if data.shape[1] != len(header):
        raise ExoPinError(f"view: {ts}: line 2 holds {data.shape[1]} values; the header (line 1) names {len(header)} "
                          "columns", file=ts, row=2)
    return header, data, np.frombuffer(numbers, dtype=np.int64)


def _bad_line(ts: Path, width: int) -> str | None:
    """Where ``timeseries.csv`` stops being a table of numbers: its line and what is wrong there (a second pass,
    only after the fast reader has refused the file)."""
    with open(ts, encoding="utf-8-sig", newline=None) as f:
        f.readline()
        for no, line in enumerate(f, start=2):
            if not line.strip():
                continue
            cells = line.rstrip("\n").split(",")
            if len(cells) != width:
                return f"line {no} holds {len(cells)} values; the header (line 1) names {width} columns"
            for k, cell in enumerate(cells):
                try:
                    float(cell)
                except ValueError:
                    return f"line {no}, column {k + 1}: {shown(cell)} is not a number"
    return None


def _run_subject(metrics: Path) -> dict | None:
    """``metrics.json``'s subject (None without the file); a malformed file is bad input, not a traceback."""
    if not os.path.lexists(metrics):
        return None
    doc = read_json(metrics, "view")
    subject = doc.get("subject")
    if subject is None:
        return None
    ok = isinstance(subject, dict) and all(
        isinstance(subject.get(k), (int, float)) and not isinstance(subject.get(k), bool) and subject[k] > 0
        for k in SUBJECT_NAMES)
    if not ok:
        raise ExoPinError(f"view: {metrics}: 'subject' must hold positive numbers height_m and mass_kg, got "
                          f"{shown(subject)}", file=metrics)
    return subject


def bytes_per_tick(nv: int) -> int:
    """An upper bound of what :func:`exo_pin.sim.simulator.simulate` keeps per control tick for ``nv`` joints: the resampled
    reference, the record (states, torques, their split, a parameter estimate), the ideal torques and
    the run folder's table.

    Parameters
    ----------
    nv : int
        The joints.

    Returns
    -------
    int
        Bytes.
    """
    # t and the reference (1 + 3 nv), the record (3 nv + 1), the split (2 nv), an adaptive estimate (10 nv),
    # the ideal torques (nv) and the table written (about 6 nv + 3): float64 each.
    return 8 * (25 * nv + 5)


def check_run(duration_s: float, control_rate_hz: float, nv: int, motion: str = "trajectory",
              rate: str = "control_rate_hz", min_duration_s: float = 0.0) -> None:
    """Refuse, before it starts, a run too short to be a movement or too long for the machine's memory.

    Parameters
    ----------
    duration_s, control_rate_hz : float
        The reference's length, s, and the control rate, Hz.
    nv : int
        The joints.
    motion, rate : str, optional
        How the messages name them (the command line: ``--trajectory SPEC``, ``--control-rate``).
    min_duration_s : float, optional
        The shortest reference taken (the command line: :data:`~exo_pin.motion.trajectory.MIN_MOVEMENT_S`;
        the library simulates brief segments too, but never fewer than
        :data:`~exo_pin.motion.trajectory.MIN_SAMPLES` ticks).

    Raises
    ------
    ExoPinError, ResourceError
        As :func:`exo_pin.motion.trajectory.check_movement`.
    """
    check_movement(duration_s, control_rate_hz, motion=motion, rate=rate, bytes_per_sample=bytes_per_tick(nv),
                   min_duration_s=min_duration_s)
