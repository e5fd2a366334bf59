"""exo_pin.stance.normative: Schwartz 2008's moment bands in the leg's signs, gait cycles from the ground
reaction, and the share of a cycle inside a band."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.stance.normative import SAGITTAL, _table_path, band_share, gait_cycles, normative_bands


def test_the_bands_are_minus_the_tables_extensor_moments_in_n_m_per_kg():
    bands = normative_bands("Free")
    with open(_table_path(), newline="") as f:
        row = next(r for r in csv.DictReader(f) if r["speed_class"] == "Free" and r["cycle_pct"] == "48")
    ankle = bands["ankle_dorsiflexion"]
    k = int(np.flatnonzero(ankle.cycle_pct == 48)[0])
    assert ankle.mean[k] == pytest.approx(-float(row["ankle_moment_X_mean"]) / 1000.0)
    assert ankle.mean[k] < -1.0  # plantarflexion about 1.2 N m/kg near push-off: a dorsiflexion torque below zero
    assert set(bands) == set(SAGITTAL) and ankle.cycle_pct[[0, -1]].tolist() == [0.0, 100.0]
    with pytest.raises(ExoPinError, match="speed class"):
        normative_bands("Brisk")


def test_cycles_run_from_heel_strike_to_heel_strike():
    t = np.arange(0.0, 3.0, 0.01)
    stance = (t % 1.2) < 0.72  # heel strikes at 0 (not seen: the record starts loaded), 1.2, 2.4
    assert gait_cycles(t, stance) == [pytest.approx((1.2, 2.4))]
    assert gait_cycles(t, t < 1.0) == []


def test_the_share_inside_the_band():
    bands = normative_bands("Free")
    t = np.linspace(0.0, 2.2, 221)
    stance = ((t > 0.1) & (t < 0.7)) | (t > 1.1) & (t < 1.7)
    a, b = gait_cycles(t, stance)[0]
    tau = np.zeros((t.size, 7))
    mass = 70.0
    for joint, (_, i) in SAGITTAL.items():  # the mean on the hip, two SD off on the knee, mean + 0.5 SD on the ankle
        band = bands[joint]
        shift = {"hip_flexion": 0.0, "knee_flexion": 2.0, "ankle_dorsiflexion": 0.5}[joint]
        tau[:, i] = mass * np.interp((t - a) / (b - a) * 100.0, band.cycle_pct, band.mean + shift * band.sd)
    got = band_share(t, tau, stance, mass)["share_within_1sd"]
    assert got["hip_flexion"] == [1.0] and got["ankle_dorsiflexion"] == [1.0]
    assert got["knee_flexion"][0] == pytest.approx(np.mean(bands["knee_flexion"].sd == 0), abs=1e-12)
