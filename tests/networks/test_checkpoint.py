"""Checkpoints (exo_pin.networks.checkpoint): safe round trips of both kinds, refusal of tampered,
mismatched or non-finite files, and resolve(), the one loader."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import torch

from exo_pin.errors import CheckpointError
from exo_pin.networks.checkpoint import DEFAULT_NETWORK, PRETRAINED_DIR, resolve, save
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


def loaded(d):
    """The network :func:`resolve` reads from the folder ``d``, and the sidecar it carries."""
    net = resolve(d)
    return net, net.metadata


def test_checkpoint_round_trip(net, tmp_path):
    save(net, tmp_path / "m", {"metrics": {"x": 1}})
    back, meta = loaded(tmp_path / "m")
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
        loaded(d)
    d = save(net, tmp_path / "m2")
    meta = json.loads((d / "model.json").read_text())
    meta["architecture"]["hidden"] = [20, 14, 7]
    (d / "model.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="does not match its declared architecture"):
        loaded(d)
    (d / "model.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="not JSON"):
        loaded(d)
    with pytest.raises(CheckpointError, match="neither a shipped network .* nor a folder"):
        loaded(tmp_path / "nowhere")
    meta["architecture"]["hidden"] = [21, 14, 7]
    meta["format"] = "something else"
    (d / "model.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="not an exo_pin network checkpoint"):
        loaded(d)


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_a_checkpoint_with_non_finite_weights_is_refused(net, tmp_path, bad):
    """The hash matches (the file is what training wrote), but a NaN network is no network."""
    with torch.no_grad():
        net.layers[1].weight[0, 0] = bad
    d = save(net, tmp_path / "m")
    with pytest.raises(CheckpointError, match=r"non-finite values \(NaN or inf\) in layers.1.weight"):
        loaded(d)


def test_lagrangian_checkpoint_round_trip_and_refusal_of_a_tampered_file(lagrangian_net, tmp_path):
    net = lagrangian_net
    save(net, tmp_path / "m", {"note": "test"})
    back, meta = loaded(tmp_path / "m")
    assert meta["architecture"]["kind"] == "lagrangian" and meta["note"] == "test"
    x = np.concatenate([np.linspace(-1, 1, 21), [1.8, 70.0]])
    np.testing.assert_allclose(back.predict(x), net.float().predict(x), atol=1e-5)
    net.double()
    w = tmp_path / "m" / "model.safetensors"
    raw = bytearray(w.read_bytes())
    raw[-3] ^= 0xFF
    w.write_bytes(bytes(raw))
    with pytest.raises(CheckpointError, match="does not match the hash"):
        loaded(tmp_path / "m")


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


def test_a_resolved_network_knows_its_name_and_its_sidecar(net, tmp_path):
    assert (net.network_name, net.metadata) == (None, None)  # built in code
    assert (resolve(net).network_name, resolve(net).metadata) == (None, None)
    for name in ("paper", "wide", "lagrangian"):
        shipped = resolve(name)
        assert shipped.network_name == name and shipped.metadata["architecture"]["hidden"] == list(shipped.hidden)
        assert shipped.metadata["sha256"] == json.loads((PRETRAINED_DIR / name / "model.json").read_text())["sha256"]
    assert resolve().network_name == DEFAULT_NETWORK
    folder = save(net, tmp_path / "m", {"note": "given"})
    assert resolve(folder).network_name == str(folder) and resolve(folder).metadata["note"] == "given"
    assert resolve(str(folder)).network_name == str(folder)  # the folder as the caller gave it, a str


def test_a_copy_is_the_callers_own_and_the_shared_network_stays_as_loaded():
    shared = resolve("paper")
    before = {k: v.clone() for k, v in shared.state_dict().items()}
    mine = resolve("paper", copy=True)
    assert mine is not shared and mine.network_name == "paper" and mine.metadata == shared.metadata
    assert mine.metadata is not shared.metadata
    with torch.no_grad():
        mine.layers[0].weight.add_(1.0)
    mine.double().train()
    mine.metadata["note"] = "mine"
    assert resolve("paper") is shared and not shared.training and shared.weights_dtype == torch.float32
    assert all(torch.equal(v, before[k]) for k, v in shared.state_dict().items()) and "note" not in shared.metadata
    own = resolve(mine, copy=True)
    assert own is not mine and torch.equal(own.layers[0].weight, mine.layers[0].weight)


def test_the_old_loaders_are_gone():
    import exo_pin.networks as networks
    from exo_pin.networks import checkpoint

    for name in ("load", "load_network", "load_pretrained"):
        assert name not in networks.__all__ and name not in checkpoint.__all__ and not hasattr(checkpoint, name), name


# ---------------------------------------------------------------- issue 33: hostile checkpoints, refused at load
def rewrite(d, meta=None, tensors=None):
    """Rewrite checkpoint ``d``: ``meta(sidecar)`` and ``tensors(state)`` edit it in place (or return a
    replacement); the sidecar's hash is made to match, so only the check under test can refuse it."""
    import hashlib

    from safetensors.torch import load as deserialise
    from safetensors.torch import save as serialise

    sidecar = json.loads((d / "model.json").read_text())
    if tensors is not None:
        state = deserialise((d / "model.safetensors").read_bytes())
        replaced = tensors(state)
        state = replaced if isinstance(replaced, dict) else state
        blob = serialise(state)
        (d / "model.safetensors").write_bytes(blob)
        sidecar["sha256"] = hashlib.sha256(blob).hexdigest()
    if meta is not None:
        replaced = meta(sidecar)
        sidecar = sidecar if replaced is None else replaced
    (d / "model.json").write_text(sidecar if isinstance(sidecar, str) else json.dumps(sidecar))
    return d


