"""exo_pin.stance.envelope: a motion's torques and speeds against its drives, on hand-made arrays whose answers are
known, a reference's own inverse dynamics (by hand with pinocchio.rnea), the figure, and bad input."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.errors import ExoPinError
from exo_pin.leg.actuators import ActuatorSet, load_actuators
from exo_pin.motion.spec import reference_from_spec
from exo_pin.stance.envelope import DEMAND_CHECKS, drive_demand, plot_drive_demand, reference_demand

HIP_FLEXION, KNEE_FLEXION = 1, 3


@pytest.fixture(scope="module")
def drives():
    return load_actuators("default")


def trial(drives, n=1001):
    """A still 1 s trial: t = 0, 0.001, ... 1 s, no torque, no speed."""
    return np.linspace(0.0, 1.0, n), np.zeros((n, len(drives.drives))), np.zeros((n, len(drives.drives)))


def test_a_torque_of_one_and_a_half_peaks_for_a_fifth_of_the_trial(drives):
    t, tau, qd = trial(drives)
    peak = drives.peak_torque[HIP_FLEXION]
    tau[400:600, HIP_FLEXION] = 1.5 * peak  # samples 0.400 .. 0.599 s: 200 samples of 1 ms
    d = drive_demand(t, tau, qd, drives, what="hand-made")
    assert d.exceeding() == ["hip_flexion"] and d.worst() == "hip_flexion"
    for name in ("peak", "envelope"):  # at rest the envelope is the peak torque
        c = d.checks[name]
        assert c.exceeded.tolist() == [j == HIP_FLEXION for j in range(7)]
        assert c.duration_s[HIP_FLEXION] == pytest.approx(0.2, abs=1e-12)
        assert c.percent[HIP_FLEXION] == pytest.approx(20.0, abs=1e-9)
        assert c.excess[HIP_FLEXION] == pytest.approx(0.5 * peak)
        assert c.excess_percent[HIP_FLEXION] == pytest.approx(50.0)
        assert c.first_s[HIP_FLEXION] == pytest.approx(0.4) and c.worst_s[HIP_FLEXION] == pytest.approx(0.4)
        assert np.isnan(c.first_s[0]) and c.duration_s[0] == 0.0 and c.excess[0] == 0.0
    assert d.checks["peak"].value[HIP_FLEXION] == 1.5 * peak and d.checks["peak"].rating[HIP_FLEXION] == peak
    assert not d.checks["speed"].exceeded.any()
    row = d.table()[HIP_FLEXION]
    assert row["joint"] == "hip_flexion" and row["exceeds"] and row["peak_first_s"] == pytest.approx(0.4)
    assert row["envelope_excess_nm"] == pytest.approx(0.5 * peak) and row["peak_torque_nm"] == peak
    assert d.table()[0]["peak_first_s"] is None  # nan is None: JSON without NaN
    text = d.describe("hip_flexion")
    assert "165.0 N m" in text and "110 N m peak" in text and "for 0.2 s (20.0 % of the trial) from t = 0.400 s" in text


def test_a_speed_beyond_the_no_load_speed(drives):
    t, tau, qd = trial(drives)
    w0 = drives.max_speed[KNEE_FLEXION]
    qd[100:300, KNEE_FLEXION] = -1.2 * w0
    d = drive_demand(t, tau, qd, drives)
    s = d.checks["speed"]
    assert s.exceeded.tolist() == [j == KNEE_FLEXION for j in range(7)]
    assert s.duration_s[KNEE_FLEXION] == pytest.approx(0.2, abs=1e-12) and s.first_s[KNEE_FLEXION] == pytest.approx(0.1)
    assert s.excess[KNEE_FLEXION] == pytest.approx(0.2 * w0) and s.excess_percent[KNEE_FLEXION] == pytest.approx(20.0)
    assert s.value[KNEE_FLEXION] == pytest.approx(1.2 * w0)
    assert not d.checks["envelope"].exceeded.any()  # no torque asked: nothing beyond the (zero) torque available
    assert d.exceeding() == ["knee_flexion"] and d.exceeding(("envelope",)) == []
    assert "faster than its no-load 9 rad/s for 0.2 s" in d.describe("knee_flexion")


def test_under_the_torque_speed_line_nothing_is_flagged_and_above_it_below_the_peak_is(drives):
    n = 901
    t = np.linspace(0.0, 1.0, n)
    qd = np.tile(np.linspace(-0.999, 0.999, n)[:, None] * drives.max_speed, (1, 1))
    sign = np.where(np.arange(7) % 2 == 0, 1.0, -1.0) * np.ones((n, 7))  # motoring and braking joints
    tau = sign * drives.torque_limits(sign, qd)  # exactly on the line, everywhere
    d = drive_demand(t, tau, qd, drives)
    assert d.exceeding() == [] and not d.checks["peak"].exceeded.any() and not d.beyond().any()
    d = drive_demand(t, 0.99 * tau, qd, drives)
    assert not d.beyond(tuple(c for c in DEMAND_CHECKS if c != "continuous")).any()
    # 100 N m motoring at 6 rad/s: under the 110 N m peak, above the line's 220 (1 - 6/9) = 73.3 N m
    t, tau, qd = trial(drives)
    tau[500, 0], qd[500, 0] = 100.0, 6.0
    tau[500, 2], qd[500, 2] = -100.0, 6.0  # braking at the same speed: the peak torque is available
    d = drive_demand(t, tau, qd, drives)
    assert d.exceeding() == ["hip_adduction"] and not d.checks["peak"].exceeded.any()
    e = d.checks["envelope"]
    assert e.excess[0] == pytest.approx(100.0 - 220.0 / 3.0) and e.rating[0] == pytest.approx(220.0 / 3.0)
    assert e.excess_percent[0] == pytest.approx(100 * (100.0 - 220.0 / 3.0) / 110.0)  # % of the peak torque
    assert e.first_s[0] == pytest.approx(0.5) and e.duration_s[0] == pytest.approx(0.001)


def test_the_rms_torque_against_the_continuous_rating(drives):
    t = np.linspace(0.0, 1.0, 2001)
    cont = drives.continuous_torque
    tau = np.outer(np.sin(2 * np.pi * 4 * t), cont * np.sqrt(2.0) * np.array([1.2, 0.9, 0, 0, 0, 0, 0]))
    d = drive_demand(t, tau, np.zeros_like(tau), drives)
    c = d.checks["continuous"]
    assert c.value[0] == pytest.approx(1.2 * cont[0], rel=1e-3) and c.value[1] == pytest.approx(0.9 * cont[1], rel=1e-3)
    assert c.exceeded.tolist() == [True] + [False] * 6
    assert c.excess[0] == pytest.approx(0.2 * cont[0], rel=1e-2) and c.excess_percent[0] == pytest.approx(20.0, abs=0.2)
    assert c.excess[1] == 0.0 and c.duration_s[1] > 0.0  # above the rating at the sine's crests, its RMS under it
    assert d.exceeding() == []  # thermal, not undeliverable: the plant saturates no torque for it
    assert d.exceeding(("continuous",)) == ["hip_adduction"]
    summary = d.summary()
    json.dumps(summary, allow_nan=False)
    assert summary["exceeded_by_check"]["continuous"] == ["hip_adduction"] and summary["samples"] == 2001
    assert summary["joints"]["hip_adduction"]["rms_torque_nm"] == pytest.approx(1.2 * cont[0], rel=1e-3)
    assert "RMS" in summary["compared"]["continuous"] and "thermal" in summary["compared"]["continuous"]


def test_the_figure_is_written(drives, tmp_path):
    t, tau, qd = trial(drives)
    qd[:] = np.sin(2 * np.pi * t)[:, None] * 5.0
    tau[:] = np.cos(2 * np.pi * t)[:, None] * 150.0  # beyond the 110 N m peak about t = 0, 0.5, 1
    d = drive_demand(t, tau, qd, drives, what="a sine")
    path = plot_drive_demand(d, tmp_path / "demand.png")
    assert path == tmp_path / "demand.png" and path.stat().st_size > 10_000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_any_actuator_set_any_number_of_joints(drives, tmp_path):
    """Two drives of another set: the joints are the set's, the ratings its own."""
    two = ActuatorSet("pair", "test", (replace(drives.drives[0], joint="a", peak_torque=10.0, continuous_torque=5.0),
                                       replace(drives.drives[1], joint="b", max_speed=2.0)), drives.path)
    t = np.linspace(0.0, 2.0, 201)
    tau = np.column_stack([np.full(t.size, 12.0), np.zeros(t.size)])
    qd = np.column_stack([np.zeros(t.size), np.full(t.size, 3.0)])
    d = drive_demand(t, tau, qd, two)
    assert d.joints == ("a", "b") and d.exceeding() == ["a", "b"] and d.worst() == "b"  # 50 % over the speed
    assert d.checks["envelope"].excess[0] == pytest.approx(2.0) and d.checks["envelope"].percent[0] == pytest.approx(100)
    assert plot_drive_demand(d, tmp_path / "two.png").stat().st_size > 0


