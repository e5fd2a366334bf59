"""The PD family (exo_pin.controllers.pd): plain PD, PD plus gravity, and the hybrid whose feedforward is
the network."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.controllers import PD, Hybrid, PDGravity, Reference
from exo_pin.errors import ExoPinError
from exo_pin.networks.mlp import InverseDynamicsNet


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


def test_pd_is_the_gains_times_the_errors(robot, rng):
    c = PD(robot, kp=np.arange(1.0, 8.0), kv=2.0)
    ref = Reference(rng.normal(size=7), rng.normal(size=7), rng.normal(size=7))
    q, v = rng.normal(size=7), rng.normal(size=7)
    tau = c.compute(0.0, q, v, ref)
    np.testing.assert_allclose(tau, np.arange(1.0, 8.0) * (ref.q - q) + 2.0 * (ref.qd - v), rtol=1e-15)
    ff, fb = c.last_split
    np.testing.assert_array_equal(ff, 0.0)
    np.testing.assert_array_equal(fb, tau)
    kq, kv = c.feedback_jacobian(0.0, q, v, ref)
    np.testing.assert_array_equal(kq, -np.diag(np.arange(1.0, 8.0)))
    np.testing.assert_array_equal(kv, -2.0 * np.eye(7))
    np.testing.assert_array_equal(PD(robot).kp, np.full(7, 3000.0))  # the paper's gains by default
    np.testing.assert_array_equal(PD(robot).kv, np.full(7, 250.0))


def test_pd_gravity_adds_the_models_gravity_at_the_measured_posture(robot, rng):
    import pinocchio as pin

    c, plain = PDGravity(robot), PD(robot)
    ref = Reference(np.zeros(7), np.zeros(7), np.zeros(7))
    q, v = rng.uniform(-0.5, 0.5, 7), rng.normal(size=7)
    g = pin.computeGeneralizedGravity(robot.model, robot.create_data(), q)
    np.testing.assert_allclose(c.compute(0.0, q, v, ref) - plain.compute(0.0, q, v, ref), g, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(c.last_split[0], g, rtol=1e-12, atol=1e-12)


def test_bad_gains_are_refused(robot):
    for bad in ({"kp": 0.0}, {"kv": -1.0}, {"kp": np.nan}, {"kv": [1.0] * 6 + [np.inf]}):
        with pytest.raises(ExoPinError, match=f"^{next(iter(bad))}: gains must be positive and finite$"):
            PD(robot, **bad)


def test_the_hybrid_adds_the_drives_known_terms_in_closed_form(net):
    from exo_pin.controllers.base import Reference
    from exo_pin.leg.model import load_subject

    paper, drives = load_subject(geometry=False), load_subject(geometry=False, actuators="default")
    a, b = Hybrid(paper, 100.0, 10.0, net=net), Hybrid(drives, 100.0, 10.0, net=net)
    rng = np.random.default_rng(0)
    for _ in range(5):
        ref = Reference(rng.uniform(-0.5, 0.5, 7), rng.uniform(-2, 2, 7), rng.uniform(-30, 30, 7))
        q, v = ref.q + 0.01, ref.qd - 0.1
        diff = b.compute(0.0, q, v, ref) - a.compute(0.0, q, v, ref)
        assert np.allclose(diff, drives.actuators.known_terms(ref.qd, ref.qdd), rtol=0, atol=1e-9)
        assert np.allclose(b.last_split[0] - a.last_split[0], diff, atol=1e-9)  # in the feedforward
