"""Reference motions: the paper's two modes, the gait family, and their derivatives."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.motion.movements import MODES, TABLE2_SPEEDS_DEG_S, paper_motion, paper_motion_duration, random_motion, rom_limits

from .test_trajectory import BAD_RATES


def central_difference(x, t):
    return (x[2:] - x[:-2]) / (t[2:] - t[:-2])[:, None]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("speed", [10.0, 100.0])
def test_paper_motion_shape(mode, speed):
    tr = paper_motion(mode, speed, rate_hz=1000.0)
    lo, hi = rom_limits()
    np.testing.assert_array_equal(tr.q[0], 0.0)
    np.testing.assert_allclose(tr.q[-1], 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.qd[[0, -1]], 0.0, atol=1e-12)
    assert np.all(tr.q >= lo - 1e-12) and np.all(tr.q <= hi + 1e-12)
    # Full range of motion: every joint reaches both limits.
    np.testing.assert_allclose(tr.q.max(axis=0), hi, atol=1e-6)
    np.testing.assert_allclose(tr.q.min(axis=0), np.minimum(lo, 0.0), atol=1e-6)
    # The Table 2 speed is the peak speed (of every joint when sequential, of the widest when simultaneous).
    peak = np.degrees(tr.peak_speed())
    if mode == "sequential":
        np.testing.assert_allclose(peak, speed, rtol=1e-5)
        assert np.all((np.abs(tr.qd) > 1e-12).sum(axis=1) <= 1)  # one joint at a time
    else:
        assert peak.max() == pytest.approx(speed, rel=1e-5) and np.all(peak <= speed * (1 + 1e-9))
        assert np.all(np.abs(tr.qd[tr.n // 5]) > 0)  # all joints together
    assert tr.duration == pytest.approx(paper_motion_duration(mode, speed), abs=1e-3)


@pytest.mark.parametrize("tr", [paper_motion("sequential", 60.0), paper_motion("simultaneous", 100.0), random_motion(7, 3.0)],
                         ids=["sequential", "simultaneous", "gait"])
def test_derivatives_agree_with_finite_differences(tr):
    """Central differences err by at most dt^2/6 max|jerk| (q -> qd) and, across the kinks of
    the jerk at segment joins, dt max|jerk| (qd -> qdd); a wrong derivative errs by O(1)."""
    dt = tr.t[1] - tr.t[0]
    jerk = np.abs(np.diff(tr.qdd, axis=0)).max() / dt
    np.testing.assert_allclose(central_difference(tr.q, tr.t), tr.qd[1:-1], rtol=0, atol=jerk * dt * dt / 6 * 1.01 + 1e-12)
    np.testing.assert_allclose(central_difference(tr.qd, tr.t), tr.qdd[1:-1], rtol=0, atol=jerk * dt + 1e-12)
    assert jerk * dt < 0.05 * np.abs(tr.qdd).max()  # the bound is tight enough to mean something


@pytest.mark.parametrize("mode", MODES)
def test_smooth_to_the_second_derivative(mode):
    """No acceleration steps: sample-to-sample changes of qdd shrink with the step (continuity)."""
    coarse, fine = paper_motion(mode, 50.0, 500.0), paper_motion(mode, 50.0, 2000.0)
    jump_coarse = np.abs(np.diff(coarse.qdd, axis=0)).max()
    jump_fine = np.abs(np.diff(fine.qdd, axis=0)).max()
    assert jump_fine < jump_coarse / 3.5  # ~ 1/4 for a continuous qdd with bounded jerk


def test_table2_speeds():
    assert TABLE2_SPEEDS_DEG_S == tuple(float(s) for s in range(10, 101, 10))


def test_paper_numbers_and_rom_limits_are_re_exports():
    """motions keeps its old names, but they are defined once: in exo_pin.paper and exo_pin.util.resources."""
    from exo_pin import paper
    from exo_pin.motion import movements as motions
    from exo_pin.util import resources

    assert motions.TABLE2_SPEEDS_DEG_S is paper.TABLE2_SPEEDS_DEG_S
    assert motions.MODES is paper.TABLE2_MODES == ("sequential", "simultaneous")
    assert motions.rom_limits is resources.rom_limits
    # the default speed of the comparison and the ANOVA is our choice (the paper does not say), on Table 2's grid
    assert motions.DEFAULT_SPEED_DEG_S == max(paper.TABLE2_SPEEDS_DEG_S) == 100.0


def test_gait_family():
    lo, hi = rom_limits()
    peaks = []
    for seed in range(8):
        tr = random_motion(seed, 4.0)
        assert np.all(tr.q >= lo) and np.all(tr.q <= hi)
        peaks.append(np.degrees(tr.peak_speed()))
    peaks = np.array(peaks)
    assert peaks[:, 3].max() > 300.0  # knee speeds of several hundred deg/s
    assert peaks.max() <= 800.0 * 1.001  # the cap, checked on a 2049-point period grid
    np.testing.assert_array_equal(random_motion(3, 2.0).q, random_motion(3, 2.0).q)
    assert not np.allclose(random_motion(3, 2.0).q, random_motion(4, 2.0).q)


def test_bad_arguments():
    with pytest.raises(ValueError, match="mode: expected one of"):
        paper_motion("diagonal", 10.0)
    with pytest.raises(ValueError, match="speed_deg_s: must be positive"):
        paper_motion("sequential", 0.0)


@pytest.mark.parametrize(("bad", "message"), BAD_RATES)
def test_the_movements_rates_are_the_one_rule(bad, message):
    """waypoint_motion (Fig 10's) and random_motion refused 0 and inf differently, and took True as 1 Hz."""
    with pytest.raises(ExoPinError, match=f"^rate_hz: {message}$"):
        paper_motion("sequential", 100.0, rate_hz=bad)
    with pytest.raises(ExoPinError, match=f"^rate_hz: {message}$"):
        random_motion(0, 1.0, rate_hz=bad)
    with pytest.raises(ExoPinError, match=f"^duration_s: {message}$"):
        random_motion(0, bad, rate_hz=100.0)
