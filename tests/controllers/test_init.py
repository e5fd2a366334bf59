"""The controllers' registry (exo_pin/controllers/__init__.py: CONTROLLERS, make_controller): every controller
tracks on a perfect model within its stated bound, the analytic Jacobians, tuned gains and refused requests."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from exo_pin.controllers import CONTROLLERS, Hybrid, Reference, make_controller, paper_setting
from exo_pin.errors import ExoPinError
from exo_pin.motion.movements import paper_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.networks.mlp import InverseDynamicsNet
from exo_pin.sampling import Sampling
from exo_pin.sim.simulator import Plant, simulate


def _head(traj: Trajectory, seconds: float) -> Trajectory:
    n = int(seconds * 1000) + 1
    return Trajectory(traj.t[:n], traj.q[:n], traj.qd[:n], traj.qdd[:n], name=traj.name)


@pytest.fixture(scope="module")
def short_motion():
    """The first 1.5 s of the simultaneous movement at 100 deg/s (every joint moving)."""
    return _head(paper_motion("simultaneous", 100.0), 1.5)


# Stated bounds (deg) on a perfect model, implicit scheme at 1 kHz.
TRACKING_BOUND_DEG = {"hybrid": 0.1, "ctc": 0.005, "mrctc": 0.005, "smc": 0.005, "adaptive": 0.005,
                      "lqr": 0.5, "pd": 1.0, "pd_gravity": 0.5}


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_each_controller_tracks_a_short_motion(name, robot, short_motion, controller_options):
    res = simulate(make_controller(name, robot, **controller_options(name)), Plant(robot), short_motion)
    m = res.metrics()
    assert not m["diverged"], m["message"]
    assert max(m["max_abs_error_deg"]) < TRACKING_BOUND_DEG[name]
    assert m["mean_tick_us"] > 0


def test_the_bounds_are_not_vacuous(robot, short_motion):
    """PD without feedforward misses the model-based bound by far: the bounds discriminate."""
    res = simulate(make_controller("pd", robot), Plant(robot), short_motion)
    assert max(res.metrics()["max_abs_error_deg"]) > 20 * TRACKING_BOUND_DEG["ctc"]


@pytest.mark.parametrize("name", ["pd", "pd_gravity", "hybrid", "lqr"])
def test_analytic_feedback_jacobian_matches_finite_differences(name, robot, rng, controller_options):
    c = make_controller(name, robot, **controller_options(name))
    q = rng.uniform(-0.5, 0.5, robot.nv)
    v = rng.normal(size=robot.nv)
    ref = Reference(q + 0.01, v + 0.01, rng.normal(size=robot.nv))
    kq, kv = c.feedback_jacobian(0.0, q, v, ref)
    fq, fv = _fd(c, q, v, ref)
    np.testing.assert_allclose(kq, fq, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(kv, fv, rtol=1e-5, atol=1e-4)


def _fd(c, q, v, ref):
    from exo_pin.controllers.base import Controller

    return Controller.feedback_jacobian(c, 0.0, q, v, ref)


def test_bad_controller_requests_are_refused(robot, bare_robot):
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("pid", robot)
    with pytest.raises(ValueError, match="gains must be positive"):
        make_controller("pd", robot, kp=-1.0)
    with pytest.raises(ValueError, match="no subject"):
        Hybrid(dataclasses.replace(bare_robot, subject=None), net=InverseDynamicsNet())
    with pytest.raises(ExoPinError, match="net must be a network, got 'paper'; resolve") as info:
        make_controller("hybrid", robot, net="paper")  # a controller never resolves a name
    assert info.value.option == "net"
    with pytest.raises(ExoPinError, match="net must be a network, got None"):
        make_controller("hybrid", robot)


def test_the_registry_names_every_controller_in_the_tables_order():
    assert list(CONTROLLERS) == ["hybrid", "ctc", "mrctc", "smc", "adaptive", "lqr", "pd", "pd_gravity"]
    assert all(cls.name == name for name, cls in CONTROLLERS.items())
    assert set(TRACKING_BOUND_DEG) == set(CONTROLLERS)


def test_make_controller_takes_the_tuned_gains_unless_told_otherwise(robot):
    tuned = make_controller("ctc", robot)
    np.testing.assert_array_equal(tuned.kp, paper_setting(robot)["ctc"]["kp"])
    np.testing.assert_array_equal(tuned.kv, paper_setting(robot)["ctc"]["kv"])
    plain = make_controller("ctc", robot, tuned=False)
    np.testing.assert_array_equal(plain.kp, np.full(7, 400.0))  # the class's own defaults
    np.testing.assert_array_equal(plain.kv, np.full(7, 40.0))
    mixed = make_controller("ctc", robot, kv=10.0)  # an option overrides one tuned gain, the rest stay tuned
    np.testing.assert_array_equal(mixed.kp, tuned.kp)
    np.testing.assert_array_equal(mixed.kv, np.full(7, 10.0))
    slow = make_controller("smc", robot, sampling=Sampling(500.0))
    assert np.all(slow.omega <= 100.0 + 1e-12) and not np.all(make_controller("smc", robot).omega <= 100.0 + 1e-12)
    with pytest.raises(ExoPinError, match=r"^controller: unknown controller 'pid'; available: hybrid, ctc, mrctc, smc, "
                                          r"adaptive, lqr, pd, pd_gravity$") as info:
        make_controller("pid", robot)
    assert info.value.option == "controller"


def test_the_network_is_resolved_once_for_the_controllers_that_take_one(robot):
    from exo_pin.controllers import CONTROLLERS, network_for, takes_network
    from exo_pin.networks import resolve

    assert [n for n in CONTROLLERS if takes_network(n)] == ["hybrid"]
    assert network_for(["ctc", "pd"], "no/such/folder") is None  # no controller takes one: nothing is read
    shipped = network_for(["ctc", "hybrid"], "paper")
    assert shipped is resolve("paper") and shipped.network_name == "paper"
    assert network_for(["hybrid"]).network_name == "lagrangian"  # the default shipped network
    assert network_for(["hybrid"], shipped) is shipped          # a model: as it is
    with pytest.raises(ExoPinError, match=r"^controllers: unknown 'pid'"):
        network_for(["pid"])
    ctc = make_controller("ctc", robot, net=shipped)  # the others are built without it
    assert not hasattr(ctc, "mlp") and make_controller("hybrid", robot, net=shipped).takes_network
    with pytest.raises(ExoPinError, match="net must be a network"):
        make_controller("hybrid", robot)  # the hybrid without one is refused by the hybrid
