"""Trajectory files per the conventions, derivative estimation and resampling."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from exo_pin.motions import gait_motion, paper_motion
from exo_pin.references import reference_from_spec
from exo_pin.trajectory import Trajectory, TrajectoryFileError, read_csv, write_csv


def test_round_trip_with_derivatives(tmp_path):
    tr = paper_motion("simultaneous", 80.0, 200.0)
    back = read_csv(write_csv(tr, tmp_path / "m.csv"))
    for key in ("t", "q", "qd", "qdd"):
        np.testing.assert_array_equal(getattr(back, key), getattr(tr, key))


def test_positions_only_derivatives_from_smoothing_spline(tmp_path):
    """A gait motion recorded at 100 Hz, positions only: derived qd, qdd near the analytic ones."""
    tr = gait_motion(2, 4.0, rate_hz=100.0)
    back = read_csv(write_csv(tr, tmp_path / "p.csv", derivatives=False))
    inner = slice(10, -10)  # away from the ends, where any spline loses support
    assert np.abs(back.qd[inner] - tr.qd[inner]).max() < 0.01 * np.abs(tr.qd).max()
    assert np.abs(back.qdd[inner] - tr.qdd[inner]).max() < 0.05 * np.abs(tr.qdd).max()


def test_noisy_recording_is_smoothed(tmp_path):
    tr = gait_motion(5, 4.0, rate_hz=200.0)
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


def test_resample_is_exact_at_samples_and_for_quintics():
    t = np.linspace(0, 1, 11)
    c = np.array([0.1, -0.3, 0.5, 0.2, -0.4, 0.3])
    poly = np.polynomial.Polynomial(c)
    q = np.tile(poly(t)[:, None], (1, 7))
    tr = Trajectory(t, q, np.tile(poly.deriv(1)(t)[:, None], (1, 7)), np.tile(poly.deriv(2)(t)[:, None], (1, 7)))
    fine = tr.resample(1000.0)
    np.testing.assert_allclose(fine.q[:, 0], poly(fine.t), atol=1e-12)
    np.testing.assert_allclose(fine.qdd[:, 0], poly.deriv(2)(fine.t), atol=1e-9)
    np.testing.assert_allclose(fine.q[::100], tr.q, atol=1e-12)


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
        (HEADER, GOOD[:2], r"needs at least 5 samples \(velocities or accelerations are derived"),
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
    code = ("import sys, exo_pin.trajectory as t; t.read_csv(sys.argv[1]); "
            "assert 'exo_pin.motions' not in sys.modules, 'exo_pin.motions imported'")
    path = write_rows(tmp_path / "ok.csv", HEADER, GOOD)
    res = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


# --- trajectory specs (exo_pin.references), as `exo-pin track --trajectory` takes them ---------


def test_spec_paper_and_gait_motions():
    tr = reference_from_spec("paper:sequential:50", 500.0)
    np.testing.assert_array_equal(tr.q, paper_motion("sequential", 50.0, 500.0).q)
    assert tr.t[1] == pytest.approx(1 / 500.0)
    np.testing.assert_array_equal(reference_from_spec("gait:3:1.5", 200.0).q, gait_motion(3, 1.5, 200.0).q)
    assert reference_from_spec("gait:3", 100.0).duration == pytest.approx(gait_motion(3, rate_hz=100.0).duration)


def test_spec_csv_file(tmp_path):
    path = write_csv(paper_motion("simultaneous", 80.0, 200.0), tmp_path / "m.csv")
    tr = reference_from_spec(str(path), 1000.0)  # a file keeps its own samples
    np.testing.assert_array_equal(tr.q, read_csv(path).q)
    assert tr.name == "m"


@pytest.mark.parametrize(("spec", "pattern"), [
    ("paper:sequential", r"--trajectory: expected paper:MODE:SPEED_DEG_S, got 'paper:sequential'"),
    ("paper:sequential:fast", r"--trajectory: bad speed in 'paper:sequential:fast'"),
    ("paper:zigzag:10", r"--trajectory: unknown mode 'zigzag' in 'paper:zigzag:10'; expected sequential or simultaneous"),
    ("paper:sequential:-1", r"--trajectory: the speed in 'paper:sequential:-1' must be a positive finite number"),
    ("paper:sequential:inf", r"--trajectory: the speed in 'paper:sequential:inf' must be a positive"),
    ("gait:x", r"--trajectory: expected gait:SEED\[:SECONDS\], got 'gait:x'"),
    ("gait:", r"--trajectory: expected gait:SEED"),
    ("gait:0:0.2:9", r"--trajectory: expected gait:SEED\[:SECONDS\], got 'gait:0:0.2:9'"),
    ("gait:-1", r"--trajectory: the seed in 'gait:-1' must be a whole number >= 0"),
    ("gait:1:0", r"--trajectory: the duration in 'gait:1:0' must be a positive"),
    ("nope.csv", r"nope.csv: cannot read"),
])
def test_spec_errors_name_the_option(spec, pattern):
    with pytest.raises(ValueError, match=pattern):
        reference_from_spec(spec, 1000.0, what="--trajectory")


def test_cli_load_reference_is_the_library_function():
    from exo_pin.cli import load_reference

    np.testing.assert_array_equal(load_reference("paper:simultaneous:100", 250.0).q,
                                  reference_from_spec("paper:simultaneous:100", 250.0).q)
    with pytest.raises(ValueError, match="^--trajectory: expected paper"):
        load_reference("paper:x", 250.0)
