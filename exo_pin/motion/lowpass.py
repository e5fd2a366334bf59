"""OpenSim's coordinate low-pass, for a trial's joint moments as OpenSim's Inverse Dynamics tool computes them.

OpenSim's ``InverseDynamicsTool`` (opensim-core, ``InverseDynamicsTool.cpp``), given
``lowpass_cutoff_frequency_for_coordinates`` (6 Hz in OpenSim's walking and running examples): pads each
coordinate by half its length at both ends with the signal reflected and negated (``Storage::pad``, value and
slope kept), resamples a non-uniform record at its smallest step, filters it forward and backward with a
third-order Butterworth low-pass (``Signal::LowpassIIR``, bilinear with pre-warping; a cut-off at or above
half the sampling rate becomes 0.49 of it), and differentiates the quintic spline that interpolates the result
(``GCVSplineSet(5, ...)``, no smoothing). :func:`lowpass_derive` does the same with scipy: ``butter(3, fc)``,
``filtfilt`` with odd padding of half the record, and the not-a-knot quintic interpolant (OpenSim's is
Woltring's natural spline; the two differ only near the ends). scipy starts the filter from its steady state
where OpenSim starts from the first three samples; after a pad of half the record the difference has decayed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError

__all__ = ["lowpass", "lowpass_derive", "OPENSIM_CUTOFF_HZ"]

OPENSIM_CUTOFF_HZ = 6.0
"""The coordinate cut-off of OpenSim's walking (gait10dof18musc) and running (Hamner) inverse dynamics setups."""


def _uniform(t: NDArray) -> tuple[NDArray, bool]:
    """The record's uniform grid (its smallest step, as OpenSim resamples) and whether ``t`` already is one."""
    dt = np.diff(t)
    if np.ptp(dt) <= 1e-6 * np.median(dt):
        return t, True
    step = float(dt.min())
    return t[0] + step * np.arange(int(np.floor((t[-1] - t[0]) / step + 1e-9)) + 1), False


def lowpass(t: ArrayLike, y: ArrayLike, cutoff_hz: float) -> tuple[NDArray, NDArray]:
    """OpenSim's zero-phase third-order Butterworth of each column, on the record's uniform grid (module docstring).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, strictly increasing, at least 6.
    y : array_like, shape (n,) or (n, m)
        The samples.
    cutoff_hz : float
        The cut-off, Hz, positive.

    Returns
    -------
    t_uniform : ndarray, shape (k,)
        The grid (``t`` itself where it is uniform).
    y_filtered : ndarray, shape (k,) or (k, m)

    Raises
    ------
    ExoPinError
        A cut-off that is not a positive number, or fewer than 6 samples.
    """
    from scipy.interpolate import make_interp_spline
    from scipy.signal import butter, filtfilt

    if not np.isfinite(cutoff_hz) or cutoff_hz <= 0:
        raise ExoPinError(f"--lowpass: expected a positive cut-off in Hz, got {cutoff_hz}", option="--lowpass")
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size < 6:
        raise ExoPinError(f"--lowpass: needs at least 6 samples, has {t.size}", option="--lowpass")
    grid, same = _uniform(t)
    if not same:
        y = make_interp_spline(t, y, k=5)(grid)
    fs = 1.0 / float(grid[1] - grid[0])
    fc = min(float(cutoff_hz), 0.49 * fs)
    b, a = butter(3, fc, fs=fs)
    return grid, filtfilt(b, a, y, axis=0, padtype="odd", padlen=min(grid.size // 2, grid.size - 1))


def lowpass_derive(t: ArrayLike, y: ArrayLike, cutoff_hz: float) -> tuple[NDArray, NDArray, NDArray]:
    """Low-passed samples and their first and second derivatives at ``t``, as OpenSim's Inverse Dynamics tool
    makes them (module docstring).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s.
    y : array_like, shape (n,) or (n, m)
        The samples.
    cutoff_hz : float
        The cut-off, Hz.

    Returns
    -------
    y, dy, ddy : ndarray, the shape of ``y``
        Per second and per second squared.

    Raises
    ------
    ExoPinError
        As :func:`lowpass`.

    Examples
    --------
    A 1 Hz sine sampled at 100 Hz passes a 6 Hz low-pass nearly unchanged, its speed 2 pi cos:

    >>> import numpy as np
    >>> t = np.arange(301) / 100.0
    >>> y, dy, ddy = lowpass_derive(t, np.sin(2 * np.pi * t), 6.0)
    >>> bool(np.abs(dy[50:-50] - 2 * np.pi * np.cos(2 * np.pi * t[50:-50])).max() < 0.01 * 2 * np.pi)
    True
    """
    from scipy.interpolate import make_interp_spline

    t = np.asarray(t, dtype=float)
    grid, filtered = lowpass(t, y, cutoff_hz)
    spline = make_interp_spline(grid, filtered, k=5)
    return spline(t), spline(t, 1), spline(t, 2)
