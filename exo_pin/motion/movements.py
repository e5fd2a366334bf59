"""Reference motions: the paper's range-of-motion trajectories and the random family.

* :func:`paper_motion` — Fig 10's two modes over the range-of-motion table (``urdf/leg.yaml``):
  ``sequential`` moves one joint at a time, 0 -> upper limit -> lower limit -> 0, in Table 1's
  order; ``simultaneous`` moves all joints together through the same waypoints. Every move is
  a minimum-jerk (quintic) segment whose peak speed is the Table 2 speed, so positions,
  velocities and accelerations are continuous (no acceleration steps); in the simultaneous mode
  the joint with the largest move sets each segment's duration and reaches the nominal speed.
* :func:`random_motion` — the random family, beyond the paper: smooth random periodic motions
  inside the ranges of motion at walking-to-running cadences, with knee speeds of several hundred
  deg/s (``random:SEED`` on the command line; ``gait:SEED``, its former name, still works).

All generators sample at a control rate and return a :class:`~exo_pin.motion.trajectory.Trajectory`
with analytic derivatives.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..paper import TABLE2_MODES as MODES
from ..paper import TABLE2_SPEEDS_DEG_S
from ..util.arguments import real
from ..util.resources import JOINT_NAMES, rom_limits
from .trajectory import Trajectory, check_rate

__all__ = [
    "MODES",
    "TABLE2_SPEEDS_DEG_S",
    "DEFAULT_SPEED_DEG_S",
    "rom_limits",
    "min_jerk",
    "waypoint_motion",
    "paper_motion",
    "paper_motion_duration",
    "random_motion",
]

# MODES (Fig 10's two movements), TABLE2_SPEEDS_DEG_S (Table 2's joint speeds) and rom_limits
# (leg.yaml) are re-exported from exo_pin.paper and exo_pin.util.resources, where they are defined.
MIN_JERK_PEAK = 1.875  # peak speed of a minimum-jerk move = 1.875 * distance / duration

DEFAULT_SPEED_DEG_S: float = max(TABLE2_SPEEDS_DEG_S)
"""Joint speed of the comparison (Tables 6-7) and the ANOVA (Tables 4-5) unless told otherwise:
Table 2's fastest, 100 deg/s, the hardest. Our choice: the paper does not say at which speed
those tables were measured."""


def min_jerk(tau: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
    """The minimum-jerk blend s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its first two derivatives.

    Parameters
    ----------
    tau : ndarray
        Normalised time, clipped to [0, 1].

    Returns
    -------
    s, ds, dds : ndarray
        Shaped as ``tau``; derivatives with respect to ``tau``.
    """
    t = np.clip(tau, 0.0, 1.0)
    t2 = t * t
    return t2 * t * (10 - 15 * t + 6 * t2), 30 * t2 * (1 - t) ** 2, 60 * t * (1 - t) * (1 - 2 * t)


def waypoint_motion(waypoints: NDArray[np.float64], durations: NDArray[np.float64], rate_hz: float,
                    name: str = "") -> Trajectory:
    """Minimum-jerk moves between successive waypoints ``(k+1, 7)`` with ``k`` durations (s).

    Sampled at ``rate_hz`` from 0 to the end, the last sample on or just past the end (at rest).

    Parameters
    ----------
    waypoints : ndarray, shape (k + 1, nv)
        Joint positions, rad.
    durations : ndarray, shape (k,)
        Each move's duration, s.
    rate_hz : float
        Sampling rate, Hz.
    name : str, optional
        The trajectory's label.

    Returns
    -------
    Trajectory

    Raises
    ------
    ExoPinError
        A rate that is not a positive finite number (:func:`~exo_pin.motion.trajectory.check_rate`).
    """
    waypoints = np.asarray(waypoints, dtype=float)
    durations = np.asarray(durations, dtype=float)
    check_rate(rate_hz)
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    n = int(math.ceil(starts[-1] * rate_hz - 1e-9)) + 1
    t = np.arange(n) / rate_hz
    seg = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(durations) - 1)
    T = durations[seg][:, None]
    s, ds, dds = min_jerk((t - starts[seg])[:, None] / T)
    delta = waypoints[seg + 1] - waypoints[seg]
    return Trajectory(t, waypoints[seg] + s * delta, ds / T * delta, dds / (T * T) * delta, name=name)


def _paper_waypoints(mode: str) -> list[NDArray[np.float64]]:
    lo, hi = rom_limits()
    n = len(JOINT_NAMES)
    if mode == "simultaneous":
        return [np.zeros(n), hi, lo, np.zeros(n)]
    if mode == "sequential":
        points = [np.zeros(n)]
        for j in range(n):
            for target in (hi[j], lo[j], 0.0):
                p = points[-1].copy()
                p[j] = target
                if not np.array_equal(p, points[-1]):  # the knee's lower limit is 0: skip empty moves
                    points.append(p)
        return points
    raise ExoPinError(f"mode: expected one of {', '.join(MODES)}, got {mode!r}")


def _paper_plan(mode: str, speed_deg_s: float) -> tuple[NDArray, NDArray]:
    if not (math.isfinite(speed_deg_s) and speed_deg_s > 0):
        raise ExoPinError(f"speed_deg_s: must be positive, got {speed_deg_s!r}")
    points = np.array(_paper_waypoints(mode))
    dist = np.abs(np.diff(points, axis=0)).max(axis=1)
    return points, MIN_JERK_PEAK * dist / math.radians(speed_deg_s)


def paper_motion_duration(mode: str, speed_deg_s: float) -> float:
    """Duration (s) of :func:`paper_motion`, without sampling it.

    Parameters
    ----------
    mode : {"sequential", "simultaneous"}
        Fig 10's mode.
    speed_deg_s : float
        Peak joint speed, deg/s.

    Returns
    -------
    float
        s.

    Raises
    ------
    ExoPinError
        An unknown mode or a speed that is not positive.
    """
    return float(_paper_plan(mode, speed_deg_s)[1].sum())


def paper_motion(mode: str, speed_deg_s: float, rate_hz: float = 1000.0) -> Trajectory:
    """Fig 10's range-of-motion trajectory in ``mode`` at a Table 2 joint speed (deg/s).

    Parameters
    ----------
    mode : {"sequential", "simultaneous"}
        Fig 10's mode.
    speed_deg_s : float
        Peak joint speed of every move, deg/s (Table 2: 10 ... 100).
    rate_hz : float, optional
        Sampling rate, Hz.

    Returns
    -------
    Trajectory

    Raises
    ------
    ExoPinError
        An unknown mode, or a speed or rate that is not positive.

    Examples
    --------
    The sequential movement at 100 deg/s, sampled at 100 Hz: each joint in turn to both ends of its range of
    motion and back to zero, at the speed:

    >>> import numpy as np
    >>> from exo_pin.motion.movements import paper_motion
    >>> tr = paper_motion("sequential", 100.0, rate_hz=100.0)
    >>> tr.name, tr.q.shape, round(tr.duration, 2)
    ('sequential_100deg_s', (2364, 7), 23.63)
    >>> np.degrees(tr.q.max(axis=0)).round(1).tolist()             # deg, the range's upper ends
    [30.0, 120.0, 45.0, 135.0, 30.0, 20.0, 35.0]
    >>> np.degrees(np.abs(tr.qd).max(axis=0)).round(1).tolist()    # deg/s
    [100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]
    """
    points, durations = _paper_plan(mode, speed_deg_s)
    return waypoint_motion(points, durations, rate_hz, name=f"{mode}_{speed_deg_s:g}deg_s")


def random_motion(seed: int, duration_s: float = 10.0, rate_hz: float = 1000.0,
                cadence_hz: tuple[float, float] = (0.8, 1.6), harmonics: int = 4,
                amplitude: tuple[float, float] = (0.3, 0.9), max_speed_deg_s: float = 800.0) -> Trajectory:
    """A smooth random periodic motion inside the ranges of motion, at gait cadences.

    Each joint follows a Fourier series in the stride frequency (drawn from ``cadence_hz``:
    about 0.8-1.0 Hz in walking, up to 1.6 Hz in running) with ``harmonics`` harmonics of
    amplitude falling as 1/k^2 and random phases, scaled to a random fraction (``amplitude``) of
    the joint's half range about the range's centre, and scaled down where a joint would pass
    ``max_speed_deg_s`` (about the knee's peak in sprinting). Speeds reach several hundred
    deg/s and accelerations several thousand deg/s^2, as in gait; Table 2 stops at 100 deg/s.
    The same ``seed`` gives the same motion.

    Parameters
    ----------
    seed : int
        Of the draws.
    duration_s : float, optional
        s.
    rate_hz : float, optional
        Sampling rate, Hz.
    cadence_hz : tuple of 2 floats, optional
        Range of the stride frequency, Hz.
    harmonics : int, optional
        Harmonics of the Fourier series.
    amplitude : tuple of 2 floats, optional
        Range of the fraction of each joint's half range it spans.
    max_speed_deg_s : float, optional
        Cap on each joint's peak speed, deg/s.

    Returns
    -------
    Trajectory

    Raises
    ------
    ExoPinError
        A duration or rate that is not a positive finite number.
    """
    real("duration_s", duration_s, 0.0, lo_open=True)
    check_rate(rate_hz)
    rng = np.random.default_rng(seed)
    lo, hi = rom_limits()
    n = len(JOINT_NAMES)
    w = 2 * math.pi * rng.uniform(*cadence_hz)
    k = np.arange(1, harmonics + 1)
    coef = rng.normal(size=(n, harmonics)) / k**2
    phase = rng.uniform(0, 2 * math.pi, size=(n, harmonics))
    # Peak of each joint's series over one period, to scale it into the range.
    grid = np.linspace(0, 2 * math.pi / w, 2049)
    y_grid = np.einsum("jk,tjk->tj", coef, np.sin(w * k * grid[:, None, None] + phase))
    yd_grid = np.einsum("jk,tjk->tj", coef * w * k, np.cos(w * k * grid[:, None, None] + phase))
    scale = rng.uniform(*amplitude, size=n) * (hi - lo) / 2 / np.abs(y_grid).max(axis=0)
    scale = np.minimum(scale, math.radians(max_speed_deg_s) / np.abs(yd_grid).max(axis=0))
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    arg = w * k * t[:, None, None] + phase  # (t, joint, harmonic)
    c = coef * scale[:, None]
    q = (lo + hi) / 2 + np.einsum("jk,tjk->tj", c, np.sin(arg))
    qd = np.einsum("jk,tjk->tj", c * w * k, np.cos(arg))
    qdd = -np.einsum("jk,tjk->tj", c * (w * k) ** 2, np.sin(arg))
    return Trajectory(t, q, qd, qdd, name=f"gait_seed{seed}")
