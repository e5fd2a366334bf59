"""The paper's MLP (exo_pin.networks.mlp): architecture, scalers, and every inference path (FastMLP,
TorchScript, ONNX, CUDA) giving the same numbers without allocating per call."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
import torch

from exo_pin.networks.checkpoint import export_onnx, export_torchscript
from exo_pin.networks.mlp import FastMLP, InverseDynamicsNet


def test_architecture_is_the_papers():
    n = InverseDynamicsNet()
    assert [(l.in_features, l.out_features) for l in n.layers] == [(23, 21), (21, 14), (14, 7), (7, 7)]
    assert n.n_parameters() == 973  # 504 + 308 + 105 + 56 (the paper's "224" is a typo)
    x = torch.zeros(3, 23, dtype=torch.float64)
    h = n.normalize_inputs(x)
    for layer in n.layers[:-1]:
        h = torch.tanh(layer(h))
        assert h.abs().max() <= 1  # tanh hidden layers
    assert n(x).shape == (3, 7)


def test_scalers_map_ranges_to_minus_one_one_and_back(net):
    lo, hi = -np.arange(1, 8).astype(float), np.arange(1, 8) * 2.0
    yn = net.normalize_outputs(torch.as_tensor(np.vstack([lo, hi])))
    np.testing.assert_allclose(yn.numpy(), [[-1.0] * 7, [1.0] * 7], atol=1e-6)
    y = np.random.default_rng(2).uniform(lo, hi, size=(50, 7))
    back = net.denormalize_outputs(net.normalize_outputs(torch.as_tensor(y)).double())
    np.testing.assert_allclose(back.numpy(), y, rtol=1e-6, atol=1e-6)
    const = InverseDynamicsNet()
    const.set_scalers(np.zeros(23), np.r_[np.ones(22), 0.0], np.zeros(7), np.ones(7))
    assert float(const.normalize_inputs(torch.zeros(1, 23, dtype=torch.float64))[0, 22]) == 0.0  # constant column


def test_every_inference_path_gives_the_same_numbers(net, tmp_path):
    import onnxruntime

    x = np.random.default_rng(6).normal(size=(64, 23)) * np.linspace(0.1, 50, 23)
    ref = net.predict(x)
    scale = np.abs(ref).max()
    for backend in ("numba", "numpy"):
        fast = FastMLP(net, backend=backend)
        np.testing.assert_allclose(np.array([fast(xi).copy() for xi in x]), ref, rtol=1e-6, atol=1e-6 * scale)
    ts = torch.jit.load(str(export_torchscript(net, tmp_path / "m.pt")))
    np.testing.assert_allclose(ts(torch.as_tensor(x)).detach().numpy(), ref, rtol=1e-6, atol=1e-6 * scale)
    sess = onnxruntime.InferenceSession(str(export_onnx(net, tmp_path / "m.onnx")))
    np.testing.assert_allclose(sess.run(None, {"inputs": x})[0], ref, rtol=1e-6, atol=1e-6 * scale)
    np.testing.assert_allclose(net.predict(x[0]), ref[0], rtol=1e-6)  # one sample through the batched path


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_fast_path_does_not_allocate(net, backend):
    fast = FastMLP(net, backend=backend)
    x = np.ones(23)
    out = np.empty(7)
    fast(x, out)
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for _ in range(2000):
        fast(x, out)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, "filename") if s.size_diff > 0)
    assert grown < 4096  # nothing per call (2000 calls of even one small array would be ~200 kB)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device; CPU parity is tested above")
def test_cuda_batched_inference_matches_cpu(net):
    x = np.random.default_rng(9).normal(size=(4096, 23))
    np.testing.assert_allclose(net.predict(x, device="cuda"), net.predict(x, device="cpu"), rtol=1e-5, atol=1e-5)