def test_bad_input_is_refused(drives):
    t, tau, qd = trial(drives, 11)
    for args, option in [((t, tau, qd, None), "actuators"), ((t[::-1], tau, qd, drives), "t"),
                         ((t[:1], tau[:1], qd[:1], drives), "t"), ((t, tau[:, :6], qd, drives), "tau"),
                         ((t, tau, np.full_like(qd, np.nan), drives), "qd"), ((t, "x", qd, drives), "tau")]:
        with pytest.raises(ExoPinError) as exc:
            drive_demand(*args)
        assert exc.value.option == option
    d = drive_demand(t, tau, qd, drives)
    with pytest.raises(ExoPinError, match="joint: expected one of hip_adduction"):
        d.describe("elbow")
    with pytest.raises(ExoPinError, match="checks: expected some of peak"):
        d.exceeding(("thermal",))


@pytest.fixture(scope="module")
def fast():
    """A random gait motion, its first half second: up to 200 N m at the hip, where the drives give 110."""
    return reference_from_spec("random:1:0.5", 200.0)


def test_a_reference_s_demand_is_its_inverse_dynamics_on_the_plant(fast):
    robot = exo_pin.load_subject(geometry=False, actuators="default")
    d = reference_demand(robot, fast)
    data = robot.model.createData()
    for k in (0, 37, fast.n - 1):  # by hand: RNEA with the drives' reflected inertia, plus joint and reducer friction
        by_hand = pin.rnea(robot.model, data, fast.q[k], fast.qd[k], fast.qdd[k]) + robot.friction.torque(fast.qd[k])
        np.testing.assert_allclose(d.tau[k], by_hand, rtol=1e-12, atol=1e-9)
    assert np.allclose(robot.armature, robot.actuators.reflected_inertia)
    assert d.checks["peak"].value[HIP_FLEXION] > 1.5 * 110.0 and "hip_flexion" in d.exceeding()
    assert d.what == fast.name and d.actuators is robot.actuators


