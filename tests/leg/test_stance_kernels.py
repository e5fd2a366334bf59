"""exo_pin.leg.stance_kernels: the compiled observer update and joint wrench against their numpy forms."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

import exo_pin
from exo_pin.leg import stance_kernels as k


def test_the_observer_step_is_its_numpy_form():
    leg = exo_pin.load_subject(geometry=False)
    fric = leg.friction
    rng = np.random.default_rng(5)
    tau0, rnea, est = rng.normal(0, 20, 7), rng.normal(0, 20, 7), rng.normal(0, 5, 7)
    inertia = np.linspace(0.01, 3.0, 7)
    for v in (np.zeros(7), rng.normal(0, 2, 7)):  # at rest the friction's slope caps the gain
        gain, dt = 1.0 - math.exp(-2.0 * math.pi * 50.0 * 1e-3), 1e-3
        cap = np.minimum(gain, 0.5 * inertia / (np.abs(fric.dtorque_dv(v)) * dt + 1e-300))
        want = est + cap * (tau0 - rnea - fric.torque(v) - est)
        got = est.copy()
        k.observer_step(tau0, rnea, v, fric.packed, inertia, gain, dt, got)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    got = est.copy()
    k.observer_step(tau0, rnea, v, np.zeros((4, 0)), inertia, 0.3, 1e-3, got)  # no friction: the plain low-pass
    np.testing.assert_allclose(got, est + 0.3 * (tau0 - rnea - est), rtol=1e-12)
    out = np.zeros(7)
    k.difference_quotient(np.arange(7.0), np.ones(7), 0.5, out)
    np.testing.assert_array_equal(out, (np.arange(7.0) - 1.0) / 0.5)


def test_the_joint_wrench_is_pinocchios_action():
    rng = np.random.default_rng(6)
    M = pin.SE3(pin.rpy.rpyToMatrix(*rng.normal(size=3)), rng.normal(size=3))
    f, p, m = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    out = np.zeros(6)
    k.joint_wrench(np.ascontiguousarray(M.rotation), np.ascontiguousarray(M.translation), f, p, m, out)
    fj, pj = M.rotation @ f, M.act(p)
    np.testing.assert_allclose(out, np.concatenate([fj, np.cross(pj, fj) + M.rotation @ m]), rtol=1e-12, atol=1e-12)
