"""HybridTick, what every network's kernel hands the hybrid controller (TickKernel.bind): the rows it
fills are the model's torque, the PD's and their sum, a bound tick keeps the gains and subject it was
given, and a tick of one binding does not touch another's rows."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from exo_pin.networks.lagrangian import LagrangianNet
from exo_pin.networks.mlp import InverseDynamicsNet
from exo_pin.networks.tick import HybridTick


@pytest.mark.parametrize("cls", [InverseDynamicsNet, LagrangianNet])
def test_a_bound_tick_fills_feedforward_feedback_and_their_sum(cls):
    torch.manual_seed(3)
    net = cls.create(7, (8,)).double()
    kernel = net.fused()
    rng = np.random.default_rng(4)
    kp, kv = rng.uniform(100, 3000, 7), rng.uniform(10, 250, 7)
    bound = kernel.bind(np.array([1.7, 80.0]), kp, kv)
    assert isinstance(bound, HybridTick)
    tick, out = bound
    assert out.shape == (3, 7)
    other_tick, other_out = kernel.bind(np.array([1.5, 55.0]), kp, kv)
    for _ in range(3):
        q_d, qd_d, qdd_d = rng.normal(size=(3, 7))
        q, v = q_d + rng.normal(0, 0.01, 7), qd_d + rng.normal(0, 0.1, 7)
        before = other_out.copy()
        assert tick(q_d, qd_d, qdd_d, q, v) is True
        np.testing.assert_array_equal(other_out, before)
        x = np.concatenate([q_d, qd_d, qdd_d, [1.7, 80.0]])
        np.testing.assert_allclose(out[0], net.predict(x), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(out[1], kp * (q_d - q) + kv * (qd_d - v), rtol=1e-14, atol=1e-12)
        np.testing.assert_array_equal(out[2], out[0] + out[1])
        assert other_tick(q_d, qd_d, qdd_d, q, v) is True
        assert not np.allclose(other_out[0], out[0])  # its own subject
