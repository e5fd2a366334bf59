"""Normative walking: the shipped tables, the Fourier fit, speeds between the classes, the seeded family."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.leg.subject import Subject
from exo_pin.motion.spec import reference_from_spec
from exo_pin.motion.walking import (
    EXTRAPOLATION,
    NOMINAL_LEG_M,
    SPEED_CLASSES,
    TIMING_SHIFT,
    _basis,
    curves_at,
    gait_table,
    leg_length_m,
    normative_motion,
    speed_fraction,
    walking_motion,
)
from exo_pin.util.resources import rom_limits

from .test_trajectory import BAD_RATES

G = 9.81


def test_tables_ship_with_the_package_and_their_licence():
    from exo_pin.motion.walking import _data_dir

    readme = (_data_dir() / "README.md").read_text(encoding="utf-8")
    assert "Schwartz" in readme and "CC BY-SA" in readme
    for name in SPEED_CLASSES:
        tab = gait_table(name)
        assert tab["mean"].shape == (51, 7) and tab["sd"].shape == (51, 7)
        np.testing.assert_array_equal(tab["pct"], np.arange(0, 101, 2))
        assert np.all(tab["mean"][:, 6] == 0) and np.all(tab["sd"][:, 6] == 0)  # q7 is not measured


def test_the_evaluation_only_table_ships_and_stays_out_of_the_family():
    """cgm23_spont: 101 rows at 1 %, its own curves (not the classes' interpolation), the README's stride."""
    from exo_pin.motion.walking import EVALUATION_CLASSES, _data_dir, curves_at, normative_motion

    readme = (_data_dir() / "README.md").read_text(encoding="utf-8")
    assert "cgm23_spont.csv" in readme and "evaluation only" in readme
    tab = gait_table("cgm23_spont")
    assert tab["mean"].shape == (101, 7)
    np.testing.assert_array_equal(tab["pct"], np.arange(0, 101))
    assert np.degrees(tab["mean"][:, 4]).mean() < -10  # tibial rotation about 17 deg external, as the source says
    stride = EVALUATION_CLASSES["cgm23_spont"][1]
    traj = walking_motion("cgm23_spont", duration_s=stride, rate_hz=1000.0)
    idx = np.round(tab["pct"][:-1] / 100 * stride * 1000).astype(int)
    err = np.degrees(np.abs(traj.q[idx] - tab["mean"][:-1]))
    # Ten harmonics on 100 samples: the ankle's fast heel-strike dip is met to 0.74 deg, 0.26 RMS.
    assert err.max() < 0.8 and np.sqrt(np.mean(err ** 2, axis=0)).max() < 0.3, err.max(axis=0)
    assert traj.q[-1] == pytest.approx(traj.q[0], abs=1e-9) and traj.name == "walking_cgm23_spont"
    # The family and the interpolation read only the two training classes: far from this table everywhere.
    for alpha in (0.0, 0.5, 1.0):
        assert abs(np.degrees(curves_at(alpha).mean[4, 0]) - np.degrees(tab["mean"][:, 4]).mean()) > 8
    fam = np.concatenate([normative_motion(s, 1.0, 100.0).q[:, 4] for s in range(20)])
    assert np.degrees(fam).mean() > -8
    with pytest.raises(ExoPinError, match="cgm23_spont"):  # not a speed class to interpolate from
        speed_fraction("cgm23_spont")


@pytest.mark.parametrize("name", list(SPEED_CLASSES))
def test_mean_curve_reproduces_the_table(name):
    """The class's reference is the table, to the fit's accuracy (the 100 % row is the cycle's 0 %)."""
    tab = gait_table(name)
    speed, stride = SPEED_CLASSES[name]
    traj = walking_motion(name, duration_s=stride, rate_hz=1000.0)
    idx = np.round(tab["pct"][:-1] / 100 * stride * 1000).astype(int)
    err = np.degrees(np.abs(traj.q[idx] - tab["mean"][:-1]))
    assert err.max() < 0.5, err.max(axis=0)
    # The stride period is the README's for the nominal leg: the motion repeats after it.
    assert traj.q[-1] == pytest.approx(traj.q[0], abs=1e-9)


def test_walking_is_periodic_smooth_and_consistent():
    """qd and qdd are the derivatives of q (finite differences) and the cycle closes without a step."""
    stride = SPEED_CLASSES["fast"][1]
    traj = walking_motion("fast", duration_s=2 * stride, rate_hz=2000.0)
    dt = traj.t[1] - traj.t[0]
    np.testing.assert_allclose(np.gradient(traj.q, dt, axis=0)[2:-2], traj.qd[2:-2], atol=2e-3)
    np.testing.assert_allclose(np.gradient(traj.qd, dt, axis=0)[2:-2], traj.qdd[2:-2], atol=0.2)
    one = int(round(stride * 2000))
    for a in (traj.q, traj.qd, traj.qdd):
        np.testing.assert_allclose(a[one], a[0], atol=1e-8 * max(1.0, np.abs(a).max()))


def test_gait_speeds_are_walking_speeds():
    """Joint speeds of real walking, 170-420 deg/s at hip and knee flexion: far beyond Table 2's 100."""
    slow, fast = walking_motion("slow"), walking_motion("fast")
    for traj, (lo, hi) in ((slow, (100, 350)), (fast, (180, 450))):
        peak = np.degrees(np.abs(traj.qd).max(axis=0))
        assert lo < peak[1] < hi and lo < peak[3] < hi
    assert np.degrees(np.abs(fast.qd).max(axis=0))[3] > np.degrees(np.abs(slow.qd).max(axis=0))[3]


def test_speed_fraction_interpolates_by_froude_speed():
    assert speed_fraction("slow") == 0.0 and speed_fraction("fast") == 1.0
    assert speed_fraction(SPEED_CLASSES["slow"][0]) == pytest.approx(0.0)
    assert speed_fraction(SPEED_CLASSES["fast"][0]) == pytest.approx(1.0)
    mid = (SPEED_CLASSES["slow"][0] + SPEED_CLASSES["fast"][0]) / 2
    assert speed_fraction(mid) == pytest.approx(0.5)
    # Same Froude number on a longer leg: a higher speed in m/s.
    leg = 1.0
    v = SPEED_CLASSES["fast"][0] * math.sqrt(leg / NOMINAL_LEG_M)
    assert speed_fraction(v, leg) == pytest.approx(1.0)


def test_between_the_classes_the_curves_are_between():
    """At the midpoint every Fourier coefficient, the SD and the stride are the classes' means."""
    lo, hi, mid = curves_at(0.0), curves_at(1.0), curves_at(0.5)
    np.testing.assert_allclose(mid.mean, (lo.mean + hi.mean) / 2)
    assert mid.stride_star == pytest.approx((lo.stride_star + hi.stride_star) / 2)
    mid_speed = (SPEED_CLASSES["slow"][0] + SPEED_CLASSES["fast"][0]) / 2
    traj = walking_motion(mid_speed, duration_s=1.0, rate_hz=500.0)
    ph = _basis(np.array([0.0]))
    np.testing.assert_allclose(traj.q[0], (ph @ mid.mean.T)[0], atol=1e-12)
    # The stride of the interpolated speed lies between the classes' strides.
    period = mid.stride_star * math.sqrt(NOMINAL_LEG_M / G)
    assert SPEED_CLASSES["fast"][1] < period < SPEED_CLASSES["slow"][1]


def test_leg_length_scales_the_stride():
    """walking:slow for a tall subject: the same curves, the stride longer by sqrt(L / L0)."""
    tall = Subject.from_imperial(76.0, 180.0)
    leg = leg_length_m(tall.height_m)
    a = reference_from_spec("walking:slow:3", 1000.0)
    b = reference_from_spec("walking:slow:3", 1000.0, subject=tall)
    stride = SPEED_CLASSES["slow"][1]
    k = int(round(stride * 1000))
    kb = int(round(stride * math.sqrt(leg / NOMINAL_LEG_M) * 1000))
    np.testing.assert_allclose(b.q[kb], a.q[k], atol=2e-3)
    assert not np.allclose(a.q[k // 2], b.q[k // 2], atol=1e-3)


def test_speeds_beyond_the_data_are_refused():
    v_hi = 2.5
    assert speed_fraction(v_hi) > EXTRAPOLATION[1]
    with pytest.raises(ExoPinError, match="outside the speeds the normative data support"):
        walking_motion(v_hi)
    with pytest.raises(ExoPinError, match="class"):
        walking_motion("jogging")


@pytest.mark.parametrize("seed", range(12))
def test_normative_family_ranges(seed):
    """Every member: inside the range of motion, within about a SD band of the interpolated mean, q7 still."""
    traj = normative_motion(seed, duration_s=3.0, rate_hz=500.0)
    lo, hi = rom_limits()
    assert np.all(traj.q >= lo) and np.all(traj.q <= hi)
    assert np.all(traj.q[:, 6] == 0)
    for k in (1, 3):  # hip and knee flexion: walking-range excursions and speeds
        span = np.degrees(np.ptp(traj.q[:, k]))
        assert 20 < span < 90
        assert 80 < np.degrees(np.abs(traj.qd[:, k]).max()) < 700
    ref = gait_table("slow")["mean"], gait_table("fast")["mean"]
    band = np.radians(25.0)  # slow-fast gap extrapolated by a quarter, plus 1.5 SD and a timing shift
    env_lo = np.minimum(*ref).min(axis=0) - band
    env_hi = np.maximum(*ref).max(axis=0) + band
    assert np.all(traj.q.min(axis=0) >= env_lo - 1e-9) and np.all(traj.q.max(axis=0) <= env_hi + 1e-9)


def test_normative_family_is_seeded_periodic_and_varied():
    a, b = normative_motion(7, 3.0, 500.0), normative_motion(7, 3.0, 500.0)
    np.testing.assert_array_equal(a.q, b.q)
    c = normative_motion(8, 3.0, 500.0)
    assert not np.allclose(a.q, c.q)
    # Periodic: the autocorrelation of hip flexion peaks again at one stride (0.8-1.6 s).
    x = a.q[:, 1] - a.q[:, 1].mean()
    ac = np.correlate(x, x, "full")[x.size - 1:]
    lag = (np.argmax(ac[200:]) + 200) / 500.0
    assert 0.8 < lag < 1.6
    # Cadences differ across seeds (+-15 %) and the inter-joint timing shifts stay small.
    assert TIMING_SHIFT <= 0.05


@pytest.mark.parametrize(("spec", "pattern"), [
    ("walking:", r"--trajectory: expected walking:CLASS_OR_SPEED"),
    ("walking:jog", r"--trajectory: expected walking:CLASS_OR_SPEED\[:SECONDS\] with a class"),
    ("walking:slow:0", r"--trajectory: the duration in 'walking:slow:0' must be a positive"),
    ("walking:slow:x", r"--trajectory: expected walking"),
    ("walking:slow:1:2", r"--trajectory: expected walking"),
    ("walking:-1", r"--trajectory: walking: the speed must be a positive number"),
    ("walking:9", r"--trajectory: walking: 9.0 m/s is outside the speeds the normative data support"),
])
def test_walking_spec_errors(spec, pattern):
    with pytest.raises(ExoPinError, match=pattern):
        reference_from_spec(spec, 1000.0, what="--trajectory")


def test_walking_spec_forms():
    np.testing.assert_array_equal(reference_from_spec("walking:fast:2", 500.0).q, walking_motion("fast", 2.0, 500.0).q)
    assert reference_from_spec("walking:1.2", 200.0).duration == pytest.approx(5.0)
    assert reference_from_spec("walking:1.2", 200.0).name == "walking_1.2m_s"


def test_normative_spec():
    np.testing.assert_array_equal(reference_from_spec("normative:5:2", 500.0).q, normative_motion(5, 2.0, 500.0).q)
    assert reference_from_spec("normative:5", 100.0).duration == pytest.approx(4.0)
    tall = Subject.from_imperial(78.0, 200.0)
    assert not np.allclose(reference_from_spec("normative:5:2", 500.0, subject=tall).q, normative_motion(5, 2.0, 500.0).q)
    for bad in ("normative:", "normative:x", "normative:-2", "normative:1:0", "normative:1:2:3"):
        with pytest.raises(ExoPinError, match="--trajectory"):
            reference_from_spec(bad, 1000.0, what="--trajectory")


@pytest.mark.parametrize(("bad", "message"), BAD_RATES)
def test_walking_rates_and_durations_are_the_one_rule(bad, message):
    for build in (lambda **kw: walking_motion("slow", **kw), lambda **kw: normative_motion(1, **kw)):
        with pytest.raises(ExoPinError, match=f"^rate_hz: {message}$"):
            build(duration_s=1.0, rate_hz=bad)
        with pytest.raises(ExoPinError, match=f"^duration_s: {message}$"):
            build(duration_s=bad, rate_hz=100.0)
