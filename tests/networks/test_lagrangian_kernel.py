"""The Lagrangian model's compiled single-sample kernel (exo_pin.networks.lagrangian_kernel): the same
numbers as the torch module and as the kernel before it took one derivative along qd and one reverse
pass (tests/networks/lagrangian_kernel_reference.py), and the hybrid's tick fused to it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from exo_pin.features import LEG
from exo_pin.networks.lagrangian import LagrangianNet
from exo_pin.networks.lagrangian_kernel import FusedLagrangian

from .lagrangian_kernel_reference import FusedLagrangian as ReferenceKernel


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
    assert fused(np.zeros(23)) is fused.out  # the internal buffer


def _rows(rng, count, n=7):
    """Random input rows over and beyond the envelope: q, qd, qdd, then (height, mass)."""
    return np.column_stack([rng.uniform(-3, 3, (count, n)), rng.normal(0, 3, (count, n)), rng.normal(0, 30, (count, n)),
                            rng.uniform(1.5, 2.0, count), rng.uniform(45, 120, count)])


@pytest.fixture(scope="module")
def shipped():
    from exo_pin.networks.checkpoint import resolve

    return resolve("lagrangian", copy=True).double().eval()


def _assert_kernels_agree(net, X):
    fused, reference = FusedLagrangian(net), ReferenceKernel(net)
    got = np.array([fused(x).copy() for x in X])
    np.testing.assert_allclose(got, net.predict(X), rtol=0, atol=1e-9)
    np.testing.assert_allclose(got, np.array([reference(x).copy() for x in X]), rtol=0, atol=1e-9)


def test_the_kernel_matches_torch_and_the_full_jacobian_kernel_on_random_rows(net, shipped, rng):
    for model in (net, shipped):
        _assert_kernels_agree(model, _rows(rng, 300))


def test_the_shipped_model_s_kernel_matches_along_real_motions(shipped, robot):
    from exo_pin.motion.spec import reference_from_spec

    subject = [robot.subject.height_m, robot.subject.mass_kg]
    for spec in ("walking:fast", "paper:simultaneous:100", "normative:1:2"):
        tr = reference_from_spec(spec, 1000.0, subject=robot.subject)
        X = np.column_stack([tr.q, tr.qd, tr.qdd, np.tile(subject, (len(tr.q), 1))])[::7]
        _assert_kernels_agree(shipped, X)


@pytest.mark.parametrize("n, hidden", [(2, (5,)), (3, (9, 4, 12))])
def test_the_kernel_takes_any_joints_and_layers(n, hidden, rng):
    """Other sizes: widths below and above the heads' count (n + n(n-1)/2 + 1), one to three layers."""
    torch.manual_seed(n)
    m = LagrangianNet(n=n, hidden=hidden, armature=0.02).double()
    with torch.no_grad():
        m.head_v.weight.mul_(20.0)
        m.head_low.weight.mul_(10.0)
    _assert_kernels_agree(m.eval(), _rows(rng, 50, n))


def test_the_fused_hybrid_tick_is_the_kernel_plus_pd(net, rng):
    fused = FusedLagrangian(net)
    assert fused.n_inputs == LEG.n_inputs and list(fused.offsets) == [0, 7, 14, 21]
    q_d, qd_d, qdd_d = rng.uniform(-1, 1, 7), rng.normal(0, 2, 7), rng.normal(0, 20, 7)
    subject = np.array([1.7, 90.0])
    q, v = q_d + rng.normal(0, 0.01, 7), qd_d + rng.normal(0, 0.1, 7)
    kp, kv = np.full(7, 3000.0), np.linspace(50.0, 250.0, 7)
    tick, (ff, fb, tau) = fused.bind(subject, kp, kv)
    assert tick(q_d, qd_d, qdd_d, q, v) is True
    x = np.concatenate([q_d, qd_d, qdd_d, subject])
    np.testing.assert_allclose(ff, net.predict(x), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(ff, fused(x))
    np.testing.assert_allclose(fb, kp * (q_d - q) + kv * (qd_d - v), rtol=1e-15)
    np.testing.assert_array_equal(tau, ff + fb)
    # vectors it does not read as they are: nothing computed, False (the controller converts them)
    before = tau.copy()
    strided = np.stack([q, q], axis=1)[:, 0]
    assert tick(q_d, qd_d, qdd_d, strided, v) is False
    assert tick(q_d, qd_d, qdd_d, q, v[:6]) is False
    with pytest.raises(TypeError):
        tick(q_d.astype(np.float32), qd_d, qdd_d, q, v)
    np.testing.assert_array_equal(tau, before)
    # the kernel holds a copy of the weights: changing the module afterwards does not reach it
    before = fused(x).copy()
    with torch.no_grad():
        changed = LagrangianNet(hidden=(24, 24), armature=0.01).double()
        changed.load_state_dict(net.state_dict())
        fused_changed = FusedLagrangian(changed)
        changed.head_v.weight.mul_(2.0)
    np.testing.assert_array_equal(fused_changed(x), before)


def test_the_hybrid_controller_converts_the_vectors_the_kernel_refuses(net, robot, rng):
    from exo_pin.controllers import Hybrid, Reference

    h = Hybrid(robot, net=net)
    ref = Reference(rng.uniform(-1, 1, 7), rng.normal(0, 2, 7), rng.normal(0, 20, 7))
    q, v = ref.q + 0.01, ref.qd - 0.02
    want = h.compute(0.0, q, v, ref)
    subject = [robot.subject.height_m, robot.subject.mass_kg]
    np.testing.assert_allclose(h.last_split[0], net.predict(np.concatenate([*ref, subject])), rtol=0, atol=1e-9)
    strided = np.stack([q, q], axis=1)[:, 0]
    got = h.compute(0.0, strided, list(v), Reference(list(ref.q), ref.qd, ref.qdd))
    np.testing.assert_array_equal(got, want)
