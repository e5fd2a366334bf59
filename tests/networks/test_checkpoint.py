"""Checkpoints (exo_pin.networks.checkpoint): safe round trips of both kinds, refusal of tampered,
mismatched or non-finite files, and resolve()."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from exo_pin.errors import CheckpointError
from exo_pin.networks.checkpoint import DEFAULT_NETWORK, load, resolve, save
from exo_pin.networks.lagrangian import LagrangianNet


@pytest.fixture(scope="module")
def lagrangian_net():
    torch.manual_seed(3)
    m = LagrangianNet(hidden=(24, 24), armature=0.01).double()
    with torch.no_grad():  # a non-trivial potential, coupling and friction
        m.head_v.weight.mul_(20.0)
        m.head_low.weight.mul_(10.0)
        for p in (m.fr_coulomb, m.fr_stribeck, m.fr_viscous):
            p.add_(torch.randn(7))
    return m.eval()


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


def test_lagrangian_checkpoint_round_trip_and_refusal_of_a_tampered_file(lagrangian_net, tmp_path):
    net = lagrangian_net
    save(net, tmp_path / "m", {"note": "test"})
    back, meta = load(tmp_path / "m")
    assert meta["architecture"]["kind"] == "lagrangian" and meta["note"] == "test"
    x = np.concatenate([np.linspace(-1, 1, 21), [1.8, 70.0]])
    np.testing.assert_allclose(back.predict(x), net.float().predict(x), atol=1e-5)
    net.double()
    w = tmp_path / "m" / "model.safetensors"
    raw = bytearray(w.read_bytes())
    raw[-3] ^= 0xFF
    w.write_bytes(bytes(raw))
    with pytest.raises(CheckpointError, match="does not match the hash"):
        load(tmp_path / "m")


def test_resolve_returns_a_model_as_given_and_loads_names_and_folders_once(net, tmp_path):
    assert resolve(net) is net  # a model object: as it is, not copied
    default = resolve()
    assert DEFAULT_NETWORK == "lagrangian" and isinstance(default, LagrangianNet) and not default.training
    assert resolve("lagrangian") is default  # a shipped network: loaded once per process
    folder = save(net, tmp_path / "m")
    a, b = resolve(folder), resolve(str(folder))
    assert a is not b and a is not net  # a folder: loaded each time
    x = np.random.default_rng(0).normal(size=(3, 23))
    np.testing.assert_array_equal(a.predict(x), net.predict(x))
    with pytest.raises(CheckpointError, match="neither a shipped network .* nor a folder"):
        resolve("nonesuch")
    with pytest.raises(CheckpointError, match="needs model.json and model.safetensors"):
        resolve(tmp_path)  # a folder without a checkpoint
