"""exo_pin.stance.outputs: moments.csv, moments.sto (OpenSim's ID layout), moments.json and the figures, read back."""

from __future__ import annotations

import json

import numpy as np
import pytest

import exo_pin
from exo_pin.leg.actuators import load_actuators
from exo_pin.motion.labfiles import storage_table
from exo_pin.stance.moments import trial_moments
from exo_pin.stance.outputs import write_moments
from exo_pin.util.resources import JOINT_NAMES
from tests.motion.test_grf import write_grf
from tests.stance.test_moments import HIP, grf_rows, write_ik


def walk(tmp_path, n=221, cycle=1.0):
    """Two strides of a swinging leg whose foot is loaded 60 % of each cycle (heel strikes at 0.1, 1.1, 2.1 s)."""
    t = np.linspace(0.0, 2.2, n)
    phase = 2 * np.pi * t / cycle
    ik = write_ik(tmp_path / "ik.mot", t, 20 * np.sin(phase), -30 * (1 - np.cos(phase)) / 2, 5 * np.sin(phase))
    on = ((t - 0.1) % cycle < 0.6) & (t >= 0.1)
    fy = np.where(on, 700.0 * np.sin(np.pi * ((t - 0.1) % cycle) / 0.6), 0.0)
    rows = grf_rows(t, np.zeros(3), [0.1, 0.0, 0.08], np.zeros(3))
    rows[:, 1] = fy
    return ik, write_grf(tmp_path / "grf.mot", t, rows)


@pytest.fixture(scope="module")
def leg():
    return exo_pin.load_subject(exo_pin.Subject(height_m=1.75, mass_kg=70.0), "winter", geometry=False, friction=None)


def test_the_files_hold_the_moments_and_their_summary(leg, tmp_path):
    ik, grf = walk(tmp_path)
    result = trial_moments(leg, ik, grf, HIP)
    written = write_moments(result, tmp_path / "out", leg, load_actuators("default"))
    names = {p.name for p in written}
    assert names == {"moments.csv", "moments.sto", "moments.json", "moments.png", "drives.csv", "drives.png"}
    csv = np.loadtxt(tmp_path / "out" / "moments.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(csv[:, 0], result.t, rtol=1e-8)
    np.testing.assert_allclose(csv[:, 1:], result.tau, rtol=1e-8, atol=1e-7)
    sto = storage_table(tmp_path / "out" / "moments.sto")
    assert sto.columns == [f"{j}_moment" for j in JOINT_NAMES] and not sto.in_degrees
    np.testing.assert_allclose(sto.read("ankle_dorsiflexion_moment"), result.tau[:, 5], rtol=1e-12)
    doc = json.loads((tmp_path / "out" / "moments.json").read_text())
    assert doc["subject"] == {"height_m": 1.75, "mass_kg": 70.0} and doc["coefficients"] == "winter"
    assert doc["lowpass_hz"] == 6.0 and doc["pelvis"] == "moving" and doc["side"] == "right"
    stance = doc["phases"]["stance"]
    assert stance["peak_abs_torque_nm"]["knee_flexion"] == pytest.approx(np.abs(result.tau[result.stance, 3]).max())
    assert set(doc["phases"]) == {"trial", "stance", "swing"}
    assert doc["normative"]["cycles"] == [pytest.approx([0.1, 1.1], abs=0.011), pytest.approx([1.1, 2.1], abs=0.011)]
    assert all(len(v) == 2 for v in doc["normative"]["share_within_1sd"].values())
    assert doc["drives"]["actuators"] == "default"
    assert all((tmp_path / "out" / f).stat().st_size > 10_000 for f in ("moments.png", "drives.png"))


def test_without_drives_and_without_a_full_cycle(leg, tmp_path):
    ik, grf = walk(tmp_path, n=111, cycle=3.0)  # one heel strike only: the figure falls back to time
    t = np.linspace(0.0, 2.2, 111)
    result = trial_moments(leg, ik, grf, HIP)
    assert result.t.size == t.size
    names = {p.name for p in write_moments(result, tmp_path / "o", leg)}
    assert names == {"moments.csv", "moments.sto", "moments.json", "moments.png"}
    doc = json.loads((tmp_path / "o" / "moments.json").read_text())
    assert doc["normative"]["cycles"] == [] and "drives" not in doc
