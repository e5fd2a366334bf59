"""The common tuning procedure (exo_pin.controllers.tuning): tuning inertias, the error polynomial's poles
and every controller's gains from the hybrid's."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.controllers import paper_setting
from exo_pin.controllers.tuning import error_poles, tuning_inertias


def test_tuning_matches_the_hybrid_error_polynomial(robot):
    m = tuning_inertias(robot)
    p1, p2 = error_poles(m)
    np.testing.assert_allclose(p1 + p2, 250.0 / m, rtol=1e-10)
    np.testing.assert_allclose(p1 * p2, 3000.0 / m, rtol=1e-10)
    s = paper_setting(robot)
    np.testing.assert_allclose(s["ctc"]["kp"] * m, 3000.0)
    np.testing.assert_allclose(s["smc"]["lam"] + s["smc"]["bandwidth"], 250.0 / m, rtol=1e-10)


def test_tuning_inertias_are_the_mass_matrix_diagonal(robot):
    from exo_pin.leg.dynamics import mass_matrix

    data = robot.create_data()
    np.testing.assert_array_equal(tuning_inertias(robot), np.diag(mass_matrix(robot.model, data, np.zeros(7))))
    q0 = np.radians([0, 45, 0, 60, 0, 0, 0])
    np.testing.assert_array_equal(tuning_inertias(robot, q0), np.diag(mass_matrix(robot.model, data, q0)))
    assert np.all(tuning_inertias(robot) >= robot.armature)  # armature included


def test_error_poles_by_hand():
    p1, p2 = error_poles(np.array([1.0, 2.0]), kp=6.0, kv=5.0)  # p^2 + 5p + 6 = (p + 2)(p + 3); 2p^2 + 5p + 6: complex
    np.testing.assert_allclose(p1, [2.0, np.sqrt(3.0)], rtol=1e-14)
    np.testing.assert_allclose(p2, [3.0, np.sqrt(3.0)], rtol=1e-14)  # complex pair: critically damped at sqrt(kp/m)
    p1, p2 = error_poles(0.5)  # the hybrid's gains on 0.5 kg m^2: 0.5 p^2 + 250 p + 3000
    assert p1.shape == () and float(p1) == pytest.approx(12.3, abs=0.05) and float(p1 * p2) == pytest.approx(6000.0)


def test_paper_setting_gives_every_controller_the_same_error_dynamics(robot):
    from exo_pin.controllers import CONTROLLERS

    m = tuning_inertias(robot)
    p1, p2 = error_poles(m)
    s = paper_setting(robot, control_rate_hz=2000.0)
    assert set(s) == set(CONTROLLERS)
    for name in ("hybrid", "pd", "pd_gravity"):
        assert s[name] == {"kp": 3000.0, "kv": 250.0}
    np.testing.assert_allclose(s["ctc"]["kv"] * m, 250.0)
    assert s["mrctc"]["model_bandwidth"] == pytest.approx(p1.min())
    np.testing.assert_array_equal(s["smc"]["lam"], p1)
    np.testing.assert_array_equal(s["smc"]["bandwidth"], p2)
    assert s["smc"]["control_rate_hz"] == 2000.0
    assert s["adaptive"] == {"lam": 3000.0 / 250.0, "kd": 250.0}
    Q = s["lqr"]["Q"]
    np.testing.assert_array_equal(Q[:7], 3000.0 ** 2)
    np.testing.assert_allclose(Q[7:], np.maximum(250.0 ** 2 - 2 * 3000.0 * m, 1e-6 * 250.0 ** 2))
    np.testing.assert_array_equal(s["lqr"]["R"], np.ones(7))
    assert paper_setting(robot, kp=100.0, kv=20.0)["pd"] == {"kp": 100.0, "kv": 20.0}
