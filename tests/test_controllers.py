"""The comparison's controllers: tracking on a perfect model, error dynamics, adaptive regressor,
LQR design, tuning procedure, Jacobians."""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pinocchio as pin
import pytest

from exo_pin.controllers import CONTROLLERS, Hybrid, Reference, make_controller, paper_setting
from exo_pin.controllers.adaptive import link_parameters
from exo_pin.controllers.tuning import error_poles, tuning_inertias
from exo_pin.errors import ExoPinError
from exo_pin.motion.movements import paper_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.networks.mlp import InverseDynamicsNet
from exo_pin.simulate import Plant, simulate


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


def _hold(robot, q_ref, seconds=0.4):
    n = int(seconds * 1000) + 1
    t = np.arange(n) / 1000.0
    z = np.zeros((n, robot.nv))
    return Trajectory(t, np.tile(q_ref, (n, 1)), z, z.copy())


def test_ctc_error_decays_as_its_gains_predict(robot):
    """Eq (44) on a perfect model: e'' + kv e' + kp e = 0; kp = 400, kv = 40 is critically damped at 20 rad/s."""
    q_ref = np.radians([5, 20, 0, 30, 0, 5, 0])
    e0 = np.radians([2, -2, 1, 2, -1, 1, -1])
    ref = _hold(robot, q_ref)
    res = simulate(make_controller("ctc", robot, tuned=False, kp=400.0, kv=40.0), Plant(robot), ref, q0=q_ref - e0)
    w = 20.0
    predicted = np.outer((1 + w * res.t) * np.exp(-w * res.t), e0)
    assert np.abs(res.error - predicted).max() < 0.02 * np.abs(e0).max()
    # and not as a different gain would predict
    w2 = 30.0
    other = np.outer((1 + w2 * res.t) * np.exp(-w2 * res.t), e0)
    assert np.abs(res.error - other).max() > 0.1 * np.abs(e0).max()


def test_mrctc_follows_its_reference_model(robot):
    """mrctc's error follows the model's response e'' + 2w e' + w^2 e = 0 from the initial offset (w = 10),
    much slower than its CTC gains (error poles at -100)."""
    q_ref = np.radians([5, 20, 0, 30, 0, 5, 0])
    e0 = np.radians([2, -2, 1, 2, -1, 1, -1])
    c = make_controller("mrctc", robot, tuned=False, kp=1e4, kv=200.0, model_bandwidth=10.0)
    res = simulate(c, Plant(robot), _hold(robot, q_ref, 0.6), q0=q_ref - e0)
    w = 10.0
    predicted = np.outer((1 + w * res.t) * np.exp(-w * res.t), e0)
    assert np.abs(res.error - predicted).max() < 0.03 * np.abs(e0).max()
    ctc = simulate(make_controller("ctc", robot, tuned=False, kp=1e4, kv=200.0), Plant(robot),
                   _hold(robot, q_ref, 0.6), q0=q_ref - e0)
    k = int(0.1 * 1000)  # at 0.1 s ctc has converged, mrctc is still on the model's way
    assert np.abs(ctc.error[k]).max() < 0.01 * np.abs(e0).max() < np.abs(res.error[k]).max()


def test_adaptive_regressor_times_true_parameters_is_rnea(robot, rng):
    model, data = robot.model, robot.model.createData()
    theta = link_parameters(model)
    for _ in range(5):
        q = rng.uniform(-1, 1, robot.nv)
        v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        Y = pin.computeJointTorqueRegressor(model, data, q, v, a)
        np.testing.assert_allclose(Y @ theta + np.asarray(model.armature) * a, pin.rnea(model, data, q, v, a),
                                   rtol=1e-10, atol=1e-10)


