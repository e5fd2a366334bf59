"""exo_pin.stance.load: a trial's pelvis motion and ground reaction as the bias they add to the fixed-base leg, and the
plant carrying it in every scheme (a leg standing under body weight held still by the torques statics predict)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.controllers.base import Controller
from exo_pin.leg.loads import BaseMotion, MovingBase, Wrench, loaded_inverse_dynamics
from exo_pin.motion.pelvis import PelvisMotion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sampling import Sampling
from exo_pin.sim.plant import Plant
from exo_pin.sim.simulator import simulate
from exo_pin.stance.load import StanceLoad

Q = np.radians([2.0, 10.0, 0.0, 15.0, 0.0, 5.0, 0.0])


@pytest.fixture(scope="module")
def leg():
    return exo_pin.load_subject(exo_pin.Subject(height_m=1.75, mass_kg=70.0), "winter", geometry=False, friction=None)


def pelvis(rotation=np.eye(3), position=(0.0, 0.0, 0.9), velocity=(0.0, 0.0, 0.0), acceleration=(0.0, 0.0, 0.0),
           omega=(0.0, 0.0, 0.0), alpha=(0.0, 0.0, 0.0)):
    """``pelvis_at`` of a pelvis moving uniformly: the same state at every time."""
    def at(times):
        n = np.size(times)
        rep = lambda x: np.tile(np.asarray(x, dtype=float), (n, 1))  # noqa: E731
        return PelvisMotion(np.asarray(times), np.tile(rotation, (n, 1, 1)), rep(position), rep(velocity),
                            rep(acceleration), rep(omega), rep(alpha))
    return at


def test_the_bias_completes_the_fixed_leg_into_the_moving_one(leg):
    rng = np.random.default_rng(3)
    R = pin.rpy.rpyToMatrix(0.1, -0.2, 0.3)
    motion = dict(rotation=R, velocity=(1.2, 0.1, -0.05), acceleration=(0.5, -0.3, 2.0), omega=(0.3, -0.8, 0.4),
                  alpha=(4.0, -6.0, 2.0))
    t = np.linspace(0.0, 1.0, 11)
    F, P, M = np.array([40.0, -15.0, 650.0]), np.array([0.15, 0.05, 0.0]), np.array([0.0, 0.0, 3.0])
    load = StanceLoad(pelvis(**motion), t, np.tile(F, (11, 1)), np.tile(P, (11, 1)), np.tile(M, (11, 1)))
    at = load.sampled(leg, t)
    data = leg.create_data()
    base = MovingBase(leg)
    for k in range(5):
        q, v, a = Q + 0.2 * rng.standard_normal(7), rng.standard_normal(7), 5 * rng.standard_normal(7)
        lhs = pin.crba(leg.model, data, q) @ a + pin.nonLinearEffects(leg.model, data, q, v) + at.bias(k, q, v)
        want = base.inverse_dynamics(BaseMotion(R, (0.0, 0.0, 0.9), motion["velocity"], motion["omega"],
                                                motion["acceleration"], motion["alpha"]), q, v, a, [Wrench("foot", F, P, M)])
        np.testing.assert_allclose(lhs, want, rtol=1e-10, atol=1e-9)
    still = StanceLoad(pelvis(), t, np.zeros((11, 3)), np.zeros((11, 3)), np.zeros((11, 3))).sampled(leg, t)
    np.testing.assert_allclose(still.bias(0, Q, np.ones(7)), 0.0, atol=1e-10)  # upright, still, unloaded: nothing


class Constant(Controller):
    name = "constant"

    def __init__(self, tau):
        super().__init__()
        self.tau = tau

    def compute(self, t, q, v, ref):
        return self.tau.copy()

    def feedback_jacobian(self, t, q, v, ref):
        return np.zeros((7, 7)), np.zeros((7, 7))


@pytest.mark.parametrize("scheme", ["implicit", "explicit", "zoh", "radau"])
def test_a_standing_leg_held_by_the_statics_torque_stays_put_in_every_scheme(leg, scheme):
    """The pelvis still at 0.9 m, the foot carrying the body's weight 8 cm before the ankle: the plant given the torque the
    statics predict (RNEA with the wrench, by hand elsewhere: tests/leg/test_loads.py) does not move; without the
    load the same torque throws it."""
    data = leg.create_data()
    pin.framesForwardKinematics(leg.model, data, Q)
    foot = data.oMf[leg.model.getFrameId("foot")].translation + np.array([0.08, 0.0, 0.9])  # the COP before the ankle
    F = np.array([0.0, 0.0, 70.0 * 9.81])
    tau = loaded_inverse_dynamics(leg.model, data, Q, np.zeros(7), np.zeros(7),
                                  [Wrench("foot", F, foot - np.array([0.0, 0.0, 0.9]))])
    t = np.linspace(0.0, 0.3, 301)
    load = StanceLoad(pelvis(), t, np.tile(F, (301, 1)), np.tile(foot, (301, 1)), np.zeros((301, 3)))
    ref = Trajectory(t, np.tile(Q, (301, 1)), np.zeros((301, 7)), np.zeros((301, 7)))
    run = simulate(Constant(tau), Plant(leg, friction=None, load=load), ref, Sampling(1000.0, scheme=scheme))
    assert not run.diverged and np.abs(run.q - Q).max() < 1e-6
    loose = simulate(Constant(tau), Plant(leg, friction=None), ref, Sampling(1000.0, scheme=scheme))
    assert loose.diverged or np.abs(loose.q - Q).max() > 0.1
    assert abs(tau[5]) > 30.0  # the ankle carries the body


def test_times_outside_the_trial_are_refused(leg):
    t = np.linspace(0.0, 1.0, 11)
    z = np.zeros((11, 3))
    with pytest.raises(exo_pin.ExoPinError, match=r"outside the load's 0-1 s"):
        StanceLoad(pelvis(), t, z, z, z).sampled(leg, np.linspace(0.0, 2.0, 5))


def test_the_motions_own_inverse_dynamics_is_rnea_plus_the_loads_bias(leg):
    from exo_pin.stance.load import inverse_dynamics_along

    rng = np.random.default_rng(5)
    t = np.linspace(0.0, 1.0, 11)
    q, qd, qdd = Q + 0.1 * rng.standard_normal((11, 7)), rng.standard_normal((11, 7)), rng.standard_normal((11, 7))
    data = leg.create_data()
    bare = np.array([pin.rnea(leg.model, data, a, b, c) for a, b, c in zip(q, qd, qdd)])
    np.testing.assert_array_equal(inverse_dynamics_along(leg.model, q, qd, qdd), bare)  # the same operations
    F = np.tile([0.0, 0.0, 600.0], (11, 1))
    at = StanceLoad(pelvis(), t, F, np.tile([0.1, 0.0, 0.0], (11, 1)), np.zeros((11, 3))).sampled(leg, t)
    want = bare + np.array([at.bias(k, q[k], qd[k]) for k in range(11)])
    np.testing.assert_array_equal(inverse_dynamics_along(leg.model, q, qd, qdd, at), want)
