"""The Lagrangian model's compiled single-sample kernel (exo_pin.networks.lagrangian_kernel): the same
numbers as the torch module, and the hybrid's tick fused to it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from exo_pin.features import LEG
from exo_pin.networks.lagrangian import LagrangianNet
from exo_pin.networks.lagrangian_kernel import FusedLagrangian


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(3)
    m = LagrangianNet(hidden=(24, 24), armature=0.01).double()
    with torch.no_grad():  # a non-trivial potential, coupling and friction
        m.head_v.weight.mul_(20.0)
        m.head_low.weight.mul_(10.0)
        for p in (m.fr_coulomb, m.fr_stribeck, m.fr_viscous):
            p.add_(torch.randn(7))
    return m.eval()


def test_the_compiled_single_sample_path_matches_torch(net, rng):
    fused = FusedLagrangian(net)
    for _ in range(5):
        x = np.concatenate([rng.uniform(-2, 2, 7), rng.normal(0, 2, 7), rng.normal(0, 20, 7), [1.7, 90.0]])
        np.testing.assert_allclose(fused(x), net.predict(x), rtol=0, atol=1e-9)
    out = np.empty(7)
    assert fused(x, out) is out


def test_the_fused_hybrid_tick_is_the_kernel_plus_pd(net, rng):
    fused = FusedLagrangian(net)
    assert fused.n_inputs == LEG.n_inputs and list(fused.offsets) == [0, 7, 14, 21]
    q_d, qd_d, qdd_d = rng.uniform(-1, 1, 7), rng.normal(0, 2, 7), rng.normal(0, 20, 7)
    subject = np.array([1.7, 90.0])
    q, v = q_d + rng.normal(0, 0.01, 7), qd_d + rng.normal(0, 0.1, 7)
    kp, kv = np.full(7, 3000.0), np.linspace(50.0, 250.0, 7)
    x, ff, fb, tau = np.empty(23), np.empty(7), np.empty(7), np.empty(7)
    fused.hybrid(q_d, qd_d, qdd_d, subject, q, v, kp, kv, x, ff, fb, tau)
    np.testing.assert_array_equal(x, np.concatenate([q_d, qd_d, qdd_d, subject]))
    np.testing.assert_allclose(ff, net.predict(x), rtol=0, atol=1e-9)
    np.testing.assert_allclose(fb, kp * (q_d - q) + kv * (qd_d - v), rtol=1e-15)
    np.testing.assert_array_equal(tau, ff + fb)
    # the kernel holds a copy of the weights: changing the module afterwards does not reach it
    before = fused(x).copy()
    with torch.no_grad():
        changed = LagrangianNet(hidden=(24, 24), armature=0.01).double()
        changed.load_state_dict(net.state_dict())
        fused_changed = FusedLagrangian(changed)
        changed.head_v.weight.mul_(2.0)
    np.testing.assert_array_equal(fused_changed(x), before)