def test_adaptation_reduces_the_error_of_a_mismatched_model(robot):
    """Plant +20 % mass: adaptation cuts the late error 10x without a dead zone; with the default
    dead zone (5e-3 rad/s on s) the error settles at about dead_zone / Lambda."""
    plant = Plant(robot, mass_scale=1.2)
    motion = paper_motion("simultaneous", 100.0)
    fixed = simulate(make_controller("adaptive", robot, gamma=0.0), plant, motion)
    exact = simulate(make_controller("adaptive", robot, dead_zone=0.0), plant, motion)
    default = simulate(make_controller("adaptive", robot), plant, motion)
    tail = slice(2 * motion.n // 3, None)
    late = {k: np.abs(r.error[tail]).max() for k, r in (("fixed", fixed), ("exact", exact), ("default", default))}
    assert late["exact"] < 0.1 * late["fixed"], late
    assert late["default"] < 0.35 * late["fixed"], late
    assert late["default"] < 1.5 * 5e-3 / (3000.0 / 250.0), late


def test_lqr_gain_matches_the_closed_form_on_integrators():
    # scalar integrator x' = u: K = sqrt(q / r)
    K, _, _ = control.lqr(np.zeros((1, 1)), np.ones((1, 1)), np.array([[9.0]]), np.array([[4.0]]))
    assert K[0, 0] == pytest.approx(1.5, rel=1e-9)
    # the tuning rule: on a double integrator of inertia m, Q = diag(Kp^2, Kv^2 - 2 Kp m), R = 1 gives (Kp, Kv)
    kp, kv, m = 3000.0, 250.0, 0.5
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0 / m]])
    K, _, _ = control.lqr(A, B, np.diag([kp ** 2, kv ** 2 - 2 * kp * m]), np.eye(1))
    np.testing.assert_allclose(K.ravel(), [kp, kv], rtol=1e-8)


def test_lqr_on_the_leg_stabilises_its_linearisation(robot):
    c = make_controller("lqr", robot)
    eig = np.linalg.eigvals(c.A - c.B @ c.K)
    assert eig.real.max() < 0
    # close to the hybrid's PD on the heavy hip joints, as the tuning intends
    assert c.Kq[1, 1] == pytest.approx(3000.0, rel=0.05)


def test_tuning_matches_the_hybrid_error_polynomial(robot):
    m = tuning_inertias(robot)
    p1, p2 = error_poles(m)
    np.testing.assert_allclose(p1 + p2, 250.0 / m, rtol=1e-10)
    np.testing.assert_allclose(p1 * p2, 3000.0 / m, rtol=1e-10)
    s = paper_setting(robot)
    np.testing.assert_allclose(s["ctc"]["kp"] * m, 3000.0)
    np.testing.assert_allclose(s["smc"]["lam"] + s["smc"]["bandwidth"], 250.0 / m, rtol=1e-10)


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


def test_hybrid_feedforward_is_the_network(robot, rng):
    net = InverseDynamicsNet()
    net.set_scalers(np.full(23, -2.0), np.full(23, 2.0), np.full(7, -50.0), np.full(7, 50.0))
    c = Hybrid(robot, net=net)
    ref = Reference(rng.normal(size=7) * 0.3, rng.normal(size=7), rng.normal(size=7))
    q, v = ref.q + 0.001, ref.qd - 0.002
    tau = c.compute(0.0, q, v, ref)
    x = np.concatenate([ref.q, ref.qd, ref.qdd, [robot.subject.height_m, robot.subject.mass_kg]])
    import copy

    import torch

    ff = copy.deepcopy(net).double()(torch.from_numpy(x[None])).detach().numpy()[0]  # float64 reference
    np.testing.assert_allclose(c.last_split[0], ff, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(tau, c.last_split[0] + 3000.0 * (ref.q - q) + 250.0 * (ref.qd - v), rtol=1e-12)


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


def test_lqr_inertial_feedforward_is_the_linear_models_input(robot):
    """LQ tracking: the feedforward is M(q0) qdd_d + G(q_d) (+ friction); on a fast gait motion it
    halves the quasi-static form's error at least. Bad options are refused."""
    from exo_pin.dynamics import mass_matrix
    from exo_pin.motion.movements import gait_motion

    c, g = make_controller("lqr", robot), make_controller("lqr", robot, feedforward="gravity")
    ref = Reference(np.full(7, 0.1), np.zeros(7), np.linspace(-3, 3, 7))
    M0 = mass_matrix(robot.model, robot.model.createData(), np.zeros(7))
    np.testing.assert_allclose(c.compute(0.0, ref.q, ref.qd, ref) - g.compute(0.0, ref.q, ref.qd, ref), M0 @ ref.qdd,
                               atol=1e-10)
    traj = gait_motion(1, duration_s=1.5)
    e = {k: np.abs(simulate(x, Plant(robot), traj).error).max() for k, x in (("inertial", c), ("gravity", g))}
    assert e["inertial"] < 0.5 * e["gravity"], e
    with pytest.raises(ValueError, match="feedforward"):
        make_controller("lqr", robot, feedforward="full")
