"""exo_pin.stability.digital: the digital loop's linear analysis against python-control and simulation."""

import math

import numpy as np
import pytest

from exo_pin.controllers.pd import PD
from exo_pin.controllers.tuning import DIGITAL_GAIN_MARGIN, DIGITAL_PHASE_MARGIN_DEG, digital_bandwidth
from exo_pin.leg.model import load_urdf
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sampling import DigitalLoop, Sampling
from exo_pin.sim.simulator import Plant, simulate
from exo_pin.stability.digital import digital_joint_loop, digital_margins, digital_min_stable_rate, digital_poles

ONE_JOINT = """<robot name="one"><link name="base"/>
<link name="arm"><inertial><origin xyz="0.1 0 0"/><mass value="1.0"/>
<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
<joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
<limit lower="-3" upper="3" effort="1000" velocity="100"/></joint></robot>"""
# A vertical axis: no gravity torque; inertia about the axis 1e-3 + 1.0 * 0.1^2 = 0.011 kg m^2 plus the armature.


def one_joint(armature: float):
    return load_urdf(ONE_JOINT, armature=armature, geometry=False)


def still(value: float, duration: float = 0.3, rate: float = 1000.0) -> Trajectory:
    t = np.arange(0.0, duration + 0.5 / rate, 1.0 / rate)
    z = np.zeros((t.size, 1))
    return Trajectory(t, z + value, z, z)


def closed_form(m, kp, kv, r, T, d, n):
    """q_k of x_{k+1} = Ad x_k + Bd u_{k-d}, u_k = kp (r - q_k) - kv v_k, from rest, exact ZOH."""
    import control as ct

    sys = ct.c2d(ct.ss([[0, 1], [0, 0]], [[0], [1 / m]], np.eye(2), np.zeros((2, 1))), T, method="zoh")
    A, B = np.asarray(sys.A), np.asarray(sys.B)[:, 0]
    x, us, out = np.zeros(2), [], []
    for _ in range(n):
        out.append(x[0])
        us.append(kp * (r - x[0]) - kv * x[1])
        u = us[max(0, len(us) - 1 - d)]
        x = A @ x + B * u
    return np.array(out)


def _ct_min_margins(L, rate):
    """python-control's margins of L over all crossings, by its own search (``stability_margins`` of L's
    frequency response from 1 rad/s to Nyquist): the smallest gain margin and the least phase margin.

    From 1 rad/s: below it python-control's values of L near z = 1 are rounding noise at high rates (given L
    itself it reports dozens of "crossings" at 5e-4 to 1.4e-3 rad/s with margins of 1e-10 at 20 kHz, or its
    spline fit fails); every loop here crosses far above.
    """
    import control as ct

    w = np.geomspace(1.0, math.pi * rate * (1 - 1e-4), 2000)
    gm, pm, *_ = ct.stability_margins(ct.frd(L, w, smooth=True), returnall=True)
    return float(np.min(gm)), float(np.min(pm))


def test_sampled_loop_order_matches_the_closed_form_discrete_response():
    robot = one_joint(0.1)
    m = float(robot.model.armature[0]) + 0.011
    kp, kv, r = 200.0, 8.0, 0.05
    loop = DigitalLoop(delay_ticks=1, encoder_bits=None, velocity_filter_hz=None)
    res = simulate(PD(robot, kp, kv), Plant(robot, friction=None), still(r, 0.2), Sampling(digital=loop), substeps=400,
                   q0=[0.0], v0=[0.0])
    q = res.q[:, 0]
    late = closed_form(m, kp, kv, r, 1e-3, 1, q.size)
    on_time = closed_form(m, kp, kv, r, 1e-3, 0, q.size)
    err = np.abs(q - late).max()
    assert err < 2e-3 * r  # measure, compute, hold, one tick late: the ZOH recurrence
    assert np.abs(q - on_time).max() > 10 * err  # and not the loop without the delay


def test_continuous_gains_diverge_where_the_discrete_design_holds():
    robot = one_joint(0.0)  # 0.011 kg m^2: a light joint, as the paper's foot with its 0.01 armature
    m = 0.011
    loop = DigitalLoop()  # one tick late, 17-bit encoder, 100 Hz velocity filter
    assert digital_margins(3000.0, 250.0, m, 1000.0, loop)["spectral_radius"] > 1.0  # provably unstable
    w, zeta = digital_bandwidth(m, m, 1000.0, loop)
    kp, kv = m * w * w, 2 * zeta * m * w
    design = digital_margins(kp, kv, m, 1000.0, loop)
    assert design["spectral_radius"] < 1.0 and design["gain_margin"] >= DIGITAL_GAIN_MARGIN * 0.99
    assert design["phase_margin_deg"] >= DIGITAL_PHASE_MARGIN_DEG - 0.5
    ref = still(0.05, 0.5)
    paper = simulate(PD(robot, 3000.0, 250.0), Plant(robot, friction=None), ref, sampling=Sampling(digital=loop, scheme="zoh"),
                     q0=[0.0], v0=[0.0])
    ours = simulate(PD(robot, kp, kv), Plant(robot, friction=None), ref, sampling=Sampling(digital=loop, scheme="zoh"),
                    q0=[0.0], v0=[0.0])
    assert paper.diverged
    assert not ours.diverged and abs(ours.q[-1, 0] - 0.05) < 1e-3


