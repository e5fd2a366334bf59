"""Trajectory files per the conventions, derivative estimation and resampling."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from exo_pin.errors import TrajectoryFileError
from exo_pin.motion.files import read_csv, write_csv
from exo_pin.motion.movements import gait_motion, paper_motion
from exo_pin.motion.spec import reference_from_spec
from exo_pin.motion.trajectory import Trajectory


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


# --- trajectory specs (exo_pin.motion.spec), as `exo-pin track --trajectory` takes them ---------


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


# --- references outside the range of motion (exo-pin track --limits) ---------------------------

from exo_pin.motion.limits import CLIP_MARGIN_RAD, LIMIT_MARGIN_RAD, LIMIT_MODES, apply_limits, clip_to_limits, limit_excess  # noqa: E402  # noqa: E402
from exo_pin.resources import JOINT_NAMES, rom_limits  # noqa: E402

LO, HI = rom_limits()
M = CLIP_MARGIN_RAD


def swing(past_deg: float, rate_hz: float = 2000.0, period_s: float = 2.0, fraction: float = 1.0) -> Trajectory:
    """Every joint swung sinusoidally about mid-range, ``past_deg`` beyond both its limits (analytic derivatives);
    ``fraction`` scales the swing of the range (``past_deg`` 0): under 1, inside."""
    t = np.arange(int(round(period_s * rate_hz)) + 1) / rate_hz
    w = 2 * math.pi / period_s
    amp = fraction * (HI - LO) / 2 + math.radians(past_deg)
    s, c = np.sin(w * t)[:, None], np.cos(w * t)[:, None]
    return Trajectory(t, (LO + HI) / 2 + amp * s, amp * w * c, -amp * w * w * s, name="swing")


@pytest.mark.parametrize("past_deg", [14.0, 40.0, math.degrees(100.0)])
def test_clip_stays_inside_the_limits(past_deg):
    tr = swing(past_deg)
    with np.errstate(over="raise", invalid="raise", divide="raise"):  # 100 rad out: saturated, no overflow
        out, report = clip_to_limits(tr, LO, HI)
    assert np.all(out.q >= LO) and np.all(out.q <= HI)
    assert np.all(np.isfinite(out.qd)) and np.all(np.isfinite(out.qdd))
    assert (out.q.max(axis=0) > HI - 1e-6).all() and (out.q.min(axis=0) < LO + 1e-6).all()  # saturated at the limits
    assert set(report["joints"]) == {f"q{j}" for j in range(1, 8)} and report["margin_deg"] == pytest.approx(2.0)
    for j in range(7):
        entry = report["joints"][f"q{j + 1}"]
        assert entry["max_cut_deg"] == math.degrees(np.abs(tr.q[:, j] - out.q[:, j]).max())
        assert entry["max_cut_deg"] == pytest.approx(past_deg, abs=1e-3)
        assert entry["max_excess_deg"] == pytest.approx(past_deg) and entry["limit"] == "both"
        changed = out.q[:, j] != tr.q[:, j]
        assert entry["samples"] == changed.sum() and entry["fraction"] == pytest.approx(changed.mean())
        assert entry["duration_s"] == pytest.approx(changed.sum() / 2000.0, abs=1e-3)


def test_clip_is_the_identity_inside():
    inner = swing(0.0, fraction=1 - 2.05 * M / (HI - LO).min())  # within [lo + m, hi - m]
    assert np.all(inner.q > LO + M) and np.all(inner.q < HI - M)
    out, report = clip_to_limits(inner, LO, HI)
    assert report["joints"] == {}
    for key in ("t", "q", "qd", "qdd"):
        assert np.array_equal(getattr(out, key), getattr(inner, key))  # bit for bit
    # a side that reaches its limit without passing it is left as it is: Fig 10's movements end at the limits
    tr = paper_motion("simultaneous", 100.0, 200.0)
    out, report = clip_to_limits(tr, LO, HI)
    assert report["joints"] == {} and np.array_equal(out.q, tr.q) and np.array_equal(out.qdd, tr.qdd)
    # and where the reference passes a limit, the samples well inside are untouched
    tr = swing(14.0)
    out, _ = clip_to_limits(tr, LO, HI)
    well_inside = (tr.q >= LO + M) & (tr.q <= HI - M)
    assert well_inside.mean() > 0.5
    for key in ("q", "qd", "qdd"):
        assert np.array_equal(getattr(out, key)[well_inside], getattr(tr, key)[well_inside])


def ramp(rate_hz: float = 20000.0) -> Trajectory:
    """Every joint at constant speed from 1 rad below its range to 1 rad above it in one second."""
    t = np.arange(int(rate_hz) + 1) / rate_hz
    span = HI - LO + 2.0
    return Trajectory(t, LO - 1.0 + np.outer(t, span), np.tile(span, (t.size, 1)), np.zeros((t.size, 7)))


def test_clip_is_monotone_and_smooth_where_it_begins():
    tr = ramp()
    out, _ = clip_to_limits(tr, LO, HI)
    dt = tr.t[1] - tr.t[0]
    assert np.all(np.diff(out.q, axis=0) >= 0) and np.all(out.qd >= 0)  # order kept: monotone
    rising = (out.q > LO + 1e-6) & (out.q < HI - 1e-6)  # strictly increasing where not saturated (in floating point)
    assert np.all(np.diff(out.q, axis=0)[rising[1:] & rising[:-1]] > 0)
    # C^1: no jump in qd anywhere, the transition included (each step bounded by the largest qdd)
    assert np.all(np.abs(np.diff(out.qd, axis=0)) <= 1.05 * np.abs(out.qdd).max(axis=0) * dt)
    # C^2: the acceleration starts from zero where the bend begins (curvature 0 at the band's edge)
    for j in range(7):
        first = np.flatnonzero(tr.q[:, j] > HI[j] - M)[0]
        assert out.qd[first - 1, j] == tr.qd[first - 1, j] and out.qdd[first - 1, j] == 0.0
        assert abs(out.qdd[first, j]) < 0.01 * np.abs(out.qdd[:, j]).max()
        assert out.qd[first, j] == pytest.approx(tr.qd[first, j], rel=1e-3)


def test_clip_derivatives_are_those_of_its_positions():
    tr = swing(14.0, rate_hz=20000.0)
    out, _ = clip_to_limits(tr, LO, HI)
    inner = slice(2, -2)
    qd_fd = np.gradient(out.q, out.t, axis=0)
    qdd_fd = np.gradient(out.qd, out.t, axis=0)
    assert np.abs(qd_fd - out.qd)[inner].max() < 1e-4 * np.abs(out.qd).max()
    assert np.abs(qdd_fd - out.qdd)[inner].max() < 1e-2 * np.abs(out.qdd).max()  # without f''(q) qd^2: ~95 %
    assert np.abs(out.qdd).max() > 2 * np.abs(tr.qdd).max()  # the bend's own acceleration, which the check sees


def test_clip_refuses_a_margin_that_does_not_fit():
    tr = swing(14.0, rate_hz=100.0)
    for bad in (0.0, -0.1, math.inf, math.radians(26.0)):  # knee rotation's range is 60 deg
        with pytest.raises(ValueError, match="margin_rad"):
            clip_to_limits(tr, LO, HI, margin_rad=bad)
    out, report = clip_to_limits(tr, LO, HI, margin_rad=math.radians(10.0))
    assert np.all(out.q <= HI) and report["margin_deg"] == pytest.approx(10.0)


def test_limit_excess_and_apply_limits():
    tr = swing(14.0)
    excess = limit_excess(tr, LO, HI)
    assert set(excess) == {f"q{j}" for j in range(1, 8)}
    outside = (tr.q < LO) | (tr.q > HI)
    for j in range(7):
        assert excess[f"q{j + 1}"]["max_excess_deg"] == pytest.approx(14.0)
        assert excess[f"q{j + 1}"]["samples"] == outside[:, j].sum()
    assert limit_excess(paper_motion("sequential", 100.0, 100.0), LO, HI) == {}
    assert LIMIT_MODES[0] == "refuse"
    same, report = apply_limits(tr, "warn")
    assert same is tr and report["mode"] == "warn" and report["joints"]["q6"]["name"] == JOINT_NAMES[5]
    assert report["joints"]["q6"]["upper_deg"] == pytest.approx(20.0)
    clipped, report = apply_limits(tr, "clip")
    assert np.array_equal(clipped.q, clip_to_limits(tr, LO, HI)[0].q) and report["margin_deg"] == pytest.approx(2.0)
    assert report["joints"]["q4"]["name"] == "knee_flexion" and report["joints"]["q4"]["max_cut_deg"] > 13.9
    assert apply_limits(tr, "refuse")[0] is tr
    with pytest.raises(ValueError, match="limits: expected one of refuse, clip, warn"):
        apply_limits(tr, "bogus")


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
