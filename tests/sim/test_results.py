"""exo_pin.sim.results: SimResult and its run folder, written and read back."""

from __future__ import annotations

import numpy as np
import pytest

import exo_pin
from exo_pin.motion.movements import paper_motion
from exo_pin.sim.results import SimResult
from exo_pin.studies.view import load_run


def test_a_run_folder_reads_back_what_was_written(tmp_path):
    """SimResult.read is the reader of SimResult.write's folder (what `exo-pin view` replays)."""
    from exo_pin.controllers import make_controller
    from exo_pin.motion.trajectory import Trajectory
    from exo_pin.sim.results import SimResult
    from exo_pin.sim.simulator import Plant, simulate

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
    width = len(header.split(","))
    for text, needle in ((header + "\n", "holds no samples"),
                         (header.replace("q_ref3", "x") + "\n0" + ",0" * (width - 1) + "\n", "missing column q_ref3"),
                         (header + "\nabc\n", "line 2 holds 1 values; the header \\(line 1\\) names"),
                         (header + "\n0" + ",0" * (width - 2) + "\n", "line 2 holds 35 values")):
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


def _written(tmp_path, t0: float = 0.0, n: int = 40):
    """A run folder of ``n`` samples starting at ``t0`` (written by SimResult.write), and its result."""
    z = np.zeros((n, 7))
    q = np.tile(np.linspace(0.0, 0.3, n)[:, None], (1, 7))
    t = t0 + np.arange(n) / 1000.0
    res = SimResult("pd", "implicit", 1000.0, t, q, z, z, q, z, z, None, None, z, np.ones(n), False, "completed",
                    subject={"height_m": 1.75, "mass_kg": 70.0})
    res.write(tmp_path / "r")
    return tmp_path / "r", res


def test_unix_epoch_times_are_written_and_read_back_exactly(tmp_path):
    """`t` at full precision: 1.7e9 s with millisecond steps reads back bit for bit (``%.10g`` made them all equal)."""
    run, res = _written(tmp_path, t0=1_700_000_000.123)
    t, q, q_ref, _ = SimResult.read(run)
    assert np.array_equal(t, res.t) and np.all(np.diff(t) > 0)
    np.testing.assert_allclose(q, res.q, rtol=1e-9)
    first = (run / "timeseries.csv").read_text().splitlines()[1].split(",")[0]
    assert float(first) == res.t[0] and len(first) > 12


def _plant(ts, line: int, column: int, value: str) -> None:
    """Put ``value`` into the file's ``line`` (1-based, the header is line 1) at ``column`` (0-based)."""
    lines = ts.read_text().splitlines()
    cells = lines[line - 1].split(",")
    cells[column] = value
    lines[line - 1] = ",".join(cells)
    ts.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("value, needle", [("abc", "line 7, column 9: 'abc' is not a number"),
                                           ("nan", "line 7 holds values that are not finite"),
                                           ("inf", "line 7 holds values that are not finite")])
def test_a_bad_row_is_named_by_its_line_in_the_file(tmp_path, value, needle):
    run, _ = _written(tmp_path)
    ts = run / "timeseries.csv"
    _plant(ts, 7, 8, value)  # column 9 of line 7: q1 of the sixth sample
    with pytest.raises(ValueError, match=needle):
        SimResult.read(run)
    text = ts.read_text().splitlines()  # a blank line above it: the count is still the file's lines
    ts.write_text("\n".join(text[:3] + [""] + text[3:]) + "\n")
    with pytest.raises(ValueError, match=needle.replace("line 7", "line 8")):
        SimResult.read(run)


def test_times_that_do_not_increase_are_named_by_their_line(tmp_path):
    run, _ = _written(tmp_path)
    _plant(run / "timeseries.csv", 12, 0, "0")
    with pytest.raises(ValueError, match=r"strictly increasing times \(line 12\)"):
        SimResult.read(run)


@pytest.mark.parametrize("text, needle", [("[" * 100_000 + "]" * 100_000, "nested deeper than Python can parse"),
                                          ("[]", "expected an object at the top level")])
def test_a_metrics_file_nested_deep_or_of_another_shape_is_refused(tmp_path, text, needle):
    run, _ = _written(tmp_path)
    (run / "metrics.json").write_text(text)
    with pytest.raises(ValueError, match=needle):
        SimResult.read(run)


def test_a_run_inside_a_folder_being_replaced_is_refused(tmp_path):
    from exo_pin.util.writing import INCOMPLETE

    run, _ = _written(tmp_path)
    nested = tmp_path / "cmp" / "runs" / "walking_slow" / "pd"
    nested.parent.mkdir(parents=True)
    run.rename(nested)
    assert SimResult.read(nested)[0].size == 40
    (tmp_path / "cmp" / INCOMPLETE).write_text("1\n")
    with pytest.raises(ValueError, match="was being written when its process stopped"):
        SimResult.read(nested)


def test_a_fifo_in_a_run_folder_is_refused_not_waited_on(tmp_path):
    import os

    run, _ = _written(tmp_path)
    (run / "metrics.json").unlink()
    os.mkfifo(run / "metrics.json")
    with pytest.raises(ValueError, match="is a FIFO"):
        SimResult.read(run)


def test_a_run_into_the_drives_envelope_says_how_long_and_by_how_much():
    """A command beyond the drive's peak (or the torque limit) on one joint: the time at the limit and the largest
    shortfall; zeros where nothing limits the torque."""
    import exo_pin
    from exo_pin.motion.trajectory import Trajectory
    from exo_pin.sampling import Sampling
    from exo_pin.sim.plant import Plant
    from exo_pin.sim.simulator import simulate
    from tests.stance.test_load import Constant

    leg = exo_pin.load_subject(geometry=False, actuators="default")
    t = np.linspace(0.0, 0.2, 201)
    ref = Trajectory(t, np.zeros((201, 7)), np.zeros((201, 7)), np.zeros((201, 7)))
    tau = np.zeros(7)
    tau[3] = 500.0
    run = simulate(Constant(tau), Plant(leg), ref, Sampling(1000.0), runaway_error_rad=100.0)
    m = run.metrics()
    peak = leg.actuators.peak_torque[3]
    assert m["saturated_s"][3] == pytest.approx(run.t.size / 1000.0) and m["saturated_s"][0] == 0.0
    assert m["unmet_torque_nm"][3] >= 500.0 - peak - 1e-9 and m["unmet_torque_nm"][0] == 0.0
    ideal = exo_pin.load_subject(geometry=False)  # the paper's ideal torque sources: never short (the contract's 7 zeros)
    free = simulate(Constant(tau), Plant(ideal), ref, Sampling(1000.0), runaway_error_rad=100.0).metrics()
    assert free["saturated_s"] == [0.0] * 7 and free["unmet_torque_nm"] == [0.0] * 7
    capped = simulate(Constant(tau), Plant(ideal, torque_limit=200.0), ref, Sampling(1000.0, scheme="zoh"),
                      runaway_error_rad=100.0).metrics()  # --torque-limits saturates too
    assert capped["saturated_s"][3] == pytest.approx(run.t.size / 1000.0) and capped["unmet_torque_nm"][3] == 300.0