def test_margins_agree_with_python_control():
    import control as ct

    loop = DigitalLoop()
    for m, w in ((0.14, 60.0), (1.4, 80.0)):
        kp, kv = m * w * w, 2 * m * w
        ours = digital_margins(kp, kv, m, 1000.0, loop)
        gm, pm, *_ = ct.stability_margins(digital_joint_loop(kp, kv, m, 1000.0, loop), method="frd")
        poles = ct.poles(ct.feedback(digital_joint_loop(kp, kv, m, 1000.0, loop), 1))
        assert ours["gain_margin"] == pytest.approx(gm, rel=0.02)
        assert ours["phase_margin_deg"] == pytest.approx(pm, abs=0.5)
        assert ours["spectral_radius"] == pytest.approx(np.abs(poles).max(), rel=1e-9)


def test_the_stability_bound_holds_in_simulation():
    robot = one_joint(0.0)
    m, kp, kv = 0.011, 60.0, 1.5
    loop = DigitalLoop(delay_ticks=1, encoder_bits=None, velocity_filter_hz=math.inf)
    bound = digital_min_stable_rate(kp, kv, m, loop)
    assert 100.0 < bound < 5000.0
    for factor, diverges in ((1.15, False), (0.7, True)):
        rate = bound * factor
        res = simulate(PD(robot, kp, kv), Plant(robot, friction=None), still(0.05, 1.5, rate), Sampling(rate, loop),
                       q0=[0.0], v0=[0.0])
        assert res.diverged is diverges, (factor, rate, res.message)


@pytest.mark.parametrize("rate", [1000.0, 10000.0, 20000.0, 50000.0])
def test_margins_at_high_rates_match_python_control_and_the_closed_loop(rate):
    """At 20 kHz the expanded polynomials' values near z = 1 lost every digit (gain margin 1e-16 for a loop of
    spectral radius 0.999, so no PD was 'stable'); the factored response matches python-control to 1e-6 (measured:
    1e-7 at worst) and the gain margin is the factor at which the closed loop's poles (numpy roots) leave the unit
    circle."""
    for loop in (DigitalLoop(), DigitalLoop(delay_ticks=3, encoder_bits=None, velocity_filter_hz=math.inf)):
        for kp, kv, m in ((100.0, 5.0, 0.05), (3000.0, 250.0, 0.5), (3000.0, 250.0, 0.02)):
            ours = digital_margins(kp, kv, m, rate, loop)
            L = digital_joint_loop(kp, kv, m, rate, loop)
            gm, pm = _ct_min_margins(L, rate)
            assert ours["gain_margin"] == pytest.approx(gm, rel=1e-6), (rate, kp, m)
            assert (ours["phase_margin_deg"] - pm) % 360.0 == pytest.approx(0.0, abs=1e-4) or \
                (ours["phase_margin_deg"] - pm) % 360.0 == pytest.approx(360.0, abs=1e-4), (rate, kp, m)
            if ours["spectral_radius"] < 1.0:  # stable: the continuous phase is python-control's wrapped one
                assert ours["phase_margin_deg"] == pytest.approx(pm, abs=1e-4)
                assert ours["gain_margin"] > 1.0
                g = ours["gain_margin"]
                for factor, stable in ((1 - 1e-4, True), (1 + 1e-4, False)):
                    k = factor * g
                    poles = digital_poles(k * kp, k * kv, m, rate, loop)
                    assert bool(np.abs(poles).max() < 1.0) is stable, (rate, kp, m, factor)


def test_the_digital_design_at_20_khz_meets_its_margins():
    """--control-rate 20000 was refused as "no stable PD" while 10 kHz worked."""
    loop = DigitalLoop()
    last = 0.0
    for rate in (1000.0, 10000.0, 20000.0, 50000.0):
        w, zeta = digital_bandwidth(0.17, 3.15, rate, loop)  # the hip's range with the default actuators
        assert w > last  # a faster loop stands a stiffer PD
        last = w
        for m in (0.17, 3.15):
            r = digital_margins(3.15 * w * w, 2 * zeta * 3.15 * w, m, rate, loop)
            assert r["spectral_radius"] < 1.0 and r["gain_margin"] >= DIGITAL_GAIN_MARGIN * (1 - 1e-6)
            assert r["phase_margin_deg"] >= DIGITAL_PHASE_MARGIN_DEG - 1e-3


def test_a_designed_pd_at_20_khz_settles_in_simulation():
    robot = one_joint(0.1)
    m = 0.111
    loop = DigitalLoop(delay_ticks=1, encoder_bits=None, velocity_filter_hz=None)
    w, zeta = digital_bandwidth(m, m, 20000.0, loop)
    res = simulate(PD(robot, m * w * w, 2 * zeta * m * w), Plant(robot, friction=None), still(0.05, 0.3, 20000.0),
                   sampling=Sampling(20000.0, loop, scheme="zoh"), substeps=2, q0=[0.0], v0=[0.0])
    assert not res.diverged and abs(res.q[-1, 0] - 0.05) < 1e-3


def test_the_encoder_floor_is_where_the_loop_holds():
    """MIN_ENCODER_BITS: a light joint under the digital design, quantised at the floor, tracks; the measured
    floor for the leg (smc, the most sensitive) is in the constant's docstring."""
    from exo_pin.sampling import MIN_ENCODER_BITS

    robot = one_joint(0.01)
    m = 0.021
    loop = DigitalLoop(encoder_bits=MIN_ENCODER_BITS)
    w, zeta = digital_bandwidth(m, m, 1000.0, loop)
    res = simulate(PD(robot, m * w * w, 2 * zeta * m * w), Plant(robot, friction=None), still(0.05, 0.5),
                   sampling=Sampling(digital=loop, scheme="zoh"), q0=[0.0], v0=[0.0])
    assert not res.diverged and abs(res.q[-1, 0] - 0.05) < 2 * math.pi / 2 ** MIN_ENCODER_BITS
