"""The simulator's compiled steps (exo_pin.sim.plant_kernels) against the numpy steps they replaced."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from exo_pin.leg.dynamics import mass_matrix
from exo_pin.sim import plant_kernels as pk


def test_solve_matches_lapack():
    rng = np.random.default_rng(0)
    for n in (1, 2, 7, 12):
        for _ in range(20):
            A = rng.normal(size=(n, n)) + np.eye(n) * rng.uniform(0, 3)
            b = rng.normal(size=n)
            x = np.empty(n)
            pk._solve_into(A.copy(), b.copy(), x)
            np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)


def test_implicit_step_matches_the_newmark_formula(robot):
    rng = np.random.default_rng(1)
    m, d, fr, h = robot.model, robot.model.createData(), robot.friction, 1e-3
    for _ in range(20):
        q, v = rng.uniform(-1, 1, 7), rng.normal(size=7)
        vm = v + 1e-3 * rng.normal(size=7)
        tau1 = rng.normal(scale=20, size=7)
        kq, kv = -3000 * np.eye(7) + rng.normal(size=(7, 7)), -250 * np.eye(7) + rng.normal(size=(7, 7))
        # the previous numpy step (exo_pin.sim.simulator before the compiled one)
        M = mass_matrix(m, d, q)
        rhs = tau1 - pin.nonLinearEffects(m, d, q, v) + h * (kq @ v) - fr.torque(v)
        lhs = M - h * kv - 0.5 * h * h * kq + h * np.diag(fr.dtorque_dv(vm))
        dv = h * np.linalg.solve(lhs, rhs)
        q_out, v_out = np.empty(7), np.empty(7)
        pk.implicit_step(pin.crba(m, d, q), pin.nonLinearEffects(m, d, q, v), tau1, kq, kv, q, v, vm, h, fr.packed,
                         np.zeros((9, 7)), q_out, v_out)
        np.testing.assert_allclose(v_out, v + dv, rtol=0, atol=1e-13)
        np.testing.assert_allclose(q_out, q + h * v + 0.5 * h * dv, rtol=0, atol=1e-15)


def test_zoh_substep_and_explicit_step(robot):
    rng = np.random.default_rng(2)
    m, d, fr, hs = robot.model, robot.model.createData(), robot.friction, 1e-4
    for _ in range(20):
        q, v, tau = rng.uniform(-1, 1, 7), rng.normal(size=7), rng.normal(scale=20, size=7)
        M = mass_matrix(m, d, q) + hs * np.diag(fr.dtorque_dv(v))
        v1 = v + hs * np.linalg.solve(M, tau - pin.nonLinearEffects(m, d, q, v) - fr.torque(v))
        q1 = q + hs * v1
        qk, vk = q.copy(), v.copy()
        pk.zoh_substep(pin.crba(m, d, q), pin.nonLinearEffects(m, d, q, v), tau, qk, vk, hs, fr.packed,
                       np.zeros((9, 7)))
        np.testing.assert_allclose(vk, v1, rtol=0, atol=1e-12)
        np.testing.assert_allclose(qk, q1, rtol=0, atol=1e-15)
        a = pin.aba(m, d, q, v, tau - fr.torque(v))
        drive, qo, vo = np.empty(7), np.empty(7), np.empty(7)
        pk.friction_drive(tau, v, fr.packed, drive)
        np.testing.assert_allclose(drive, tau - fr.torque(v), rtol=0, atol=1e-13)
        pk.explicit_step(a, q, v, hs, qo, vo)
        np.testing.assert_array_equal(qo, q + hs * v + 0.5 * hs * hs * a)
        np.testing.assert_array_equal(vo, v + hs * a)


def test_state_error_flags_non_finite_states():
    q, v, r = np.zeros(3), np.zeros(3), np.array([0.1, -0.3, 0.2])
    assert pk.state_error(q, v, r) == 0.3
    assert pk.state_error(np.array([0.0, np.nan, 0.0]), v, r) == -1.0
    assert pk.state_error(q, np.array([np.inf, 0.0, 0.0]), r) == -1.0
