"""exo_pin.stance.walking_load: the normative stance load of a walking reference (the right foot's ground reaction
from the shipped curves, the pelvis by Newton, the COP on the reference's sole)."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.motion.trajectory import Trajectory
from exo_pin.motion.walking import walking_motion, walking_period
from exo_pin.stance.load import inverse_dynamics_along
from exo_pin.stance.walking_load import (
    STANCE_FRACTION,
    stance_curves,
    stance_fraction,
    stance_model,
    walking_speed,
    walking_stance,
)

G = np.array([0.0, 0.0, -9.81])
RATE = 400.0


@pytest.fixture(scope="module")
def slow():
    return walking_motion("slow", duration_s=3.0, rate_hz=RATE)


@pytest.fixture(scope="module")
def fast():
    return walking_motion("fast", duration_s=2.5, rate_hz=RATE)


def _stride_integral(model, side: str, axis: int) -> float:
    """The foot's force integrated over one stride exactly: 2-point Gauss on each piece between the curves' knots
    (the force is linear there), never evaluated at a jump."""
    T, s = model.period_s, model.stance
    u = stance_curves()["stance_pct"] / 100.0
    knots = np.unique(np.concatenate([u * s, np.mod(0.5 + u * s, 1.0), [0.0, 1.0]])) * T
    a, b = knots[:-1], knots[1:]
    mid, half = (a + b) / 2, (b - a) / 2
    nodes = np.concatenate([mid - half / math.sqrt(3), mid + half / math.sqrt(3)])
    return float(np.sum(model.foot_force(nodes, side)[:, axis] * np.tile(half, 2)))


def test_the_shipped_curves_have_the_double_hump_braking_then_propulsion():
    c = stance_curves()
    assert c["stance_pct"].tolist() == list(range(101))
    fz = c["force_z_bw"]
    first, second = int(np.argmax(fz[:50])), 50 + int(np.argmax(fz[50:]))
    assert 10 <= first <= 35 and 65 <= second <= 90
    assert 1.0 <= fz[first] <= 1.3 and 1.0 <= fz[second] <= 1.3
    assert fz[first:second].min() < min(fz[first], fz[second]) - 0.15  # the mid-stance valley
    fx = c["force_x_bw"]
    assert fx[:50].min() < -0.1 and fx[50:].max() > 0.1  # braking, then propulsion
    assert np.all(c["force_y_bw"][20:80] > 0)  # the ground pushes the right foot medially (+y)
    along = c["cop_along"]
    assert along[0] < 0.1 and along[-1] > 0.9 and np.all((along >= 0) & (along <= 1))


def test_stance_fractions_and_speeds():
    assert stance_fraction("slow") == pytest.approx(STANCE_FRACTION["slow"])
    assert stance_fraction("fast") == pytest.approx(STANCE_FRACTION["fast"])
    assert 0.59 < stance_fraction(1.3) < 0.62
    assert walking_speed("slow") == pytest.approx(0.9) and walking_speed("fast", 0.9 * 1.44) == pytest.approx(1.7 * 1.2)
    assert walking_period("fast") == pytest.approx(0.95)
    tr = walking_motion("fast", duration_s=2.0, rate_hz=1000.0)
    n = int(round(walking_period("fast") * 1000.0))
    assert np.abs(tr.q[n:] - tr.q[:-n]).max() < 1e-9  # the reference repeats at that period


def test_forces_scale_with_mass_and_the_pelvis_does_not(bare_robot, slow):
    light, heavy = (walking_stance(bare_robot, slow, "slow", m) for m in (60.0, 90.0))
    assert np.allclose(heavy.force, 1.5 * light.force, rtol=1e-12, atol=1e-12)
    assert np.allclose(heavy.moment, 1.5 * light.moment, rtol=1e-12, atol=1e-12)
    assert np.allclose(heavy.point, light.point)
    a, b = light.pelvis_at(slow.t), heavy.pelvis_at(slow.t)
    assert np.allclose(a.acceleration, b.acceleration) and np.allclose(a.position, b.position)


def test_heel_strike_at_zero_toe_off_at_the_stance_fraction_and_nothing_in_swing(bare_robot, slow):
    load = walking_stance(bare_robot, slow, "slow", 70.0)
    T, s = walking_period("slow"), stance_fraction("slow")
    phase = np.mod(slow.t / T, 1.0)
    inside = phase < s - 1e-9
    assert load.force[0, 2] > 0.0 and np.all(load.force[inside, 2] > 0.0)
    swing = phase > s + 1e-9
    assert np.all(load.force[swing] == 0.0) and np.all(load.moment[swing] == 0.0)
    on = load.force[:, 2] > 0.0
    strikes = slow.t[1:][on[1:] & ~on[:-1]]
    offs = slow.t[1:][~on[1:] & on[:-1]]
    assert strikes == pytest.approx(T * np.arange(1, strikes.size + 1), abs=2.0 / RATE)
    assert offs == pytest.approx(T * (np.arange(offs.size) + s), abs=2.0 / RATE)


@pytest.mark.parametrize("speed", ["slow", "fast", 1.3])
def test_both_feet_carry_the_body_over_a_stride(speed):
    model = stance_model(speed, 77.0)
    T, mg = model.period_s, 77.0 * 9.81
    vertical = _stride_integral(model, "right", 2) + _stride_integral(model, "left", 2)
    assert vertical == pytest.approx(mg * T, rel=1e-6)
    for axis in (0, 1):
        assert abs(_stride_integral(model, "right", axis) + _stride_integral(model, "left", axis)) < 1e-9 * mg * T
    t = (np.arange(2000) + 0.37) / 2000 * T  # off the knots
    right, left = model.foot_force(t), model.foot_force(t + T / 2, "left")
    assert np.allclose(left[:, [0, 2]], right[:, [0, 2]]) and np.allclose(left[:, 1], -right[:, 1])


def test_the_pelvis_follows_newton_and_is_periodic(bare_robot, fast):
    m = 70.0
    load = walking_stance(bare_robot, fast, "fast", m)
    model = stance_model("fast", m)
    T = model.period_s
    t = fast.t
    pelvis = load.pelvis_at(t)
    total = load.force + model.foot_force(t, "left")
    assert np.abs(pelvis.acceleration - (total / m + G)).max() < 1e-9
    odd = np.linspace(0.013, 2.3, 777)  # off the samples too
    P = model.pelvis(odd)
    assert np.abs(P.acceleration - ((model.foot_force(odd) + model.foot_force(odd, "left")) / m + G)).max() < 1e-9
    later = model.pelvis(odd[odd < 1.3] + T)
    early = model.pelvis(odd[odd < 1.3])
    assert np.allclose(later.velocity, early.velocity, atol=1e-9)
    step = later.position - early.position
    assert np.allclose(step[:, 1:], 0.0, atol=1e-9)
    assert np.allclose(step[:, 0], walking_speed("fast") * T, atol=1e-9)  # stride length = speed x period
    grid = model.pelvis(np.linspace(0.0, T, 4001)[:-1])
    assert grid.velocity[:, 0].mean() == pytest.approx(walking_speed("fast"), rel=1e-4)
    assert np.abs(grid.velocity[:, 1:].mean(axis=0)).max() < 1e-4
    assert 0.002 < np.ptp(grid.position[:, 2]) < 0.08  # the hip rises and falls by millimetres to centimetres


def test_the_pelvis_derivatives_are_exact():
    model = stance_model("slow", 70.0)
    t = np.linspace(0.05, 1.2, 97)
    h = 1e-5
    P, Pp, Pm = model.pelvis(t), model.pelvis(t + h), model.pelvis(t - h)
    assert np.allclose((Pp.position - Pm.position) / (2 * h), P.velocity, atol=1e-6)
    phase = np.mod(t / model.period_s, 1.0)
    jumps = np.array([0.0, model.stance, 0.5, model.stance - 0.5, 1.0])  # heel strikes and toe-offs: force steps
    smooth = np.abs(phase[:, None] - jumps).min(axis=1) > 3 * h / model.period_s
    assert smooth.sum() > 90
    assert np.allclose(((Pp.velocity - Pm.velocity) / (2 * h))[smooth], P.acceleration[smooth], atol=1e-5)
    omega = np.array([pin.log3(a @ b.T) for a, b in zip(Pp.rotation, Pm.rotation)]) / (2 * h)
    assert np.allclose(omega, P.angular_velocity, atol=1e-6)
    assert np.allclose((Pp.angular_velocity - Pm.angular_velocity) / (2 * h), P.angular_acceleration, atol=1e-5)
    tilt = np.degrees(np.arctan2(-P.rotation[:, 2, 0], P.rotation[:, 0, 0]))  # x axis pitched nose-down
    assert 8.0 < tilt.mean() < 14.0  # Schwartz's anterior tilt, about 11 deg at the slow class
    assert np.allclose(np.einsum("kji,kjl->kil", P.rotation, P.rotation), np.eye(3))


def test_the_cop_lies_on_the_reference_foots_sole(bare_robot, slow):
    load = walking_stance(bare_robot, slow, "slow", 70.0)
    model, data = bare_robot.model, bare_robot.model.createData()
    heel, toe = model.getFrameId("heel"), model.getFrameId("toe")
    L = np.linalg.norm(model.frames[toe].placement.translation - model.frames[heel].placement.translation)
    pelvis = load.pelvis_at(slow.t)
    stance = np.flatnonzero(load.force[:, 2] > 0.0)
    assert stance.size > 100
    for k in stance:
        pin.framesForwardKinematics(model, data, slow.q[k])
        R = pelvis.rotation[k] @ data.oMf[heel].rotation
        origin = pelvis.position[k] + pelvis.rotation[k] @ data.oMf[heel].translation
        local = R.T @ (load.point[k] - origin)
        assert abs(local[2]) < 1e-9 and -1e-9 <= local[0] <= L + 1e-9 and abs(local[1]) < 0.25 * L
    assert abs(load.point[stance, 2].mean()) < 1e-9  # the mean hip height puts the COP on the ground on average


def test_the_stance_leg_needs_a_plantarflexion_moment_of_normative_size(bare_robot):
    m = 70.0
    tr = walking_motion("slow", duration_s=walking_period("slow"), rate_hz=200.0)
    load = walking_stance(bare_robot, tr, "slow", m)
    tau = inverse_dynamics_along(bare_robot.model, tr.q, tr.qd, tr.qdd, load.sampled(bare_robot, tr.t))
    peak = -tau[:, 5].min() / m
    assert 1.1 < peak < 2.0  # Schwartz 2008 about 1.1-1.3, adults 1.4-1.8 (OpenSim's example: 1.79) N m/kg
    assert 40.0 < 100.0 * tr.t[np.argmin(tau[:, 5])] / tr.t[-1] < 56.0  # at push-off


def test_bad_input_is_refused(bare_robot, slow):
    for mass in (0.0, -70.0, float("nan"), "70"):
        with pytest.raises(ExoPinError, match="mass_kg"):
            walking_stance(bare_robot, slow, "slow", mass)
    with pytest.raises(ExoPinError, match="walking"):
        walking_stance(bare_robot, slow, "jog", 70.0)
    with pytest.raises(ExoPinError, match="trajectory: not walking at fast"):
        walking_stance(bare_robot, slow, "fast", 70.0)
    shifted = Trajectory(slow.t, np.roll(slow.q, 40, axis=0), slow.qd, slow.qdd)  # 0.1 s late: not from heel strike
    with pytest.raises(ExoPinError, match="trajectory: not walking"):
        walking_stance(bare_robot, shifted, "slow", 70.0)
    early = Trajectory(slow.t - 0.5, slow.q, slow.qd, slow.qdd)
    with pytest.raises(ExoPinError, match="t = 0"):
        walking_stance(bare_robot, early, "slow", 70.0)
    with pytest.raises(ExoPinError, match="leg length"):
        walking_stance(bare_robot, slow, "slow", 70.0, leg_m=3.0)
    with pytest.raises(ExoPinError, match="side"):
        stance_model("slow", 70.0).foot_force([0.1], "middle")
    load = walking_stance(bare_robot, slow, "slow", 70.0)
    assert load.frame == "foot" and load.world
    again = pickle.loads(pickle.dumps(load))  # a worker process can receive it
    assert np.array_equal(again.pelvis_at(slow.t[:50]).position, load.pelvis_at(slow.t[:50]).position)
