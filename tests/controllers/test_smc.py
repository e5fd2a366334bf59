"""Sliding mode on gait: switching gain from the model-error bound, a boundary layer the
sampling can carry, and no chatter in the torque."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.controllers import make_controller
from exo_pin.controllers.base import Reference
from exo_pin.controllers.smc import SlidingMode
from exo_pin.motion.walking import walking_motion
from exo_pin.sampling import Sampling
from exo_pin.sim.simulator import Plant, simulate

CHATTER_LIMIT = 2.0
"""Stated bound: the torque's turning rate (sign flips of its increments, per second) at most
this many times the ideal torque's plus 20 /s (a chattering loop turns at every sample: 1,000 /s
at 1 kHz, which the previous fixed 0.5 rad/s layer did under sampled control)."""


def turning_rate(tau: np.ndarray, t: np.ndarray, tol: float = 1e-3) -> np.ndarray:
    """Sign flips per second of each joint's torque increments larger than ``tol`` N m."""
    d = np.diff(tau, axis=0)
    out = []
    for j in range(tau.shape[1]):
        x = d[:, j][np.abs(d[:, j]) > tol]
        out.append(np.count_nonzero(np.diff(np.sign(x))) / (t[-1] - t[0]))
    return np.array(out)


@pytest.fixture(scope="module")
def walk():
    return walking_motion("fast", 2.0, 1000.0, 0.9)


@pytest.mark.parametrize("scheme", ["implicit", "zoh"])
def test_smc_does_not_chatter_on_walking(robot, walk, scheme):
    res = simulate(make_controller("smc", robot), Plant(robot), walk, sampling=Sampling(scheme=scheme))
    assert not res.diverged, res.message
    assert max(res.metrics()["max_abs_error_deg"]) < 0.1
    rate, ideal = turning_rate(res.tau, res.t), turning_rate(res.tau_ideal, res.t)
    assert np.all(rate <= CHATTER_LIMIT * ideal + 20.0), (rate, ideal)


def test_the_bound_discriminates_chatter(robot, walk):
    """A layer faster than the sampling (omega = 5,000 1/s at 1 kHz, unclipped) turns at nearly
    every sample: the chatter test above can fail."""
    c = SlidingMode(robot, lam=12.0, bandwidth=5000.0, control_rate_hz=1e5)  # clip bypassed
    res = simulate(c, Plant(robot), walk, sampling=Sampling(scheme="zoh"))
    rate, ideal = turning_rate(res.tau, res.t), turning_rate(res.tau_ideal, res.t)
    assert np.any(rate > CHATTER_LIMIT * ideal + 20.0)


def test_switching_gain_covers_the_model_error_and_the_layer_fits_the_rate(robot, walk, rng):
    c = make_controller("smc", robot, sampling=Sampling(500.0))
    assert np.all(c.omega <= 100.0 + 1e-12)
    # eta >= model_error times the rigid-body acceleration the reference asks for, M^-1 (tau - friction)
    import pinocchio as pin

    data = robot.model.createData()
    for k in rng.integers(0, walk.n, 5):
        ref = Reference(walk.q[k], walk.qd[k], walk.qdd[k])
        tau = pin.rnea(robot.model, data, ref.q, ref.qd, ref.qdd)
        M = pin.crba(robot.model, data, ref.q)
        M = np.triu(M) + np.triu(M, 1).T
        a_eq = np.linalg.solve(M, tau)
        eta = c.switching_gain(ref)
        np.testing.assert_array_less(c.model_error * np.abs(a_eq) - 1e-9, eta - c.eta0)
    # the peak is held across ticks, and reset forgets it
    ref = Reference(walk.q[100], walk.qd[100], walk.qdd[100])
    c.advance(1e-3, 0.0, ref.q, ref.qd, ref)
    calm = Reference(walk.q[100], np.zeros(robot.nv), np.zeros(robot.nv))
    assert np.all(c.switching_gain(calm) >= c.switching_gain(ref) - 1e-12)
    c.reset()
    assert np.all(c.peak == 0)


def test_bad_smc_options_are_refused(robot):
    for bad in ({"lam": 0.0}, {"bandwidth": -1.0}, {"model_error": -0.1}, {"eta0": 0.0},
                {"control_rate_hz": 0.0}):
        with pytest.raises(ValueError):
            SlidingMode(robot, **bad)
