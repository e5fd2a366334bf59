"""Normative walking: real gait curves at any speed, and a seeded family of walking motions around them.

Beyond the paper (its range-of-motion movements stop at 100 deg/s; walking reaches 170-420 deg/s).
The data are two speed classes of normative walking, mean and SD of each joint angle over a cycle
(Schwartz et al. 2008, ``exo_pin/data/gait/README.md``: source, mapping, CC BY-SA licence). Each
curve is fitted by a Fourier series over the cycle (:data:`HARMONICS` harmonics, least squares on
the 50 distinct samples: the table's 0 % and 100 % rows differ by a few tenths of a degree, the
fit makes the cycle exactly periodic), so q, qd and qdd are analytic and smooth.

* :func:`walking_motion` — the mean curve at a class (``slow``, ``fast``) or a speed in m/s.
  Speed enters as the Froude-scaled speed v / sqrt(g L) of the subject's leg length L; between
  and beyond the classes the Fourier coefficients, the SD and the dimensionless stride period
  T sqrt(g / L) are interpolated (extrapolated) linearly in that speed.
  ``cgm23_spont`` (:data:`EVALUATION_CLASSES`) is another laboratory's normative walking (CGM 2.3,
  adults at spontaneous speed), for evaluation only: it is walked as it is, at its own stride, and
  never enters the interpolation between the classes, the normative family or a training set.
* :func:`normative_motion` — a seeded member of the normative family: a speed drawn over the
  classes and a quarter beyond each, cadence +-15 % (adult cadence at a given speed), per-joint
  offset, amplitude and shape within the SD band, and inter-joint timing shifts of up to
  :data:`TIMING_SHIFT` of a cycle.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..util.arguments import real
from ..util.resources import JOINT_NAMES, rom_limits
from .trajectory import Trajectory, check_rate

__all__ = ["SPEED_CLASSES", "EVALUATION_CLASSES", "WALKING_SOURCES",
           "NOMINAL_LEG_M", "HARMONICS", "TIMING_SHIFT", "GaitCurves", "gait_table",
           "curves_at", "leg_length_m", "speed_fraction", "walking_period", "walking_motion", "normative_motion", "parse_speed"]

G = 9.81
NOMINAL_LEG_M = 0.9
"""The leg length (m) at which the data's README states the classes' speeds and strides."""
SPEED_CLASSES: dict[str, tuple[float, float]] = {"slow": (0.9, 1.25), "fast": (1.7, 0.95)}
"""Class -> (speed m/s, stride s) for a :data:`NOMINAL_LEG_M` leg (the data's README)."""
EVALUATION_CLASSES: dict[str, tuple[float, float]] = {"cgm23_spont": (1.3, 1.1)}
"""Evaluation-only walking -> (speed m/s, stride s) for a :data:`NOMINAL_LEG_M` leg. The source gives no
stride; the data's README takes adults at spontaneous speed, about 1.3 m/s and a 1.1 s stride."""
WALKING_SOURCES = {"slow": "schwartz2008_slow.csv", "fast": "schwartz2008_fast.csv", "cgm23_spont": "cgm23_spont.csv"}
"""Class -> its table in ``exo_pin/data/gait`` (citation and licence in the folder's README)."""
HARMONICS = 10
TIMING_SHIFT = 0.02
"""Largest shift of one joint's curve against the others in the normative family, cycle fraction."""
EXTRAPOLATION = (-0.5, 1.5)
"""Speed fractions (0 = slow, 1 = fast) a walking reference may take: half the gap beyond each class."""
LEG_LENGTH_PER_HEIGHT = 0.530
"""Greater trochanter height / stature (Winter, Biomechanics and Motor Control of Human Movement, Fig 4.1)."""


def _data_dir() -> Path:
    return Path(str(resources.files("exo_pin") / "data" / "gait"))


@dataclass(frozen=True)
class GaitCurves:
    """Fourier coefficients of one speed's curves: ``mean``/``sd`` are (7, 2H+1) rad: a0, then a_k, b_k per harmonic.

    Parameters
    ----------
    mean, sd : ndarray, shape (7, 2 H + 1)
        Coefficients of the mean curve and of its SD, rad.
    stride_star : float
        Stride period T sqrt(g / L), dimensionless.
    """

    mean: NDArray[np.float64]
    sd: NDArray[np.float64]
    stride_star: float  # stride period T sqrt(g / L), dimensionless


def _basis(phase: NDArray[np.float64], harmonics: int = HARMONICS) -> NDArray[np.float64]:
    """(n, 2H+1) Fourier basis at cycle phases in [0, 1): 1, cos 2 pi k phi, sin 2 pi k phi."""
    k = np.arange(1, harmonics + 1)
    arg = 2 * math.pi * np.asarray(phase)[:, None] * k
    return np.concatenate([np.ones((len(phase), 1)), np.cos(arg), np.sin(arg)], axis=1)


@functools.cache
def gait_table(name: str) -> dict[str, NDArray[np.float64]]:
    """The shipped table of class ``name``: ``pct`` (51,), ``mean`` and ``sd`` (51, 7) in radians.

    Parameters
    ----------
    name : {"slow", "fast", "cgm23_spont"}
        A speed class of :data:`SPEED_CLASSES` or an evaluation class of :data:`EVALUATION_CLASSES`.

    Returns
    -------
    dict of str to ndarray
        ``pct`` (% of the cycle: 51 rows for the speed classes, 101 for ``cgm23_spont``), ``mean``
        and ``sd`` (rad); cached, so not to be modified.

    Raises
    ------
    ExoPinError
        An unknown class.
    """
    if name not in WALKING_SOURCES:
        raise ExoPinError(f"walking class: expected one of {', '.join(WALKING_SOURCES)}, got {name!r}")
    path = _data_dir() / WALKING_SOURCES[name]
    raw = np.genfromtxt(path, delimiter=",", names=True)
    n = len(JOINT_NAMES)
    mean = np.stack([raw[f"q{j + 1}_mean_deg"] for j in range(n)], axis=1)
    sd = np.stack([raw[f"q{j + 1}_sd_deg"] for j in range(n)], axis=1)
    return {"pct": np.asarray(raw["cycle_pct"], float), "mean": np.radians(mean), "sd": np.radians(sd)}


@functools.cache
def _fit(name: str) -> GaitCurves:
    table = gait_table(name)
    keep = table["pct"] < 100.0  # 0 % and 100 % are the same instant of a periodic cycle
    B = _basis(table["pct"][keep] / 100.0)
    mean = np.linalg.lstsq(B, table["mean"][keep], rcond=None)[0].T
    sd = np.linalg.lstsq(B, table["sd"][keep], rcond=None)[0].T
    speed, stride = {**SPEED_CLASSES, **EVALUATION_CLASSES}[name]
    return GaitCurves(mean, sd, stride * math.sqrt(G / NOMINAL_LEG_M))


def _froude(name: str) -> float:
    return SPEED_CLASSES[name][0] / math.sqrt(G * NOMINAL_LEG_M)


def leg_length_m(height_m: float) -> float:
    """Leg length (hip joint to floor) of a subject, m: :data:`LEG_LENGTH_PER_HEIGHT` of the height.

    Parameters
    ----------
    height_m : float
        The subject's height, m.

    Returns
    -------
    float
        m.
    """
    return LEG_LENGTH_PER_HEIGHT * height_m


def speed_fraction(speed: str | float, leg_m: float = NOMINAL_LEG_M) -> float:
    """Where a class or a speed (m/s) lies between the classes: 0 slow, 1 fast, by Froude-scaled speed.

    Parameters
    ----------
    speed : str or float
        A class (``slow``, ``fast``) or a walking speed, m/s.
    leg_m : float, optional
        The leg length a speed is scaled by, m.

    Returns
    -------
    float
        Below 0 or above 1 beyond the classes.

    Raises
    ------
    ExoPinError
        An unknown class, or a speed that is not positive and finite.
    """
    if isinstance(speed, str):
        if speed not in SPEED_CLASSES:
            raise ExoPinError(f"walking: expected a class ({', '.join(SPEED_CLASSES)}) or a speed in m/s, got {speed!r}")
        return 0.0 if speed == "slow" else 1.0
    if not (math.isfinite(speed) and speed > 0):
        raise ExoPinError(f"walking: the speed must be a positive number of m/s, got {speed!r}")
    fr = speed / math.sqrt(G * leg_m)
    return (fr - _froude("slow")) / (_froude("fast") - _froude("slow"))


def curves_at(alpha: float) -> GaitCurves:
    """The curves at speed fraction ``alpha`` (linear in the Fourier coefficients, SD and stride).

    Parameters
    ----------
    alpha : float
        Speed fraction, 0 slow, 1 fast (:func:`speed_fraction`).

    Returns
    -------
    GaitCurves
    """
    lo, hi = _fit("slow"), _fit("fast")
    return GaitCurves((1 - alpha) * lo.mean + alpha * hi.mean, np.maximum((1 - alpha) * lo.sd + alpha * hi.sd, 0.0),
                      (1 - alpha) * lo.stride_star + alpha * hi.stride_star)


def _speed_range_text(leg_m: float) -> str:
    v = [math.sqrt(G * leg_m) * (_froude("slow") + a * (_froude("fast") - _froude("slow"))) for a in EXTRAPOLATION]
    return f"{v[0]:.2f}-{v[1]:.2f} m/s for a {leg_m:.2f} m leg"


def _sample(coef: NDArray, period: float, t: NDArray, shift: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """q, qd, qdd of Fourier curves ``coef`` (7, 2H+1) with stride ``period`` s, each joint delayed by ``shift`` cycles."""
    H = (coef.shape[1] - 1) // 2
    k = np.arange(1, H + 1)
    w = 2 * math.pi / period
    arg = w * k * (t[:, None, None] - shift[None, :, None] * period)  # (t, joint, harmonic)
    a, b = coef[:, 1:H + 1], coef[:, H + 1:]
    c, s = np.cos(arg), np.sin(arg)
    q = coef[:, 0] + np.einsum("jk,tjk->tj", a, c) + np.einsum("jk,tjk->tj", b, s)
    qd = np.einsum("jk,tjk->tj", b * w * k, c) - np.einsum("jk,tjk->tj", a * w * k, s)
    qdd = -np.einsum("jk,tjk->tj", a * (w * k) ** 2, c) - np.einsum("jk,tjk->tj", b * (w * k) ** 2, s)
    return q, qd, qdd


def _times(duration_s: float, rate_hz: float) -> NDArray[np.float64]:
    real("duration_s", duration_s, 0.0, lo_open=True)
    check_rate(rate_hz)
    return np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz


def parse_speed(text: str) -> str | float:
    """A class name or a speed in m/s, from a spec's text.

    Parameters
    ----------
    text : str
        ``slow``, ``fast``, ``cgm23_spont`` or a number.

    Returns
    -------
    str or float

    Raises
    ------
    ExoPinError
        Neither a class nor a number.
    """
    if text in WALKING_SOURCES:
        return text
    try:
        return float(text)
    except ValueError:
        raise ExoPinError(f"walking: expected a class ({', '.join(WALKING_SOURCES)}) or a speed in m/s, "
                          f"got {text!r}") from None


def walking_period(speed: str | float = "slow", leg_m: float = NOMINAL_LEG_M) -> float:
    """The stride period of :func:`walking_motion` at a class or a speed (m/s), for a leg of ``leg_m`` metres.

    Parameters
    ----------
    speed : str or float, optional
        As :func:`walking_motion`.
    leg_m : float, optional
        The subject's leg length, m, within 0.3-1.5 m.

    Returns
    -------
    float
        s: the dimensionless stride ``T sqrt(g / L)`` of the class (interpolated on speed) times ``sqrt(L / g)``.

    Raises
    ------
    ExoPinError
        As :func:`walking_motion`: an unknown class, a speed beyond :data:`EXTRAPOLATION`, a leg out of range.
    """
    if not (math.isfinite(leg_m) and 0.3 < leg_m < 1.5):
        raise ExoPinError(f"walking: leg length {leg_m!r} m is outside 0.3-1.5 m")
    if isinstance(speed, str) and speed in EVALUATION_CLASSES:
        return _fit(speed).stride_star * math.sqrt(leg_m / G)
    alpha = speed_fraction(speed, leg_m)
    if not EXTRAPOLATION[0] <= alpha <= EXTRAPOLATION[1]:
        raise ExoPinError(f"walking: {speed} m/s is outside the speeds the normative data support "
                          f"({_speed_range_text(leg_m)})")
    return curves_at(alpha).stride_star * math.sqrt(leg_m / G)


def walking_motion(speed: str | float = "slow", duration_s: float = 5.0, rate_hz: float = 1000.0,
                   leg_m: float = NOMINAL_LEG_M) -> Trajectory:
    """The normative mean walking curves at a class or a speed (m/s), for a leg of ``leg_m`` metres.

    Starts at heel strike (0 % of the cycle) and repeats the cycle for ``duration_s`` seconds.

    Parameters
    ----------
    speed : str or float, optional
        A class (``slow``, ``fast``), a walking speed, m/s, or an evaluation class
        (``cgm23_spont``: its own curves at its own Froude-scaled stride, not interpolated).
    duration_s : float, optional
        s.
    rate_hz : float, optional
        Sampling rate, Hz.
    leg_m : float, optional
        The subject's leg length, m (:func:`leg_length_m`), within 0.3-1.5 m.

    Returns
    -------
    Trajectory

    Raises
    ------
    ExoPinError
        An unknown class, a speed beyond half the classes' gap on either side
        (:data:`EXTRAPOLATION`), where nothing in the data supports the curves, a leg length
        out of range, or a duration or rate that is not a positive finite number.

    Examples
    --------
    One second of fast walking at 100 Hz, for the nominal 0.9 m leg:

    >>> import numpy as np
    >>> from exo_pin.motion.walking import walking_motion
    >>> tr = walking_motion("fast", duration_s=1.0, rate_hz=100.0)
    >>> tr.name, tr.q.shape
    ('walking_fast', (101, 7))
    >>> np.degrees(tr.q[:, [1, 3]].max(axis=0)).round(1).tolist()   # hip and knee flexion peaks, deg
    [39.9, 61.0]
    >>> walking_motion(1.2, rate_hz=100.0).name                       # a speed, m/s, between the classes
    'walking_1.2m_s'
    """
    if not (math.isfinite(leg_m) and 0.3 < leg_m < 1.5):
        raise ExoPinError(f"walking: leg length {leg_m!r} m is outside 0.3-1.5 m")
    if isinstance(speed, str) and speed in EVALUATION_CLASSES:
        curves = _fit(speed)  # its own curves, never interpolated with the training classes
    else:
        alpha = speed_fraction(speed, leg_m)
        if not EXTRAPOLATION[0] <= alpha <= EXTRAPOLATION[1]:
            raise ExoPinError(f"walking: {speed} m/s is outside the speeds the normative data support "
                              f"({_speed_range_text(leg_m)})")
        curves = curves_at(alpha)
    period = walking_period(speed, leg_m)
    t = _times(duration_s, rate_hz)
    q, qd, qdd = _sample(curves.mean, period, t, np.zeros(len(JOINT_NAMES)))
    label = speed if isinstance(speed, str) else f"{speed:g}m_s"
    return Trajectory(t, q, qd, qdd, name=f"walking_{label}")


def normative_motion(seed: int, duration_s: float = 4.0, rate_hz: float = 1000.0, leg_m: float = NOMINAL_LEG_M,
                     speed_range: tuple[float, float] = (-0.25, 1.25), cadence: tuple[float, float] = (0.85, 1.15),
                     ) -> Trajectory:
    """A seeded member of the normative walking family, periodic, inside the leg's range of motion.

    Drawn from ``seed``: the speed fraction (``speed_range``, 0 = slow, 1 = fast), a cadence
    factor (``cadence``, on the stride frequency), and per joint: an offset of up to 0.5 SD, an
    amplitude factor about the cycle mean that moves the curve by at most 0.5 SD, a smooth shape
    deviation of at most 0.5 SD (harmonics 1-3 of random phase), and a timing shift of up to
    :data:`TIMING_SHIFT` of the cycle. A joint that would leave the range of motion (the knee
    near full extension) is shifted back inside it by 1 deg. The same seed gives the same motion.

    Parameters
    ----------
    seed : int
        Of the draws.
    duration_s : float, optional
        s.
    rate_hz : float, optional
        Sampling rate, Hz.
    leg_m : float, optional
        The subject's leg length, m.
    speed_range : tuple of 2 floats, optional
        Range of the speed fraction.
    cadence : tuple of 2 floats, optional
        Range of the cadence factor.

    Returns
    -------
    Trajectory

    Raises
    ------
    ExoPinError
        A duration or rate that is not positive and finite.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x6A17]))
    alpha = rng.uniform(*speed_range)
    curves = curves_at(alpha)
    n = len(JOINT_NAMES)
    mean = curves.mean.copy()
    sd_level = curves.sd[:, 0]  # the SD's cycle average, per joint
    H = HARMONICS
    dev = mean.copy()
    dev[:, 0] = 0.0
    grid = _basis(np.linspace(0, 1, 200, endpoint=False))
    swing = np.abs(grid @ dev.T).max(axis=0)  # peak distance of each curve from its cycle mean
    amp = 1.0 + rng.uniform(-1, 1, n) * np.minimum(0.5 * sd_level / np.maximum(swing, 1e-9), 0.5)
    mean[:, 1:] *= amp[:, None]
    mean[:, 0] += rng.uniform(-0.5, 0.5, n) * sd_level
    shape = np.zeros_like(mean)
    for k in range(1, 4):
        ph = rng.uniform(0, 2 * math.pi, n)
        mag = rng.normal(size=n) / k
        shape[:, k], shape[:, H + k] = mag * np.cos(ph), mag * np.sin(ph)
    peak = np.abs(grid @ shape.T).max(axis=0)
    mean += shape * (0.5 * sd_level / np.maximum(peak, 1e-12))[:, None]
    period = curves.stride_star * math.sqrt(leg_m / G) / rng.uniform(*cadence)
    shift = rng.uniform(-TIMING_SHIFT, TIMING_SHIFT, n)
    lo, hi = rom_limits()
    q_grid = grid @ mean.T
    margin = math.radians(1.0)
    mean[:, 0] += np.maximum(lo + margin - q_grid.min(axis=0), 0.0) - np.maximum(q_grid.max(axis=0) - (hi - margin), 0.0)
    t = _times(duration_s, rate_hz)
    q, qd, qdd = _sample(mean, period, t, shift)
    return Trajectory(t, q, qd, qdd, name=f"normative_seed{seed}")
