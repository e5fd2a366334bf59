"""The stance leg's moments against normative bands (beyond the paper): Schwartz et al. 2008's joint moments.

``exo_pin/data/gait/schwartz2008_kinetics.csv`` (its README: source, licence, signs): Plug-in Gait's internal
sagittal moments in N mm/kg over the gait cycle, extensor and plantarflexor positive, per speed class. The
leg's hip flexion, knee flexion and ankle dorsiflexion torques are minus those (:data:`SAGITTAL`), so a band
here is ``-(mean +- sd) * mass / 1000`` N m. A trial's gait cycle runs from one heel strike of the foot (its
vertical ground reaction rising through the stance threshold) to the next (:func:`gait_cycles`); a trial with
one heel strike has no full cycle to compare.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError

__all__ = ["SAGITTAL", "SPEED_CLASSES", "NormativeBand", "normative_bands", "gait_cycles", "band_share"]

SAGITTAL = {"hip_flexion": ("hip", 1), "knee_flexion": ("knee", 3), "ankle_dorsiflexion": ("ankle", 5)}
"""The exo's sagittal joints: the table's joint and the exo's index."""
SPEED_CLASSES = ("VerySlow", "Slow", "Free", "Fast", "VeryFast")
FILE = "schwartz2008_kinetics.csv"


@dataclass(frozen=True)
class NormativeBand:
    """One joint's normative sagittal torque over the gait cycle, the leg's sign, per kg of body mass.

    Parameters
    ----------
    joint : str
        The exo's joint (``hip_flexion``, ``knee_flexion``, ``ankle_dorsiflexion``).
    cycle_pct : ndarray, shape (51,)
        0-100 % of the cycle.
    mean, sd : ndarray, shape (51,)
        N m/kg.
    """

    joint: str
    cycle_pct: NDArray[np.float64]
    mean: NDArray[np.float64]
    sd: NDArray[np.float64]


def _table_path() -> Path:
    return Path(str(resources.files("exo_pin") / "data" / "gait" / FILE))


def normative_bands(speed_class: str = "Free") -> dict[str, NormativeBand]:
    """The three sagittal joints' bands at one of Schwartz's speed classes (module docstring).

    Parameters
    ----------
    speed_class : str, optional
        One of :data:`SPEED_CLASSES` (default ``Free``, self-selected speed).

    Returns
    -------
    dict of str to NormativeBand

    Raises
    ------
    ExoPinError
        Another speed class.
    """
    if speed_class not in SPEED_CLASSES:
        raise ExoPinError(f"speed class: expected one of {', '.join(SPEED_CLASSES)}, got {speed_class!r}")
    with open(_table_path(), newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["speed_class"] == speed_class]
    pct = np.array([float(r["cycle_pct"]) for r in rows])
    out = {}
    for joint, (name, _) in SAGITTAL.items():
        mean = -np.array([float(r[f"{name}_moment_X_mean"]) for r in rows]) / 1000.0
        sd = np.array([float(r[f"{name}_moment_X_sd"]) for r in rows]) / 1000.0
        out[joint] = NormativeBand(joint, pct, mean, sd)
    return out


def gait_cycles(t: ArrayLike, stance: ArrayLike) -> list[tuple[float, float]]:
    """The trial's full gait cycles: (start, end) times between consecutive heel strikes (module docstring).

    Parameters
    ----------
    t : array_like, shape (n,)
        Times, s.
    stance : array_like of bool, shape (n,)
        The foot loaded.

    Returns
    -------
    list of (float, float)
        Empty without two heel strikes.
    """
    t = np.asarray(t, dtype=float)
    s = np.asarray(stance, dtype=bool)
    strikes = t[1:][s[1:] & ~s[:-1]]
    return [(float(a), float(b)) for a, b in zip(strikes[:-1], strikes[1:])]


def band_share(t: ArrayLike, tau: ArrayLike, stance: ArrayLike, mass_kg: float, speed_class: str = "Free") -> dict:
    """Per sagittal joint and full gait cycle, the share of the cycle where the torque lies within one SD of the
    normative mean (the normative samples, 2 % apart, with the trial's torque interpolated there).

    Parameters
    ----------
    t : array_like, shape (n,)
        Times, s.
    tau : array_like, shape (n, 7)
        The exo's joint torques, N m.
    stance : array_like of bool, shape (n,)
        The foot loaded.
    mass_kg : float
        The subject's body mass (the bands are per kg).
    speed_class : str, optional
        The bands' speed class.

    Returns
    -------
    dict
        ``cycles``: the (start, end) times; ``share_within_1sd``: per joint, one share (0-1) per cycle;
        ``speed_class``. No cycles: empty lists.
    """
    t = np.asarray(t, dtype=float)
    tau = np.asarray(tau, dtype=float)
    bands = normative_bands(speed_class)
    cycles = gait_cycles(t, stance)
    share = {j: [] for j in SAGITTAL}
    for a, b in cycles:
        for joint, (_, i) in SAGITTAL.items():
            band = bands[joint]
            ours = np.interp(a + band.cycle_pct / 100.0 * (b - a), t, tau[:, i]) / mass_kg
            share[joint].append(float(np.mean(np.abs(ours - band.mean) <= band.sd)))
    return {"speed_class": speed_class, "cycles": cycles, "share_within_1sd": share}
