"""Dynamics identities on random states (the leg, the bare leg, the Panda), energy, gravity by hand, the hip gimbal."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import exo_pin
from exo_pin.errors import SingularConfigurationError
from exo_pin.leg import dynamics as dyn
from tests.conftest import random_state

ROBOTS = ["robot", "bare_robot", "panda"]


@pytest.fixture(params=ROBOTS)
def any_robot(request):
    return request.getfixturevalue(request.param)


def test_mass_matrix_symmetric_positive_definite(any_robot, rng):
    data = any_robot.create_data()
    for _ in range(50):
        q, _, _ = random_state(any_robot, rng)
        M = dyn.mass_matrix(any_robot.model, data, q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M)[0] > 1e-6


def test_rnea_is_mass_matrix_times_a_plus_nle(any_robot, rng):
    m, data = any_robot.model, any_robot.create_data()
    for _ in range(50):
        q, v, a = random_state(any_robot, rng)
        tau = dyn.inverse_dynamics(m, data, q, v, a)
        expected = dyn.mass_matrix(m, data, q) @ a + dyn.nonlinear_effects(m, data, q, v)
        np.testing.assert_allclose(tau, expected, rtol=1e-10, atol=1e-10)


def test_nle_at_rest_is_gravity_and_v_is_the_rest(any_robot, rng):
    m, data = any_robot.model, any_robot.create_data()
    for _ in range(20):
        q, v, _ = random_state(any_robot, rng)
        np.testing.assert_allclose(dyn.nonlinear_effects(m, data, q, np.zeros(m.nv)), dyn.gravity(m, data, q), atol=1e-12)
        np.testing.assert_allclose(
            dyn.coriolis_centrifugal(m, data, q, v) + dyn.gravity(m, data, q), dyn.nonlinear_effects(m, data, q, v), atol=1e-12
        )
        # V is quadratic in v.
        np.testing.assert_allclose(dyn.coriolis_centrifugal(m, data, q, 2 * v), 4 * dyn.coriolis_centrifugal(m, data, q, v),
                                   rtol=1e-10, atol=1e-10)


def test_aba_inverts_rnea_with_and_without_friction(robot, rng):
    m, data = robot.model, robot.create_data()
    for _ in range(50):
        q, v, a = random_state(robot, rng)
        for friction in (None, robot.friction):
            tau = dyn.inverse_dynamics(m, data, q, v, a, friction=friction)
            np.testing.assert_allclose(dyn.forward_dynamics(m, data, q, v, tau, friction=friction), a, rtol=1e-9, atol=1e-9)


def test_friction_enters_as_eq38(robot, rng):
    m, data = robot.model, robot.create_data()
    q, v, a = random_state(robot, rng)
    diff = dyn.inverse_dynamics(m, data, q, v, a, friction=robot.friction) - dyn.inverse_dynamics(m, data, q, v, a)
    np.testing.assert_allclose(diff, robot.friction.torque(v), atol=1e-12)


def test_kinetic_energy_is_half_vMv(any_robot, rng):
    m, data = any_robot.model, any_robot.create_data()
    for _ in range(30):
        q, v, _ = random_state(any_robot, rng)
        ke = dyn.kinetic_energy(m, data, q, v)
        np.testing.assert_allclose(ke, 0.5 * v @ dyn.mass_matrix(m, data, q) @ v, rtol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7), st.integers(0, 6))
def test_gravity_is_gradient_of_potential(robot, u, j):
    lo, hi = robot.position_limits
    q = lo + (np.asarray(u) + 1.0) / 2.0 * (hi - lo)
    m, data = robot.model, robot.create_data()
    h = 1e-6
    e = np.zeros(7)
    e[j] = h
    grad = (dyn.potential_energy(m, data, q + e) - dyn.potential_energy(m, data, q - e)) / (2 * h)
    assert abs(dyn.gravity(m, data, q)[j] - grad) < 1e-6 * max(1.0, abs(grad))


def test_gravity_holds_leg_against_weight(robot):
    """Hand-computed: thigh horizontal forward, shank vertical, foot pointing forward.

    Hip flexion 90 deg turns the thigh to +x; knee flexion 90 deg brings the shank back to
    vertical, so the foot (COM ``foot.com`` ahead of the ankle) points forward again. The
    holding torque at the hip is the weights' moment about the hip axis.
    """
    an = robot.anthropometry
    q = np.zeros(7)
    q[1] = q[3] = np.pi / 2
    g = dyn.gravity(robot.model, robot.create_data(), q)
    l1 = an.thigh.length
    moment = 9.81 * (an.thigh.mass * an.thigh.com + an.shank.mass * l1 + an.foot.mass * (l1 + an.foot.com))
    np.testing.assert_allclose(g[1], moment, rtol=1e-9)
    # About the knee only the foot's weight has a lever arm; it pulls the knee into flexion, so the
    # holding torque is an extension torque (negative).
    np.testing.assert_allclose(g[3], -9.81 * an.foot.mass * an.foot.com, rtol=1e-9)


def test_frictionless_torque_free_rollout_conserves_energy(bare_robot, rng):
    """1 s of free swinging (no friction, no torque) from a random state: energy drift < 1e-8 J."""
    robot = exo_pin.load_subject(bare_robot.subject, geometry=False, friction=None)  # with armature
    m, data = robot.model, robot.create_data()
    q0, v0, _ = random_state(robot, rng, margin_deg=30)
    v0 = 0.5 * v0

    def rhs(_t, x):
        return np.concatenate([x[7:], dyn.forward_dynamics(m, data, x[:7], x[7:], np.zeros(7))])

    sol = solve_ivp(rhs, (0.0, 1.0), np.concatenate([q0, v0]), method="DOP853", rtol=1e-11, atol=1e-11,
                    dense_output=False, t_eval=np.linspace(0, 1, 51))
    assert sol.success
    energy = [dyn.kinetic_energy(m, data, x[:7], x[7:]) + dyn.potential_energy(m, data, x[:7]) for x in sol.y.T]
    assert np.ptp(energy) < 1e-8, np.ptp(energy)
    assert np.ptp(sol.y[:7], axis=1).max() > 0.1  # it really moved


def test_armature_keeps_mass_matrix_regular_at_gimbal(robot, bare_robot):
    q = np.zeros(7)
    q[1] = np.pi / 2
    lam = dyn.min_mass_eigenvalue(robot.model, robot.create_data(), q)
    # Joints 1 and 3 aligned: their combined motion only sees the two armatures, 0.01 kg m^2 each:
    # the null direction (1, 0, -1)/sqrt(2) has inertia (0.01 + 0.01) / 2 = 0.01 kg m^2.
    assert lam == pytest.approx(0.01, rel=1e-6)
    data = bare_robot.create_data()
    assert abs(dyn.min_mass_eigenvalue(bare_robot.model, data, q)) < 1e-12
    with pytest.raises(SingularConfigurationError, match="singular"):
        dyn.forward_dynamics(bare_robot.model, data, q, np.zeros(7), np.zeros(7))
    # Slightly off the singularity the bare model is regular again.
    q[1] -= 0.05
    assert np.all(np.isfinite(dyn.forward_dynamics(bare_robot.model, data, q, np.zeros(7), np.zeros(7))))


def test_shape_errors_name_the_argument(robot):
    data = robot.create_data()
    with pytest.raises(ValueError, match="q: expected shape"):
        dyn.mass_matrix(robot.model, data, np.zeros(6))
    with pytest.raises(ValueError, match="tau: expected shape"):
        dyn.forward_dynamics(robot.model, data, np.zeros(7), np.zeros(7), np.zeros(3))


# ---- Issue 33: a pin.Data of another model is refused before Pinocchio sees it ----

_FOREIGN_DATA = r'''
import sys
import numpy as np
import pinocchio as pin
import exo_pin
from exo_pin.leg import dynamics as dyn
from exo_pin.errors import ExoPinError

robot = exo_pin.load_urdf(sys.argv[1], geometry=False)
model, q = robot.model, robot.neutral()
same_sizes = pin.Model()  # the leg's sizes (7 joints, 7 dof), other joint types: a prismatic first
parent = 0
for i in range(1, model.njoints):
    joint = pin.JointModelPX() if i == 1 else pin.JointModelRY()
    parent = same_sizes.addJoint(parent, joint, pin.SE3.Identity(), f"j{i}")
    same_sizes.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
calls = {
    "mass_matrix": lambda d: dyn.mass_matrix(model, d, q),
    "nonlinear_effects": lambda d: dyn.nonlinear_effects(model, d, q, q),
    "coriolis_centrifugal": lambda d: dyn.coriolis_centrifugal(model, d, q, q),
    "gravity": lambda d: dyn.gravity(model, d, q),
    "inverse_dynamics": lambda d: dyn.inverse_dynamics(model, d, q, q, q),
    "forward_dynamics": lambda d: dyn.forward_dynamics(model, d, q, q, q),
    "kinetic_energy": lambda d: dyn.kinetic_energy(model, d, q, q),
    "potential_energy": lambda d: dyn.potential_energy(model, d, q),
    "min_mass_eigenvalue": lambda d: dyn.min_mass_eigenvalue(model, d, q),
}
assert set(calls) == set(dyn.__all__), sorted(set(dyn.__all__) ^ set(calls))
for name, call in calls.items():
    for foreign in (pin.Data(pin.Model()), pin.buildSampleModelManipulator().createData(), same_sizes.createData(),
                    None, "data"):
        for _ in range(20):  # the crash came a few calls after the first bad_get
            try:
                call(foreign)
            except ExoPinError as exc:
                assert exc.option == "data" and "data:" in str(exc), (name, str(exc))
            else:
                raise AssertionError(f"{name} took a foreign pin.Data")
    call(model.createData())  # its own is taken
print("refused", len(calls))
'''


def test_a_foreign_pin_data_is_refused_not_a_crash(tmp_path):
    """dyn.mass_matrix(model, pin.Data(pin.Model()), q) raised boost::bad_get and a few calls later the
    interpreter died (exit 139): in a subprocess, every public wrapper refuses foreign workspaces and it exits 0."""
    import subprocess
    import sys

    from exo_pin import render_urdf

    urdf = tmp_path / "leg.urdf"
    urdf.write_text(render_urdf())
    res = subprocess.run([sys.executable, "-c", _FOREIGN_DATA, str(urdf)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, (res.returncode, res.stderr[-2000:])
    assert res.stdout.strip() == "refused 9"


def test_the_data_check_runs_once_per_pair(robot):
    """The full check (model.check and every joint's type, ~11 us) runs on the first call; then the data
    remembers its model and a call costs one attribute read (measured 0.1 us against 2 us for
    nonlinear_effects, 10 us for mass_matrix)."""
    data = robot.model.createData()
    q = robot.neutral()
    dyn.gravity(robot.model, data, q)
    assert data._exo_pin_model is robot.model
    other = exo_pin.load_subject(geometry=False).model  # the same leg, another model object: checked again
    assert other is not robot.model
    dyn.gravity(other, data, q)
    assert data._exo_pin_model is other


def test_none_is_said_to_be_none(robot):
    from exo_pin.errors import ExoPinError

    with pytest.raises(ExoPinError, match=r"q: expected an array of shape \(7,\), got None"):
        dyn.mass_matrix(robot.model, robot.create_data(), None)
    with pytest.raises(ExoPinError, match="model: expected a pin.Model, got NoneType"):
        dyn.gravity(None, robot.create_data(), robot.neutral())
