"""Trajectory files per the conventions (exo_pin.motion.files): reading, writing, derived derivatives,
malformed files refused by row and column, and the range-of-motion check on reading."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from exo_pin.errors import TrajectoryFileError
from exo_pin.motion.files import read_csv, write_csv
from exo_pin.motion.limits import LIMIT_MARGIN_RAD
from exo_pin.motion.movements import paper_motion, random_motion
from exo_pin.motion.spec import reference_from_spec
from exo_pin.motion.trajectory import Trajectory

from .test_limits import swing


def test_round_trip_with_derivatives(tmp_path):
    tr = paper_motion("simultaneous", 80.0, 200.0)
    back = read_csv(write_csv(tr, tmp_path / "m.csv"))
    for key in ("t", "q", "qd", "qdd"):
        np.testing.assert_array_equal(getattr(back, key), getattr(tr, key))


def test_positions_only_derivatives_from_smoothing_spline(tmp_path):
    """A gait motion recorded at 100 Hz, positions only: derived qd, qdd near the analytic ones."""
    tr = random_motion(2, 4.0, rate_hz=100.0)
    back = read_csv(write_csv(tr, tmp_path / "p.csv", derivatives=False))
    inner = slice(10, -10)  # away from the ends, where any spline loses support
    assert np.abs(back.qd[inner] - tr.qd[inner]).max() < 0.01 * np.abs(tr.qd).max()
    assert np.abs(back.qdd[inner] - tr.qdd[inner]).max() < 0.05 * np.abs(tr.qdd).max()


def test_noisy_recording_is_smoothed(tmp_path):
    tr = random_motion(5, 4.0, rate_hz=200.0)
    rng = np.random.default_rng(0)
    noisy = Trajectory(tr.t, tr.q + rng.normal(0, math.radians(0.2), tr.q.shape), tr.qd, tr.qdd)
    back = read_csv(write_csv(noisy, tmp_path / "n.csv", derivatives=False))
    fd = np.gradient(noisy.q, noisy.t, axis=0)
    inner = slice(20, -20)
    err_spline = np.sqrt(np.mean((back.qd[inner] - tr.qd[inner]) ** 2))
    err_fd = np.sqrt(np.mean((fd[inner] - tr.qd[inner]) ** 2))
    assert err_spline < err_fd / 3


def test_extra_columns_are_ignored_and_nonuniform_time_is_fine(tmp_path):
    t = np.sort(np.random.default_rng(1).uniform(0, 2, 60))
    q = 0.1 * np.sin(np.outer(t, np.arange(1, 8)))
    path = tmp_path / "x.csv"
    header = "note,t," + ",".join(f"q{j}" for j in range(1, 8))
    np.savetxt(path, np.column_stack([np.zeros_like(t), t, q]), delimiter=",", header=header, comments="")
    tr = read_csv(path)
    np.testing.assert_array_equal(tr.t, t)
    np.testing.assert_allclose(tr.qd[20:40, 0], 0.1 * np.cos(t[20:40]), atol=0.01)


def write_rows(path, header, rows):
    path.write_text(header + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n")
    return path


HEADER = "t," + ",".join(f"q{j}" for j in range(1, 8))
GOOD = [[0.1 * i] + [0.0] * 7 for i in range(6)]


@pytest.mark.parametrize(
    ("header", "rows", "pattern"),
    [
        ("t,q1,q2,q3,q4,q5,q6", GOOD, r"row 1 \(header\): missing column\(s\) q7"),
        (HEADER, GOOD[:3] + [[0.3, 0, "nan", 0, 0, 0, 0, 0]] + GOOD[4:], r"row 5, column q2: nan is not finite"),
        (HEADER, GOOD[:3] + [[0.2] + [0.0] * 7] + GOOD[4:], r"row 5, column t: time 0.2 does not increase"),
        (HEADER, GOOD[:2] + [[0.2, 0, 0, 0, 3.5, 0, 0, 0]] + GOOD[3:],
         r"row 4, column q4: 3.5 rad is far outside the joint limits"),
        (HEADER, GOOD[:1] + [[0.1, 0, 0, "abc", 0, 0, 0, 0]] + GOOD[2:], r"row 3, column q3: not a number: 'abc'"),
        (HEADER, GOOD[:2], r"needs at least 6 samples \(velocities or accelerations are derived"),
    ],
)
def test_malformed_files_are_refused(tmp_path, header, rows, pattern):
    path = write_rows(tmp_path / "bad.csv", header, rows)
    with pytest.raises(TrajectoryFileError, match=pattern) as info:
        read_csv(path)
    assert str(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(TrajectoryFileError, match="cannot read"):
        read_csv(tmp_path / "none.csv")


def test_trajectory_does_not_import_motions(tmp_path):
    """trajectory sits below motions (motions builds Trajectory objects): no import back, lazy or not."""
    code = ("import sys, exo_pin.motion.files as t; t.read_csv(sys.argv[1]); "
            "assert 'exo_pin.motion.movements' not in sys.modules, 'exo_pin.motion.movements imported'")
    path = write_rows(tmp_path / "ok.csv", HEADER, GOOD)
    res = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_reading_a_file_far_outside_only_where_asked(tmp_path):
    tr = swing(14.0, rate_hz=100.0)
    path = write_csv(tr, tmp_path / "far.csv")
    assert math.radians(14.0) > LIMIT_MARGIN_RAD
    with pytest.raises(TrajectoryFileError, match=r"far.csv: row \d+, column q\d: .* far outside the joint limits"):
        read_csv(path)
    with pytest.raises(TrajectoryFileError, match="far outside"):
        reference_from_spec(str(path))
    np.testing.assert_array_equal(read_csv(path, limits_margin_rad=None).q, tr.q)
    np.testing.assert_array_equal(reference_from_spec(str(path), check_limits=False).q, tr.q)
    read_csv(path, limits_margin_rad=math.radians(15.0))  # a wider margin: accepted
    near = write_csv(swing(5.0, rate_hz=100.0), tmp_path / "near.csv")
    read_csv(near)  # within 10 deg: accepted, as before
    bad = write_rows(tmp_path / "nan.csv", HEADER, GOOD[:3] + [[0.3, 0, "nan", 0, 0, 0, 0, 0]] + GOOD[4:])
    with pytest.raises(TrajectoryFileError, match="nan is not finite"):
        read_csv(bad, limits_margin_rad=None)  # non-finite data is refused whatever the limits


def positions_csv(path, t, q):
    np.savetxt(path, np.column_stack([t, q]), delimiter=",", header="t," + ",".join(f"q{j}" for j in range(1, 8)),
               comments="", fmt="%.17g")
    return path


def test_a_file_no_smooth_curve_follows_is_told_what_is_wrong_with_it(tmp_path):
    from exo_pin.errors import DerivativeCheckError

    t = np.arange(101) / 100.0
    q = np.zeros((101, 7))
    q[50:, 1] = 0.5  # a step of 28.6 deg between two samples
    with pytest.raises(DerivativeCheckError, match=r"step.csv: column q2: a step: it jumps by 28.6 deg between rows 51 "
                                                   r"and 52 \(2.86e\+03 deg/s\), 100 % of its motion in one sample, which "
                                                   r"no smooth curve through the samples follows") as err:
        read_csv(positions_csv(tmp_path / "step.csv", t, q), progress=False)
    assert "please report" not in str(err.value) and err.value.column == "q2"
    t = np.arange(201) / 1000.0  # a 2 Hz movement with an 80 Hz, 3 deg oscillation on it
    q = np.zeros((201, 7))
    q[:, 1] = 0.3 * np.sin(2 * np.pi * 2 * t) + 0.05 * np.sin(2 * np.pi * 80 * t)
    with pytest.raises(DerivativeCheckError, match=r"column q2: the samples change faster than a joint moves: .* "
                                                   r"\(jitter, steps or an oscillation faster than 100 Hz; the largest "
                                                   r"step: 1.64 deg between rows 14 and 15 .*\); smooth or resample") as err:
        read_csv(positions_csv(tmp_path / "fast.csv", t, q), progress=False)
    assert "please report" not in str(err.value)


def zigzag(rate_hz, column, amp_deg=143.0, duration_s=1.0, on=None):
    """Samples whose ``column`` alternates +-amp_deg every sample (on ``on``'s positions, else on zeros)."""
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    q = np.zeros((t.size, 7)) if on is None else on.copy()
    q[:, column] += math.radians(amp_deg) * (-1.0) ** np.arange(t.size)
    return t, q


def test_a_zigzag_is_refused_not_smoothed_to_zero(tmp_path):
    """Issue 33: a joint at +-143 deg every sample read as a joint near 0 (its third differences took it for
    noise, and the derivative check then asks no more of it than a still joint). Refused, naming the column,
    the rows that depart most and by how much."""
    t, q = zigzag(100.0, 3)
    path = positions_csv(tmp_path / "zigzag.csv", t, q)
    with pytest.raises(TrajectoryFileError, match=r"zigzag.csv: column q4: no smooth curve follows the samples: the "
                                                  r"curve read from them departs from them by 1\d\d deg at row \d+, "
                                                  r"1\d\d deg at row \d+, 1\d\d deg at row \d+ \(measurement noise: "
                                                  r"under 15 deg\): the samples alternate faster than a joint moves") as err:
        read_csv(path, limits_margin_rad=None, progress=False)
    assert err.value.column == "q4" and err.value.file == str(path) and 2 <= err.value.row <= t.size + 1
    assert "\n" not in str(err.value) and "please report" not in str(err.value)


@pytest.mark.parametrize("rate", [30.0, 100.0, 1000.0])
@pytest.mark.parametrize("column", [0, 1, 5])
def test_samples_no_smooth_curve_follows_are_refused_at_any_rate_in_any_column(tmp_path, rate, column):
    """The rule is the curve's departure from the samples, not this one file: a 30 deg zigzag on a walking
    motion, at 30 Hz to 1 kHz, in any column, is refused naming that column."""
    from exo_pin.motion.walking import walking_motion

    walk = walking_motion("slow", 2.0, rate)
    t, q = zigzag(rate, column, amp_deg=30.0, duration_s=2.0, on=walk.q)
    with pytest.raises(TrajectoryFileError, match=rf"z.csv: column q{column + 1}: .*faster than a joint moves") as err:
        read_csv(positions_csv(tmp_path / "z.csv", t, q), limits_margin_rad=None, progress=False)
    assert err.value.column == f"q{column + 1}"


def test_the_departure_check_names_the_rows_that_depart_most():
    from exo_pin.motion.files import MAX_DEPARTURE_DEG, check_departure

    q = np.zeros((50, 7))
    fit = q.copy()
    fit[:, 6] = math.radians(0.9 * MAX_DEPARTURE_DEG)  # within the bound: accepted
    check_departure(q, fit, "f.csv")
    fit[[10, 20, 30], 2] = np.radians([20.0, -40.0, 30.0])  # one-off departures (a spike each), not alternating
    with pytest.raises(TrajectoryFileError, match=r"^f.csv: column q3: .* by 40 deg at row 22, 30 deg at row 32, 20 deg "
                                                  r"at row 12 \(measurement noise: under 15 deg\): the samples change "
                                                  r"faster than a joint moves \(a spike, a step") as err:
        check_departure(q, fit, "f.csv")
    assert (err.value.row, err.value.column) == (22, "q3")
    with pytest.raises(TrajectoryFileError, match=r"column hip_flexion_r \(hip_flexion\): .* 40 deg at frame 120"):
        check_departure(q, fit, "f.c3d", columns=["a", "b", "hip_flexion_r (hip_flexion)", "d", "e", "f", "g"],
                        rows=np.arange(50) + 100, row_word="frame")


@pytest.mark.parametrize(("rate", "n"), [(1e6, 6), (1e6, 2000), (100.0, 9)])
def test_a_file_too_short_for_a_movement_is_refused_before_anything_is_derived(tmp_path, rate, n):
    from exo_pin.motion import files

    t = np.arange(n) / rate
    q = np.outer(np.sin(2 * np.pi * t * rate / n), np.full(7, 0.2))
    called = []
    real = files.derive
    try:
        files.derive = lambda *a, **k: called.append(1) or real(*a, **k)
        with pytest.raises(TrajectoryFileError, match=rf"short.csv: lasts {t[-1]:.3g} s \({n} samples\); a movement "
                                                      r"takes at least 0.1 s$"):
            read_csv(positions_csv(tmp_path / "short.csv", t, q))
    finally:
        files.derive = real
    assert not called


def test_given_velocities_or_accelerations_must_be_the_positions_derivatives(tmp_path):
    from exo_pin.errors import DerivativeCheckError

    tr = paper_motion("simultaneous", 100.0, 100.0)
    for key, column, words in [("qd", "qd2", "velocities are not its angles'"),
                               ("qdd", "qdd2", "accelerations are not its velocities'")]:
        wrong = {k: getattr(tr, k).copy() for k in ("q", "qd", "qdd")}
        wrong[key][:, 1] = 1e153  # another unit, or garbage; clipped, its acceleration would overflow
        path = write_csv(Trajectory(tr.t, wrong["q"], wrong["qd"], wrong["qdd"]), tmp_path / f"{key}.csv")
        with pytest.raises(DerivativeCheckError, match=rf"column {column}: the file's {words} derivative") as err:
            read_csv(path, limits_margin_rad=None)
        assert err.value.column == column


def test_csv_rows_are_the_files_lines_and_extra_columns_may_hold_anything(tmp_path):
    tr = paper_motion("simultaneous", 100.0, 100.0)
    path = write_csv(tr, tmp_path / "m.csv", derivatives=False)
    lines = path.read_text().splitlines()
    lines[0] += ",note"
    lines[1:] = [f'{x},"a, b"' for x in lines[1:]]
    lines.insert(11, "")  # a blank line after the 10th sample
    path.write_text("\n".join(lines) + "\n")
    np.testing.assert_allclose(read_csv(path).q, read_csv(write_csv(tr, tmp_path / "p.csv", derivatives=False)).q)
    cells = lines[40].split(",")
    cells[3] = "nan"
    lines[40] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(TrajectoryFileError, match=r"m.csv: row 41, column q3: nan is not finite") as err:
        read_csv(path)
    assert err.value.row == 41
    cells[3] = "x" * 10_000
    lines[40] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(TrajectoryFileError, match=r"row 41, column q3: not a number: 'xxx") as err:
        read_csv(path)
    assert len(str(err.value)) < 200


def test_a_constant_column_far_from_zero_is_not_moving_by_its_rounding():
    """A joint held at 1e10 rad: its spline moves at 1e-4 rad/s by rounding alone (64 ulps a step is the
    floor); it is a question for the limits (``--limits``), not refused as "faster than a joint moves"."""
    from exo_pin.errors import DerivativeCheckError
    from exo_pin.motion.files import check_derivatives

    t = np.arange(0.0, 1.0001, 0.01)
    q = np.zeros((t.size, 7))
    q[:, 3] = 1e10
    qd = np.zeros_like(q)
    qd[:, 3] = 2e-4 * np.sin(t * 40)  # what rounding of 1e10 leaves in a derived velocity
    report = check_derivatives(t, q, qd)
    assert not report["q4"]["moving"]
    qd[:, 3] = 1.0  # a real velocity on a still column is still refused
    with pytest.raises(DerivativeCheckError):
        check_derivatives(t, q, qd)
