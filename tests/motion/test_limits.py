"""References outside the range of motion (exo_pin.motion.limits, `exo-pin track --limits`): how far a
motion leaves it, the smooth clip inside it, and the refuse/clip/warn policy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exo_pin.motion.limits import CLIP_MARGIN_RAD, LIMIT_MODES, apply_limits, clip_to_limits, limit_excess
from exo_pin.motion.movements import paper_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.util.resources import JOINT_NAMES, rom_limits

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


def test_a_clip_whose_chain_rule_overflows_is_one_refusal_naming_the_joint():
    from exo_pin.errors import ExoPinError

    tr = swing(14.0, rate_hz=100.0)
    qd = tr.qd.copy()
    qd[:, 1] = 1e160  # no joint's velocity: its square overflows
    with pytest.raises(ExoPinError, match=r"^limits: clip: q2: the reference's velocity reaches 1e\+160 rad/s, so fast "
                                          r"that its clipped acceleration overflows; not a joint's motion$"):
        clip_to_limits(Trajectory(tr.t, tr.q, qd, tr.qdd), *rom_limits())