def test_drives_given_to_the_paper_s_leg_stand_in_as_if_it_had_been_built_with_them(fast):
    """The paper's leg (0.01 kg m^2 of armature, no reducers) with the default drives given: exactly the demand of
    the leg built with them."""
    paper = exo_pin.load_subject(geometry=False)
    built = exo_pin.load_subject(geometry=False, actuators="default")
    np.testing.assert_allclose(reference_demand(paper, fast, built.actuators).tau, reference_demand(built, fast).tau,
                               rtol=1e-12, atol=1e-9)
    with pytest.raises(ExoPinError, match="the robot has no drives") as exc:
        reference_demand(paper, fast)
    assert exc.value.option == "actuators"


def test_the_plant_s_own_model_where_it_is_not_the_robot_s(fast):
    """``track --mass-scale``: the drives must move the plant's masses, not the model's."""
    from exo_pin.sim.plant import Plant

    robot = exo_pin.load_subject(geometry=False, actuators="default")
    heavy = Plant(robot, mass_scale=1.2).model
    d = reference_demand(robot, fast, model=heavy)
    k = 50
    by_hand = pin.rnea(heavy, heavy.createData(), fast.q[k], fast.qd[k], fast.qdd[k]) + robot.friction.torque(fast.qd[k])
    np.testing.assert_allclose(d.tau[k], by_hand, rtol=1e-12, atol=1e-9)
    assert d.checks["peak"].value[HIP_FLEXION] > reference_demand(robot, fast).checks["peak"].value[HIP_FLEXION]