def _set(path, value):
    def edit(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return edit


HOSTILE_SIDECARS = {
    "a JSON list": (lambda m: json.dumps([m]), "expected an object at the top level of the JSON, got a list"),
    "nested 100,000 deep": (lambda m: "[" * 100_000 + "]" * 100_000, "JSON nested"),
    "architecture a list": (_set(["architecture"], [1, 2]), "architecture: expected an object"),
    "activation relu": (_set(["architecture", "activation"], "relu"),
                        "architecture.activation is 'relu'; a mlp network has 'tanh'"),
    "output tanh": (_set(["architecture", "output"], "tanh"), "architecture.output is 'tanh'; a mlp network has 'linear'"),
    "hidden a string": (_set(["architecture", "hidden"], "21,14,7"), "architecture.hidden: expected a list"),
    "hidden 0": (_set(["architecture", "hidden"], [21, 0, 7]), "architecture.hidden: expected a whole number from 1"),
    "60000-wide layers over 21-wide tensors": (_set(["architecture", "hidden"], [60000, 60000]),
                                               "layers.0.bias is [21] in model.safetensors, [60000] by model.json"),
    "a million joints": (_set(["architecture", "n_outputs"], 10**6), "architecture.n_outputs: expected a whole number"),
}


@pytest.mark.parametrize("case", list(HOSTILE_SIDECARS))
def test_a_hostile_model_json_is_refused_naming_the_field_before_any_tensor_is_built(net, tmp_path, case):
    edit, needle = HOSTILE_SIDECARS[case]
    d = rewrite(save(net, tmp_path / "m"), meta=edit)
    with pytest.raises(CheckpointError, match=re.escape(needle)) as info:
        loaded(d)
    assert info.value.file == str(d) and "\n" not in str(info.value) and len(str(info.value)) < 300


@pytest.mark.parametrize(("name", "value", "needle"), [
    ("y_scale", 0.0, "y_scale[2] is 0; a mlp network's y_scale must be above 0"),
    ("x_scale", -1.0, "x_scale[2] is -1; a mlp network's x_scale must be above 0"),
    ("x_scale", float("inf"), "non-finite values (NaN or inf) in x_scale"),
])
def test_a_scaler_with_a_zero_negative_or_non_finite_scale_is_refused(net, tmp_path, name, value, needle):
    with torch.no_grad():
        getattr(net, name)[2] = value
    d = save(net, tmp_path / "m")  # saved faithfully: the hash matches, the values are what is wrong
    with pytest.raises(CheckpointError, match=re.escape(needle)):
        loaded(d)


def test_integer_weights_are_refused_naming_the_tensor(net, tmp_path):
    d = rewrite(save(net, tmp_path / "m"),
                tensors=lambda s: s.update({"layers.1.weight": s["layers.1.weight"].round().to(torch.int32)}))
    with pytest.raises(CheckpointError, match=re.escape("layers.1.weight holds 'I32' values; a mlp network's "
                                                        "layers.1.weight is floating point")):
        loaded(d)


def test_a_header_whose_shapes_the_data_cannot_hold_is_refused_before_allocating(net, tmp_path):
    d = save(net, tmp_path / "m")
    blob = bytearray((d / "model.safetensors").read_bytes())
    n = int.from_bytes(blob[:8], "little")
    header = json.loads(blob[8:8 + n])
    header["layers.1.weight"]["shape"] = [60000, 60000]
    text = json.dumps(header).encode()
    rewritten = len(text).to_bytes(8, "little") + text + bytes(blob[8 + n:])
    (d / "model.safetensors").write_bytes(rewritten)
    rewrite(d, meta=_set(["architecture", "hidden"], [21, 60000, 60000]))
    rewrite(d, meta=_set(["sha256"], __import__("hashlib").sha256(rewritten).hexdigest()))
    with pytest.raises(CheckpointError, match="declares .* bytes of tensors in a file of"):
        loaded(d)


def test_a_lagrangian_checkpoint_with_a_zero_sd_another_activation_or_a_tampered_index_table_is_refused(
        lagrangian_net, tmp_path):
    net = LagrangianNet(hidden=(8,), armature=0.01)
    d = save(net, tmp_path / "ok")
    assert type(loaded(d)[0]) is LagrangianNet
    rewrite(save(net, tmp_path / "a"), meta=_set(["architecture", "activation"], "tanh"))
    with pytest.raises(CheckpointError, match=re.escape("architecture.activation is 'tanh'; a lagrangian network has "
                                                        "'softplus'")):
        loaded(tmp_path / "a")
    rewrite(save(net, tmp_path / "b"), tensors=lambda s: s["subject_sd"].zero_())
    with pytest.raises(CheckpointError, match=re.escape("subject_sd[0] is 0; a lagrangian network's subject_sd must be "
                                                        "above 0")):
        loaded(tmp_path / "b")
    rewrite(save(net, tmp_path / "c"), tensors=lambda s: s["armature"].fill_(-0.5))
    with pytest.raises(CheckpointError, match="armature must be 0 or more"):
        loaded(tmp_path / "c")
    rewrite(save(net, tmp_path / "e"), tensors=lambda s: s["low_rows"].fill_(10**6))
    with pytest.raises(CheckpointError, match="low_rows is not the lagrangian network's index table"):
        loaded(tmp_path / "e")


def test_every_shipped_network_passes_the_load_checks():
    from exo_pin.networks.checkpoint import SHIPPED

    for name in (*SHIPPED, "paper-grid"):
        net, meta = loaded(PRETRAINED_DIR / name)
        assert meta["architecture"]["activation"] == net.fixed_architecture["activation"]
