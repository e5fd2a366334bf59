"""exo_pin.results: SimResult and its run folder, written and read back."""

from __future__ import annotations

import numpy as np
import pytest

import exo_pin
from exo_pin.motion.movements import paper_motion
from exo_pin.results import SimResult
from exo_pin.view import load_run


def test_a_run_folder_reads_back_what_was_written(tmp_path):
    """SimResult.read is the reader of SimResult.write's folder (what `exo-pin view` replays)."""
    from exo_pin.controllers import make_controller
    from exo_pin.motion.trajectory import Trajectory
    from exo_pin.results import SimResult
    from exo_pin.simulate import Plant, simulate

    robot = exo_pin.load_subject(geometry=False)
    full = paper_motion("simultaneous", 100.0, 1000.0)
    res = simulate(make_controller("pd", robot), Plant(robot), Trajectory(full.t[:50], full.q[:50], full.qd[:50],
                                                                          full.qdd[:50]))
    res.write(tmp_path / "r")
    t, q, q_ref, subject = SimResult.read(tmp_path / "r")
    for got, want in ((t, res.t), (q, res.q), (q_ref, res.q_ref)):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    assert subject == res.metrics()["subject"] and subject["mass_kg"] == pytest.approx(170 * 0.45359237)
    assert all(np.array_equal(a, b) for a, b in zip(load_run(tmp_path / "r")[:3], (t, q, q_ref)))
    ts = tmp_path / "r" / "timeseries.csv"
    header = ts.read_text().splitlines()[0]
    for text, needle in ((header + "\n", "holds no samples"), (header.replace("q_ref3", "x") + "\n0" + ",0" * 20 + "\n",
                                                               "missing column q_ref3"),
                         (header + "\nabc\n", "not a table of numbers")):
        ts.write_text(text)
        with pytest.raises(ValueError, match=needle):
            SimResult.read(tmp_path / "r")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no timeseries.csv"):
        SimResult.read(tmp_path / "empty")


def test_metrics_are_the_conventions_numbers_of_the_arrays():
    """max and RMS error per joint in deg, peak torque, the feedback share, from the arrays by hand."""
    n, t = 5, np.linspace(0.0, 0.004, 5)
    q_ref = np.zeros((n, 7))
    q = np.zeros((n, 7))
    q[:, 1] = np.radians([0.0, 1.0, -2.0, 1.0, 0.0])
    tau = np.full((n, 7), 2.0)
    tau_fb = np.full((n, 7), 1.0)
    z = np.zeros((n, 7))
    res = SimResult("pd", "implicit", 1000.0, t, q_ref, z, z, q, z, tau, tau - tau_fb, tau_fb, tau - 0.5, np.ones(n), False,
                    "")
    m = res.metrics()
    assert m["max_abs_error_deg"][1] == pytest.approx(2.0) and m["max_abs_error_deg"][0] == 0.0
    assert m["rms_error_deg"][1] == pytest.approx(np.sqrt(6.0 / 5.0))
    assert m["peak_abs_torque_nm"] == [2.0] * 7
    assert m["feedback_rms_share"] == pytest.approx([0.5] * 7)
    assert m["torque_minus_ideal_max_nm"] == pytest.approx([0.5] * 7) and m["reference_ideal_peak_nm"] == [1.5] * 7
