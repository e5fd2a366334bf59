"""exo_pin.sim.sensing: what a controller knows of the stance load. CTC with the exact load holds a standing leg with
the torque statics predict; the insole against its definition (rate, delay, normal force only, noise)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.controllers import make_controller
from exo_pin.controllers.base import Reference
from exo_pin.leg.loads import Wrench, loaded_inverse_dynamics
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sampling import Sampling
from exo_pin.sim.plant import Plant
from exo_pin.sim.sensing import OBSERVER_HZ, Insole, LoadSensor, PelvisImu, ResidualObserver, load_aware
from exo_pin.sim.simulator import simulate
from exo_pin.stance.load import StanceLoad
from tests.stance.test_load import Q, pelvis

N = 301
T = np.linspace(0.0, 0.3, N)


@pytest.fixture(scope="module")
def leg():
    return exo_pin.load_subject(exo_pin.Subject(height_m=1.75, mass_kg=70.0), "winter", geometry=False, friction=None)


def standing(leg, on=None, q=Q, frame="foot", ahead=0.08):
    """The body's weight ``ahead`` m before ``frame`` (from ``on`` s), the pelvis still at 0.9 m; and the statics
    torque."""
    data = leg.create_data()
    pin.framesForwardKinematics(leg.model, data, q)
    foot = data.oMf[leg.model.getFrameId(frame)].translation + np.array([ahead, 0.0, 0.9])
    F = np.array([0.0, 0.0, 70.0 * 9.81])
    force = np.tile(F, (N, 1)) if on is None else np.where((T >= on)[:, None], F, 0.0)
    tau = loaded_inverse_dynamics(leg.model, data, q, np.zeros(7), np.zeros(7),
                                  [Wrench("foot", F, foot - np.array([0.0, 0.0, 0.9]))])
    return StanceLoad(pelvis(), T, force, np.tile(foot, (N, 1)), np.zeros((N, 3))), tau


def test_ctc_with_the_exact_load_holds_the_standing_leg_with_the_statics_torque(leg):
    load, tau = standing(leg)
    plant = Plant(leg, friction=None, load=load)
    ref = Trajectory(T, np.tile(Q, (N, 1)), np.zeros((N, 7)), np.zeros((N, 7)))
    runs = {}
    for mode in ("exact", "none"):
        ctc = load_aware(make_controller("ctc", leg), plant, ref, 1000.0, mode)
        runs[mode] = simulate(ctc, plant, ref, Sampling(1000.0))
    exact, none = runs["exact"], runs["none"]
    assert np.abs(exact.q - Q).max() < 1e-9
    np.testing.assert_allclose(exact.tau[-1], tau, rtol=1e-6, atol=1e-6)
    assert np.abs(none.q - Q).max() > 100 * np.abs(exact.q - Q).max() + 1e-4  # the load as a disturbance


def test_the_insole_reads_the_normal_force_at_its_rate_a_delay_late_with_its_noise(leg):
    flat = np.zeros(7)  # standing upright, the sole level: the true (vertical) load is all normal to it
    load, _ = standing(leg, on=0.1, q=flat, frame="heel", ahead=0.1)  # on the sole, 10 cm before the heel
    sampled = load.sampled(leg, T)
    quiet = PelvisImu(gyro_noise_rad_s=0.0, accel_noise_m_s2=0.0)
    sensor = LoadSensor(sampled, "insole", Insole(force_noise_n=0.0, cop_noise_m=0.0), quiet)
    z = np.zeros(7)
    unloaded = sensor.bias(0.0, flat, z)
    seen = [not np.allclose(sensor.bias(t, flat, z), unloaded, atol=1e-6) for t in T]
    first = T[seen.index(True)]
    assert first == pytest.approx(0.1 + 0.02, abs=1e-9)  # the 100 Hz reading at 0.10 s, 20 ms late
    exact = LoadSensor(sampled, "exact")
    # past the delay, the insole's normal force at the sole's centre of pressure is the true load's known terms
    # (the true one is vertical, so the sole's normal carries all of it with the foot flat)
    fresh = LoadSensor(sampled, "insole", Insole(force_noise_n=0.0, cop_noise_m=0.0), quiet)
    for t in T[T < 0.2]:
        fresh.bias(t, flat, z)
    np.testing.assert_allclose(fresh.bias(0.2, flat, z), exact.bias(0.2, flat, z), atol=1e-6)
    assert abs(exact.bias(0.2, flat, z)[5]) > 15.0  # the ankle carries it
    noisy = LoadSensor(sampled, "insole", Insole(force_noise_n=15.0, cop_noise_m=0.01), quiet, seed=1)
    forces = []
    for t in np.arange(0.0, 0.3, 0.001):
        noisy.bias(t, flat, z)
        assert len(noisy.readings) <= 3  # only the reading in use and those to come are kept
        forces.append(noisy.readings[0][1][2])
    loaded = np.array(forces)[np.arange(0.0, 0.3, 0.001) > 0.13]
    assert np.std(np.unique(loaded)) == pytest.approx(15.0, rel=0.4)  # 17 readings of N(687, 15)
    assert np.mean(np.unique(loaded)) == pytest.approx(70.0 * 9.81, abs=15.0)


def test_the_ground_reaction_dropping_at_toe_off_brings_no_spike(leg):
    """The sole unloads at once (toe-off) while CTC holds the leg in the digital setting with the default drives,
    knowing the load through the insole (20 ms late): the command never leaves the drives' envelope and, after the
    drop, asks no more than it did while loaded."""
    from exo_pin.sampling import DigitalLoop

    robot = exo_pin.load_subject(exo_pin.Subject(height_m=1.75, mass_kg=70.0), "winter", geometry=False,
                                 actuators="default")
    load, _ = standing(robot, q=np.zeros(7), frame="heel", ahead=0.1)
    force = load.force.copy()
    force[T >= 0.15] = 0.0  # toe-off
    load = type(load)(load.pelvis_at, T, 0.5 * force, load.point, load.moment)  # half the body's weight
    plant = Plant(robot, load=load)
    ref = Trajectory(T, np.zeros((N, 7)), np.zeros((N, 7)), np.zeros((N, 7)))
    s = Sampling(1000.0, DigitalLoop())
    run = simulate(load_aware(make_controller("ctc", robot, sampling=s), plant, ref, 1000.0, "insole"), plant, ref, s)
    m = run.metrics()
    assert not run.diverged and max(m["saturated_s"]) == 0.0
    before, after = (np.abs(run.tau_command[k]).max(axis=0) for k in (run.t < 0.15, run.t >= 0.15))
    assert np.all(after <= before + 1.0)
    assert np.degrees(np.abs(run.q).max()) < 1.0


def test_the_residual_observer_is_a_first_order_estimate_of_what_the_model_leaves_unexplained(leg):
    """One tick on model-consistent data: the residual is the disturbance, and the estimate moves by
    1 - exp(-2 pi f dt) of it; a bandwidth that is not positive is refused."""
    obs = ResidualObserver(leg, 50.0)
    q, dt = Q, 1e-3
    d = np.linspace(-3.0, 4.0, 7)
    tau = np.full(7, 2.0)
    v1 = dt * pin.aba(leg.model, leg.create_data(), q, np.zeros(7), tau - d)
    obs.update(dt, q, np.zeros(7), tau)
    assert np.all(obs.estimate == 0.0)  # the first tick has no period behind it
    obs.update(dt, q, v1, None)
    np.testing.assert_allclose(obs.estimate, (1.0 - np.exp(-2.0 * np.pi * 50.0 * dt)) * d, atol=1e-3)  # less v^2 terms
    held = obs.estimate.copy()
    obs.update(dt, q, v1, tau)  # nothing was issued at the last measurement: the estimate is held
    np.testing.assert_array_equal(obs.estimate, held)
    obs.reset()
    assert np.all(obs.estimate == 0.0)
    for bad in (0.0, -5.0, float("nan")):
        with pytest.raises(exo_pin.ExoPinError, match="--observer-hz"):
            ResidualObserver(leg, bad)


def test_the_observer_alone_learns_the_standing_legs_statics_and_holds_it(leg):
    """No sensor (``--grf-sensing none --observer-hz 50``): the encoders and the issued torque estimate the body's
    weight on the foot; at rest the residual is exact, so the estimate reaches the statics' load torque and the leg
    stands where the feedback alone sags."""
    load, tau = standing(leg)
    plant = Plant(leg, friction=None, load=load)
    ref = Trajectory(T, np.tile(Q, (N, 1)), np.zeros((N, 7)), np.zeros((N, 7)))
    alone = load_aware(make_controller("ctc", leg), plant, ref, 1000.0, "none", observer_hz=50.0)
    assert alone.sensor is None and alone.observer.cutoff_hz == 50.0
    run = simulate(alone, plant, ref, Sampling(1000.0))
    sag = simulate(make_controller("ctc", leg), plant, ref, Sampling(1000.0))
    known = load.sampled(leg, T).bias(N - 1, run.q[-1], run.v[-1])  # where the leg stands, nearly at rest
    np.testing.assert_allclose(alone.observer.estimate, known, rtol=1e-3, atol=1e-2)
    np.testing.assert_allclose(run.tau[-1], tau, rtol=2e-3, atol=1e-2)  # the statics, where the leg stands
    late = T > 0.15
    assert np.abs(run.q[late] - Q).max() < 0.01 * np.abs(sag.q[late] - Q).max()


def test_which_wrapper_each_setting_gets_and_compute_stays_pure(leg):
    """insole: the sensor and the 50 Hz observer; exact: the sensor alone; none: the bare controller. ``compute`` may
    run twice at a tick (the implicit scheme) with the same answer; only ``advance`` moves the observer."""
    load, _ = standing(leg)
    plant = Plant(leg, friction=None, load=load)
    ref = Trajectory(T, np.tile(Q, (N, 1)), np.zeros((N, 7)), np.zeros((N, 7)))
    ctc = make_controller("ctc", leg)
    insole = load_aware(ctc, plant, ref, 1000.0, "insole")
    assert insole.observer.cutoff_hz == OBSERVER_HZ and insole.sensor.mode == "insole"
    exact = load_aware(ctc, plant, ref, 1000.0, "exact")
    assert exact.observer is None and exact.sensor.mode == "exact"
    assert load_aware(ctc, plant, ref, 1000.0, "none") is ctc
    assert load_aware(make_controller("pd", leg), plant, ref, 1000.0, "insole").name == "pd"  # adds no load
    with pytest.raises(exo_pin.ExoPinError, match="--observer-hz"):
        load_aware(ctc, plant, ref, 1000.0, "insole", observer_hz=-1.0)
    insole.reset()
    r = Reference(Q, np.zeros(7), np.zeros(7))
    q, v = Q + 0.01, np.full(7, 0.1)
    first = insole.compute(0.0, q, v, r)
    np.testing.assert_array_equal(insole.compute(0.0, q, v, r), first)
    insole.advance(1e-3, 0.0, q, v, r)
    insole.compute(1e-3, q, v + 0.05, r)
    insole.advance(1e-3, 1e-3, q, v + 0.05, r)
    assert np.abs(insole.observer.estimate).max() > 0.0


def test_smc_sizes_its_switching_gain_with_the_loads_known_terms(leg):
    """``carry_load``: the demand is |qdd_d + M^-1 (h + d)|, as ABA with -d as the torque gives it."""
    smc = make_controller("smc", leg)
    r = Reference(Q, np.full(7, 0.3), np.zeros(7))
    hanging = smc.demand(r)
    d = np.linspace(10.0, -20.0, 7)
    smc.carry_load(d)
    want = np.abs(r.qdd - pin.aba(leg.model, leg.create_data(), r.q, r.qd, -d))
    np.testing.assert_allclose(smc.demand(r), want, rtol=1e-12)
    assert np.all(np.abs(smc.demand(r) - hanging) > 0.0)
    smc.carry_load(np.zeros(7))
    np.testing.assert_allclose(smc.demand(r), hanging, rtol=1e-12)


@pytest.mark.parametrize("name", ["ctc", "mrctc", "smc", "adaptive", "lqr", "hybrid"])
def test_every_load_aware_controller_holds_the_standing_leg_through_the_insole(leg, name):
    """The static stance (issue 36): the leg standing under the body's weight, each controller that adds the load
    knowing it through the insole (normal force only, 20 ms late, noisy) and the observer: the posture held within a
    fraction of a degree and, once settled, the torque the statics predict."""
    from exo_pin.controllers import network_for

    load, tau = standing(leg)
    plant = Plant(leg, friction=None, load=load)
    ref = Trajectory(T, np.tile(Q, (N, 1)), np.zeros((N, 7)), np.zeros((N, 7)))
    ctl = make_controller(name, leg, net=network_for((name,), None))
    run = simulate(load_aware(ctl, plant, ref, 1000.0, "insole"), plant, ref, Sampling(1000.0))
    assert not run.diverged
    # smc: its boundary layer lets the insole's centre-of-pressure noise through on the foot's light joints (1.2 deg
    # here; 1.9-2.5 deg on walking, docs/guide.md), the one controller that misses its stance target
    assert np.degrees(np.abs(run.q - Q)).max() < (2.0 if name == "smc" else 0.5)
    late = T > 0.2
    np.testing.assert_allclose(run.tau[late].mean(axis=0), tau, rtol=0.02, atol=0.5)
