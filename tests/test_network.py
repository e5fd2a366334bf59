"""The network: architecture, scalers, LM, checkpoints (safe, refused when tampered), parity."""

from __future__ import annotations

import json
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import torch

from exo_pin.dataset import split_of
from exo_pin.errors import CheckpointError
from exo_pin.networks.checkpoint import export_onnx, export_torchscript, load, save
from exo_pin.networks.mlp import FastMLP, InverseDynamicsNet
from exo_pin.training.optimizers import History, evaluate, plot_curves, train_lm


@pytest.fixture()
def net():
    torch.manual_seed(0)
    n = InverseDynamicsNet()
    rng = np.random.default_rng(1)
    x = rng.normal(size=(100, 23)) * np.linspace(0.1, 50, 23)
    n.set_scalers(x.min(0), x.max(0), -np.arange(1, 8), np.arange(1, 8) * 2.0)
    return n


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


def test_levenberg_marquardt_fits_a_realizable_target():
    """A small network learns a teacher of its own architecture: MSE (scaled) below 1e-5."""
    torch.manual_seed(3)
    teacher, student = InverseDynamicsNet((5, 4)), InverseDynamicsNet((5, 4))
    rng = np.random.default_rng(4)
    x = rng.uniform(-1, 1, size=(1500, 23))
    with torch.no_grad():
        y = teacher(torch.as_tensor(x)).numpy()
    student.set_scalers(x.min(0), x.max(0), y.min(0), y.max(0))
    s = split_of(np.arange(1500), seed=0)
    tr, va, te = ((x[s == k], y[s == k]) for k in (0, 1, 2))
    hist = train_lm(student, tr, va, te, epochs=200, progress=False)
    assert hist.train[0] > 1e-2
    assert min(hist.val) < 1e-5, (hist.stop_reason, hist.val[-3:])
    assert all(b <= a * (1 + 1e-12) for a, b in zip(hist.train, hist.train[1:]))  # LM never accepts a worse step


def test_split_is_seventy_fifteen_fifteen_and_reproducible():
    s = split_of(np.arange(200_000), seed=7)
    frac = np.bincount(s) / s.size
    np.testing.assert_allclose(frac, [0.70, 0.15, 0.15], atol=0.005)
    np.testing.assert_array_equal(s, split_of(np.arange(200_000), seed=7))
    assert not np.array_equal(s, split_of(np.arange(200_000), seed=8))


def test_checkpoint_round_trip(net, tmp_path):
    save(net, tmp_path / "m", {"metrics": {"x": 1}})
    back, meta = load(tmp_path / "m")
    x = np.random.default_rng(5).normal(size=(10, 23))
    np.testing.assert_array_equal(back.predict(x), net.predict(x))
    assert meta["architecture"]["n_parameters"] == 973 and meta["metrics"] == {"x": 1}
    assert (tmp_path / "m" / "model.safetensors").read_bytes()[:8] != b"\x80\x02\x80\x03"  # not a pickle


