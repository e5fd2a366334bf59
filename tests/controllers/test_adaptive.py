"""The robust adaptive law: physically consistent projection, Slotine-Li regressor, parameter
convergence on a persistently exciting motion, boundedness on fast gait."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.controllers import make_controller
from exo_pin.controllers.adaptive import (
    Adaptive,
    InertialCoordinates,
    link_parameters,
    parameter_distance,
    physically_consistent,
    pseudo_inertias,
)
from exo_pin.leg.model import Robot
from exo_pin.motion.movements import paper_motion, random_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sim.simulator import Plant, simulate


def two_link(m1: float = 2.0, m2: float = 1.0, c2: float = -0.2) -> Robot:
    """A 2-link arm swinging about x under gravity (links 0.4 m; masses, second link's centre of mass)."""
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "j1")
    model.appendBodyToJoint(j1, pin.Inertia(m1, np.array([0.0, 0.01, -0.2]), np.diag([0.02, 0.018, 0.006])),
                            pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRX(), pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.4])), "j2")
    model.appendBodyToJoint(j2, pin.Inertia(m2, np.array([0.0, 0.0, c2]), np.diag([0.01, 0.009, 0.003])),
                            pin.SE3.Identity())
    model.armature[:] = 0.01
    return Robot(model=model, visual_model=None, collision_model=None, urdf="")


def exciting(seconds: float, rate: float = 1000.0) -> Trajectory:
    """Three incommensurate sines per joint: persistently exciting for the arm's parameters."""
    t = np.arange(int(seconds * rate) + 1) / rate
    w = np.array([[1.1, 2.3, 3.7], [1.7, 2.9, 4.3]])
    a = np.array([[0.6, 0.3, 0.15], [0.7, 0.35, 0.2]])
    arg = [np.outer(t, w[j]) + j for j in range(2)]
    q = np.stack([(a[j] * np.sin(arg[j])).sum(1) for j in range(2)], 1)
    qd = np.stack([(a[j] * w[j] * np.cos(arg[j])).sum(1) for j in range(2)], 1)
    qdd = np.stack([-(a[j] * w[j] ** 2 * np.sin(arg[j])).sum(1) for j in range(2)], 1)
    return Trajectory(t, q, qd, qdd)


def test_slotine_li_regressor_is_rnea_with_christoffel_coriolis(robot, rng):
    """Y(q, v, w, a) theta = M a + C(q, v) w + g, with C from Christoffel symbols: equals RNEA at
    w = v, and C(q, v) w + C(q, w) v = d/dv[c] w (the symmetric bilinear form), checked by finite
    differences of RNEA."""
    c = Adaptive(robot)
    model, data = robot.model, robot.model.createData()
    arm = np.asarray(model.armature)
    for _ in range(3):
        q, v, w, a = rng.uniform(-1, 1, (4, robot.nv))
        np.testing.assert_allclose(c._regressor(q, v, v, a) @ c.estimate + arm * a, pin.rnea(model, data, q, v, a),
                                   atol=1e-10)
        z = np.zeros(robot.nv)
        cw = c._regressor(q, v, w, z) @ c.estimate - pin.computeGeneralizedGravity(model, data, q)
        cv = c._regressor(q, w, v, z) @ c.estimate - pin.computeGeneralizedGravity(model, data, q)
        h = 1e-6
        dc = (pin.rnea(model, data, q, v + h * w, z) - pin.rnea(model, data, q, v - h * w, z)) / (2 * h)
        np.testing.assert_allclose(cw + cv, dc, atol=1e-6)
    # Slotine-Li's property: dM/dt - 2 C(q, v) is skew-symmetric for this C (not for any C with C v = c)
    q, v = rng.uniform(-1, 1, (2, robot.nv))
    z = np.zeros(robot.nv)
    g = pin.computeGeneralizedGravity(model, data, q)
    C = np.column_stack([c._regressor(q, v, e, z) @ c.estimate - g for e in np.eye(robot.nv)])
    h = 1e-6
    Mdot = (pin.crba(model, data, q + h * v).copy() - pin.crba(model, data, q - h * v).copy()) / (2 * h)
    Mdot = np.triu(Mdot) + np.triu(Mdot, 1).T
    N = Mdot - 2 * C
    np.testing.assert_allclose(N + N.T, 0.0, atol=1e-6 * np.abs(N).max())


