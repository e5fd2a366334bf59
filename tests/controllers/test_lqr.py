"""LQR (exo_pin.controllers.lqr): the gain against closed forms, the leg's stabilised linearisation, and
LQ tracking's inertial feedforward."""

from __future__ import annotations

import control
import numpy as np
import pytest

from exo_pin.controllers import Reference, make_controller
from exo_pin.sim.simulator import Plant, simulate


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


def test_lqr_inertial_feedforward_is_the_linear_models_input(robot):
    """LQ tracking: the feedforward is M(q0) qdd_d + G(q_d) (+ friction); on a fast gait motion it
    halves the quasi-static form's error at least. Bad options are refused."""
    from exo_pin.leg.dynamics import mass_matrix
    from exo_pin.motion.movements import random_motion

    c, g = make_controller("lqr", robot), make_controller("lqr", robot, feedforward="gravity")
    ref = Reference(np.full(7, 0.1), np.zeros(7), np.linspace(-3, 3, 7))
    M0 = mass_matrix(robot.model, robot.model.createData(), np.zeros(7))
    np.testing.assert_allclose(c.compute(0.0, ref.q, ref.qd, ref) - g.compute(0.0, ref.q, ref.qd, ref), M0 @ ref.qdd,
                               atol=1e-10)
    traj = random_motion(1, duration_s=1.5)
    e = {k: np.abs(simulate(x, Plant(robot), traj).error).max() for k, x in (("inertial", c), ("gravity", g))}
    assert e["inertial"] < 0.5 * e["gravity"], e
    with pytest.raises(ValueError, match="feedforward"):
        make_controller("lqr", robot, feedforward="full")