def test_tampered_or_mismatched_checkpoints_are_refused(net, tmp_path):
    d = save(net, tmp_path / "m")
    weights = d / "model.safetensors"
    blob = bytearray(weights.read_bytes())
    blob[-3] ^= 0xFF
    weights.write_bytes(bytes(blob))
    with pytest.raises(CheckpointError, match="does not match the hash"):
        load(d)
    d = save(net, tmp_path / "m2")
    meta = json.loads((d / "model.json").read_text())
    meta["architecture"]["hidden"] = [20, 14, 7]
    (d / "model.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="does not match its declared architecture"):
        load(d)
    (d / "model.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load(d)
    with pytest.raises(CheckpointError, match="needs model.json and model.safetensors"):
        load(tmp_path / "nowhere")
    meta["architecture"]["hidden"] = [21, 14, 7]
    meta["format"] = "something else"
    (d / "model.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="not an exo_pin network checkpoint"):
        load(d)


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_a_checkpoint_with_non_finite_weights_is_refused(net, tmp_path, bad):
    """The hash matches (the file is what training wrote), but a NaN network is no network."""
    with torch.no_grad():
        net.layers[1].weight[0, 0] = bad
    d = save(net, tmp_path / "m")
    with pytest.raises(CheckpointError, match=r"non-finite values \(NaN or inf\) in layers.1.weight"):
        load(d)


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


def test_evaluate_and_curves(net, tmp_path):
    x = np.random.default_rng(8).normal(size=(200, 23))
    y = net.predict(x) + 0.01
    m = evaluate(net, x, y)
    assert m["n"] == 200 and all(abs(v - 0.01) < 1e-6 for v in m["rmse_nm"].values())
    plot_curves(History(train=[1.0, 0.1, 0.01], val=[1.0, 0.2, 0.03], test=[1.0, 0.2, 0.03]), tmp_path / "c.png")
    assert (tmp_path / "c.png").stat().st_size > 10_000


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device; CPU parity is tested above")
def test_cuda_batched_inference_matches_cpu(net):
    x = np.random.default_rng(9).normal(size=(4096, 23))
    np.testing.assert_allclose(net.predict(x, device="cuda"), net.predict(x, device="cpu"), rtol=1e-5, atol=1e-5)


def test_lm_scores_every_row_once_on_large_sets():
    """The recorded losses are plain MSEs even past two 65,536-row evaluation chunks."""
    torch.manual_seed(5)
    net = InverseDynamicsNet((5, 4))
    rng = np.random.default_rng(6)
    x_big, y_big = rng.uniform(-1, 1, size=(140_000, 23)), rng.uniform(-1, 1, size=(140_000, 7))
    net.set_scalers(x_big.min(0), x_big.max(0), y_big.min(0), y_big.max(0))
    with torch.no_grad():
        pred = net.forward_normalized(net.normalize_inputs(torch.as_tensor(x_big)).double().float()).double()
        expected = float(((pred - net.normalize_outputs(torch.as_tensor(y_big)).double()) ** 2).mean())
    hist = train_lm(net, (x_big[:200], y_big[:200]), (x_big, y_big), epochs=1, progress=False)
    assert hist.val[0] == pytest.approx(expected, rel=1e-5)


def test_numba_caches_outside_the_package(tmp_path):
    """The compiled kernels are cached in the user's cache, never beside the installed package
    (leftover files there once shadowed a later editable install of the same environment)."""
    import os
    import subprocess
    import sys

    import exo_pin.networks.mlp_kernel

    package = Path(exo_pin.networks.mlp_kernel.__file__).parent
    before = set(package.rglob("*.nb[ic]"))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"} | {"XDG_CACHE_HOME": str(tmp_path)}
    code = ("import numpy as np; from exo_pin.networks.mlp_kernel import FusedMLP; "
            "f = FusedMLP([np.ones((3, 2)), np.ones((1, 3))], [np.zeros(3), np.zeros(1)]); print(f(np.ones(2))[0])")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert float(out.stdout) == pytest.approx(3 * np.tanh(2.0))
    assert list((tmp_path / "exo_pin" / "numba").rglob("*.nbi")), "no numba cache in the user's cache directory"
    assert set(package.rglob("*.nb[ic]")) == before


def test_the_shipped_model_says_what_it_was_trained_from():
    """Reproducible provenance: the data set's configuration hash, the parent's hash (the paper-grid network's
    lineage; the shipped paper and wide networks: tests/test_recipes.py)."""
    from exo_pin.dataset import GenerationConfig
    from exo_pin.networks.checkpoint import PRETRAINED_DIR, load

    _, meta = load(PRETRAINED_DIR / "paper-grid")
    assert meta["trained_on"]["config_sha256"] == GenerationConfig.paper().hash()
    assert "/tmp" not in json.dumps(meta["trained_on"])
    assert len(meta["parent"]["sha256"]) == 64 and meta["parent"]["lineage"][-1]["sha256"] == meta["sha256"]


def test_a_trained_model_records_its_data_parent_and_package(tmp_path):
    from exo_pin.dataset import GenerationConfig, generate, open_dataset
    from exo_pin.training.run import TrainOptions, run_training

    cfg = GenerationConfig(modes=(), gait_motions=1, gait_duration_s=0.5, heights_in=(70.0,), weights_lb=(170.0,),
                           labels="ideal")
    generate(cfg, tmp_path / "d.zarr", workers=1, progress=False)
    first = run_training(tmp_path / "d.zarr", tmp_path / "a", TrainOptions(optimizer="adam", epochs=1, progress=False))
    assert first["trained_on"]["config_sha256"] == cfg.hash() == open_dataset(tmp_path / "d.zarr").config_sha256
    assert first["parent"] is None and first["package"]["version"]
    second = run_training(tmp_path / "d.zarr", tmp_path / "b",
                          TrainOptions(optimizer="lm", epochs=1, lm_samples=200, init=str(tmp_path / "a"), progress=False))
    parent = json.loads((tmp_path / "a" / "model.json").read_text())
    assert second["parent"]["sha256"] == parent["sha256"]