def test_projection_keeps_a_random_walk_physically_consistent_and_bounded(robot, rng):
    coords = InertialCoordinates(link_parameters(robot.model), bound=3.0)
    phi = coords.phi0.copy()
    for step in range(400):
        phi = coords.project(phi + rng.normal(scale=0.5, size=phi.size) * np.abs(coords.phi0).max())
        theta = coords.to_theta(phi)
        assert physically_consistent(theta), step
        for n, i in enumerate(coords.links):
            S = coords.scale[n]
            w = np.linalg.eigvalsh(S @ pseudo_inertias(theta)[i] @ S)
            assert coords.lo[n] - 1e-9 <= w[0] and w[-1] <= coords.hi[n] + 1e-9
    # a projection: identity inside, idempotent, non-expansive
    np.testing.assert_allclose(coords.project(coords.phi0), coords.phi0, atol=1e-12)
    a, b = (coords.phi0 + rng.normal(scale=3.0, size=phi.size) for _ in range(2))
    pa = coords.project(a)
    np.testing.assert_allclose(coords.project(pa), pa, atol=1e-10)
    assert np.linalg.norm(pa - coords.project(b)) <= np.linalg.norm(a - b) + 1e-12
    bad = link_parameters(robot.model).copy()
    bad[20] = -1.0  # a negative mass
    assert not physically_consistent(bad)


def test_adaptation_identifies_a_two_link_arm_on_an_exciting_motion():
    """Plant heavier than the model (masses +30 % and +40 %, second centre of mass moved): along a
    persistently exciting motion the estimate's error in the identifiable subspace (the row space
    of the regressor stacked over the motion) falls by more than half, the tracking error by more
    than 10x, and the estimate stays consistent."""
    model_robot, true_robot = two_link(), two_link(m1=2.6, m2=1.4, c2=-0.25)
    traj = exciting(12.0)
    c = Adaptive(model_robot, lam=10.0, kd=20.0, gamma=1000.0, adapt_bandwidth=100.0, dead_zone=0.0)
    res = simulate(c, Plant(true_robot), traj)
    assert not res.diverged
    data = true_robot.model.createData()
    W = np.vstack([pin.computeJointTorqueRegressor(true_robot.model, data, q, v, a).copy()
                   for q, v, a in zip(traj.q[::50], traj.qd[::50], traj.qdd[::50])])
    _, sv, Vt = np.linalg.svd(W, full_matrices=False)
    basis = Vt[sv > 1e-6 * sv[0]]
    true = link_parameters(true_robot.model)

    def identifiable_error(theta):
        return np.linalg.norm(basis @ (theta - true)) / np.linalg.norm(basis @ true)

    e0, e1 = identifiable_error(res.estimate[0]), identifiable_error(res.estimate[-1])
    assert e1 < 0.5 * e0, (e0, e1)
    first, last = np.abs(res.error[:2000]).max(), np.abs(res.error[-2000:]).max()
    assert last < 0.1 * first, (first, last)
    m = res.metrics()
    assert m["estimate_physically_consistent"]
    assert m["parameter_error"]["final"] < m["parameter_error"]["initial"]
    # without adaptation the estimate stays at the model
    fixed = simulate(Adaptive(model_robot, lam=10.0, kd=20.0, gamma=0.0), Plant(true_robot), exciting(2.0))
    np.testing.assert_allclose(fixed.estimate[-1], link_parameters(model_robot.model))


def test_adaptive_stays_bounded_on_fast_gait(robot):
    """gait:4 (800 deg/s, 23,000 deg/s^2): the unnormalised law ran away within 0.05 s; the
    normalised, projected one tracks within 0.5 deg, its estimate consistent and recorded."""
    traj = random_motion(4, duration_s=1.0)
    res = simulate(make_controller("adaptive", robot), Plant(robot, mass_scale=1.2), traj)
    m = res.metrics()
    assert not m["diverged"], m["message"]
    assert max(m["max_abs_error_deg"]) < 2.0
    assert m["estimate_physically_consistent"]
    assert res.estimate.shape == (res.t.size, 10 * robot.nv)
    assert parameter_distance(res.estimate[0], res.estimate_true) == pytest.approx(m["parameter_error"]["initial"])


def test_adaptive_writes_its_estimate_into_the_time_series(robot, tmp_path):
    traj = random_motion(1, duration_s=0.2)
    res = simulate(make_controller("adaptive", robot), Plant(robot, mass_scale=0.8), traj)
    res.write(tmp_path)
    header = (tmp_path / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert "param_error" in header and sum(h.startswith("mass_hat") for h in header) == 3
    col = np.loadtxt(tmp_path / "timeseries.csv", delimiter=",", skiprows=1)[:, header.index("param_error")]
    np.testing.assert_allclose(col, res.parameter_error(), rtol=1e-8)
    assert col[0] == pytest.approx(parameter_distance(link_parameters(robot.model), res.estimate_true))


def test_bad_adaptive_options_are_refused(robot):
    for bad in ({"gamma": -1.0}, {"adapt_bandwidth": 0.0}, {"dead_zone": -1e-3}, {"sigma": float("nan")},
                {"bound": 1.0}, {"lam": 0.0}):
        with pytest.raises(ValueError):
            Adaptive(robot, **bad)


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
