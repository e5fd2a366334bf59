"""The model kinds and named architectures (exo_pin.networks.registry): what exists, building by name,
rebuilding from a checkpoint's architecture record, and the errors that name the option."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from exo_pin.errors import CheckpointError, ExoPinError
from exo_pin.networks.lagrangian import LagrangianNet
from exo_pin.networks.mlp import InverseDynamicsNet
from exo_pin.networks.registry import KINDS, MODELS, ModelSpec, build, from_architecture, model_class
from exo_pin.paper import PAPER_HIDDEN


def test_the_kinds_and_the_named_architectures():
    assert KINDS == {"mlp": InverseDynamicsNet, "lagrangian": LagrangianNet}
    assert MODELS == {"paper": ModelSpec("mlp", PAPER_HIDDEN), "wide": ModelSpec("mlp", (128, 128)),
                      "lagrangian": ModelSpec("lagrangian", (64, 64))}
    assert all(spec.kind in KINDS for spec in MODELS.values())
    assert MODELS["paper"].hidden == (21, 14, 7) and MODELS["paper"].kind == "mlp"
    assert [model_class(name) for name in MODELS] == [InverseDynamicsNet, InverseDynamicsNet, LagrangianNet]


def test_build_by_name_with_the_architectures_widths_or_others():
    paper = build("paper", 7)
    assert isinstance(paper, InverseDynamicsNet) and paper.hidden == (21, 14, 7) and paper.n_parameters() == 973
    assert paper.scaler == "standard"  # build's default (the class's own is minmax)
    assert build("paper", 7, scaler="minmax").scaler == "minmax"
    small = build("wide", 2, [8])
    assert small.hidden == (8,) and (small.n_inputs, small.n_outputs) == (8, 2)
    lag = build("lagrangian", 7, (16, 16), armature=0.02)
    assert isinstance(lag, LagrangianNet) and lag.hidden == (16, 16)
    np.testing.assert_allclose(lag.armature.numpy(), 0.02)


def test_from_architecture_rebuilds_the_same_shapes():
    torch.manual_seed(0)
    for net in (build("paper", 7), build("lagrangian", 3, (6, 5), armature=0.01)):
        twin = from_architecture(net.architecture())
        assert type(twin) is type(net) and twin.architecture() == net.architecture()
        assert [p.shape for p in twin.parameters()] == [p.shape for p in net.parameters()]
    old = build("paper", 7).architecture()
    del old["kind"]  # the first checkpoint format had no kind: an MLP
    assert isinstance(from_architecture(old), InverseDynamicsNet)


def test_unknown_names_are_refused():
    with pytest.raises(ExoPinError, match=r"^model: expected one of paper, wide, lagrangian, got 'huge'$") as info:
        model_class("huge")
    assert info.value.option == "model"
    with pytest.raises(ExoPinError, match="model: expected one of"):
        build("huge", 7)
    with pytest.raises(CheckpointError, match=r"unknown network kind 'gru'; this exo_pin knows mlp, lagrangian"):
        from_architecture({"kind": "gru"})
