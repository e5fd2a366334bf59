"""The joint trajectory: desired positions, velocities and accelerations on a time grid.

:class:`Trajectory` is what every motion generator returns and every controller follows; its
:meth:`~Trajectory.evaluate` and :meth:`~Trajectory.resample` interpolate by quintic Hermite
segments through (q, qd, qdd). Its files: :mod:`exo_pin.motion.files`; its range of motion:
:mod:`exo_pin.motion.limits`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError
from ..util.arguments import real

__all__ = ["Trajectory", "N_JOINTS", "MIN_MOVEMENT_S", "MIN_SAMPLES", "BYTES_PER_SAMPLE", "check_movement", "check_rate"]

N_JOINTS = 7
"""The leg's joints (Table 1)."""

MIN_MOVEMENT_S = 0.1
"""The shortest motion a run takes, s: a human joint movement takes longer (a 0.1 s step of the paper's
speed grid would be 10,000 deg/s), and a shorter run has too few samples for its metrics to mean anything."""

MIN_SAMPLES = 10
"""The fewest samples a run takes at its rate."""

BYTES_PER_SAMPLE = 1024
"""An upper bound of what building a motion keeps per sample (t, q, qd, qdd and the generators' temporaries)."""


def check_rate(rate_hz: float, name: str = "rate_hz") -> float:
    """The one rule of a sampling rate: a positive finite number of Hz (:func:`exo_pin.util.arguments.real`).

    Parameters
    ----------
    rate_hz : float
        What was passed.
    name : str, optional
        How the message names it (a function's parameter, or the command line's option, ``--control-rate``).

    Returns
    -------
    float
        ``rate_hz`` as a float.

    Raises
    ------
    ExoPinError
        Not a number (a string, a bool, None), not finite, or not above 0; the message starts ``NAME:``.
    """
    return real(name, rate_hz, 0.0, lo_open=True)


def check_movement(duration_s: float, rate_hz: float, motion: str = "trajectory", rate: str = "rate_hz",
                   bytes_per_sample: float = BYTES_PER_SAMPLE, min_duration_s: float = MIN_MOVEMENT_S) -> None:
    """Refuse, before it is built or run, a motion too short to be one movement, too coarse to sample
    it, or too long for the machine's memory at ``rate_hz``.

    Parameters
    ----------
    duration_s : float
        The motion's length, s.
    rate_hz : float
        Its sampling (or control) rate, Hz.
    motion, rate : str, optional
        How the messages name the motion and the rate (the command line: ``--trajectory SPEC``,
        ``--control-rate``).
    bytes_per_sample : float, optional
        What the run keeps per sample (:data:`BYTES_PER_SAMPLE` for building the motion; a
        simulation passes its own).
    min_duration_s : float, optional
        The shortest motion taken (default :data:`MIN_MOVEMENT_S`; the library's
        :func:`~exo_pin.sim.simulator.simulate` takes a brief segment of a motion, 0).

    Raises
    ------
    ExoPinError
        Shorter than ``min_duration_s``, or fewer than :data:`MIN_SAMPLES` samples.
    ResourceError
        More memory than the machine has (:func:`exo_pin.util.budget.check_memory`).
    """
    from ..util.budget import check_memory

    if not (math.isfinite(duration_s) and duration_s >= min_duration_s):
        raise ExoPinError(f"{motion}: lasts {duration_s:.3g} s; a movement takes at least {min_duration_s:g} s")
    n = duration_s * rate_hz + 1
    if n < MIN_SAMPLES:
        raise ExoPinError(f"{rate}: {rate_hz:g} Hz gives {motion} ({duration_s:.3g} s) {int(n)} samples; "
                          f"a run needs at least {MIN_SAMPLES}")
    check_memory(n * bytes_per_sample, f"{motion} at {rate} {rate_hz:g} Hz ({duration_s:.3g} s, {n:.3g} samples)",
                 fix=f"lower {rate} or shorten the motion")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Desired joint positions, velocities and accelerations on a time grid.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, strictly increasing; at least two.
    q, qd, qdd : array_like, shape (n, 7)
        rad, rad/s, rad/s^2 (``(n, nv)`` for another robot); finite.
    name : str, optional
        A label for reports.

    Raises
    ------
    ExoPinError
        Times not strictly increasing or fewer than two, arrays of mismatched shapes, or
        non-finite values.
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
        check_rate(rate_hz)
        n = int(math.floor(self.duration * rate_hz + 1e-9)) + 1
        t_new = self.t[0] + np.arange(n) / rate_hz
        with np.errstate(over="ignore", invalid="ignore"):
            q, qd, qdd = self.evaluate(t_new)
        for key, values in (("q", q), ("qd", qd), ("qdd", qdd)):
            if not np.all(np.isfinite(values)):
                peak = max(float(np.abs(getattr(self, k)).max()) for k in ("qd", "qdd"))
                raise ExoPinError(f"trajectory {self.name or ''}: its {key} overflows when resampled at {rate_hz:g} Hz "
                                  f"(its velocities or accelerations reach {peak:.3g} rad/s or rad/s^2): not a joint's "
                                  "motion", option="trajectory")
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
